//! Standard ROS 2 messages written beside the full-fidelity channels, so that Foxglove and the
//! ROS 2 tools show a recording with their stock panels: joint states, wrenches and twists as
//! plots and arrows, `/tf` for the robot's links and the tool frames F and S (with the URDF on
//! `/robot_description`, a 3D view draws the arm moving). Written only; replay and report read the
//! `cabwipe_msgs` channels, which carry every field.

use crate::cdr::CdrWriter;
use nalgebra::Isometry3;

pub use crate::schema::{
    MAP_META_DATA, POINT, POSE, QUATERNION, STD_HEADER, TIME, TRANSFORM, TRANSFORM_STAMPED, TWIST, VECTOR3, WRENCH,
};

/// A standard message type: schema name, definition, dependencies.
pub struct View {
    pub name: &'static str,
    pub definition: &'static str,
    pub dependencies: &'static [(&'static str, &'static str)],
}

const HEADER_DEPS: [(&str, &str); 2] = [("std_msgs/Header", STD_HEADER), ("builtin_interfaces/Time", TIME)];

pub const JOINT_STATE: View = View {
    name: "sensor_msgs/msg/JointState",
    definition: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    dependencies: &HEADER_DEPS,
};
pub const WRENCH_STAMPED: View = View {
    name: "geometry_msgs/msg/WrenchStamped",
    definition: "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
    dependencies: &[
        HEADER_DEPS[0],
        HEADER_DEPS[1],
        ("geometry_msgs/Wrench", WRENCH),
        ("geometry_msgs/Vector3", VECTOR3),
    ],
};
pub const TWIST_STAMPED: View = View {
    name: "geometry_msgs/msg/TwistStamped",
    definition: "std_msgs/Header header\ngeometry_msgs/Twist twist\n",
    dependencies: &[HEADER_DEPS[0], HEADER_DEPS[1], ("geometry_msgs/Twist", TWIST), ("geometry_msgs/Vector3", VECTOR3)],
};
pub const TF_MESSAGE: View = View {
    name: "tf2_msgs/msg/TFMessage",
    definition: "geometry_msgs/TransformStamped[] transforms\n",
    dependencies: &[
        ("geometry_msgs/TransformStamped", TRANSFORM_STAMPED),
        HEADER_DEPS[0],
        HEADER_DEPS[1],
        ("geometry_msgs/Transform", TRANSFORM),
        ("geometry_msgs/Vector3", VECTOR3),
        ("geometry_msgs/Quaternion", QUATERNION),
    ],
};
/// A map over a plane (Foxglove's 3D panel draws it, coloured by value): the coverage maps.
pub const OCCUPANCY_GRID: View = View {
    name: "nav_msgs/msg/OccupancyGrid",
    definition: "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data\n",
    dependencies: &[
        HEADER_DEPS[0],
        HEADER_DEPS[1],
        ("nav_msgs/MapMetaData", MAP_META_DATA),
        ("geometry_msgs/Pose", POSE),
        ("geometry_msgs/Point", POINT),
        ("geometry_msgs/Quaternion", QUATERNION),
    ],
};
pub const STRING: View = View { name: "std_msgs/msg/String", definition: "string data\n", dependencies: &[] };

impl View {
    pub fn schema(&self) -> String {
        crate::schema::schema_text(self.definition, self.dependencies)
    }
}

fn std_header(w: &mut CdrWriter, stamp_ns: u64, frame: &str) {
    w.i32((stamp_ns / 1_000_000_000) as i32);
    w.u32((stamp_ns % 1_000_000_000) as u32);
    w.string(frame);
}

pub fn joint_state(w: &mut CdrWriter, stamp_ns: u64, names: &[String], position: &[f64], velocity: &[f64]) {
    w.reset();
    std_header(w, stamp_ns, "");
    w.u32(names.len() as u32);
    for n in names {
        w.string(n);
    }
    w.f64_seq(position);
    w.f64_seq(velocity);
    w.f64_seq(&[]);
}

/// A wrench or a twist: `[x y z rx ry rz]` as two vectors.
pub fn stamped6(w: &mut CdrWriter, stamp_ns: u64, frame: &str, v: &[f64; 6]) {
    w.reset();
    std_header(w, stamp_ns, frame);
    w.f64s(v);
}

/// One TFMessage with a transform per `(parent, child, pose)`.
pub fn tf<'a>(
    w: &mut CdrWriter,
    stamp_ns: u64,
    transforms: impl ExactSizeIterator<Item = (&'a str, &'a str, Isometry3<f64>)>,
) {
    w.reset();
    w.u32(transforms.len() as u32);
    for (parent, child, t) in transforms {
        std_header(w, stamp_ns, parent);
        w.string(child);
        w.f64s(t.translation.vector.as_slice());
        let q = t.rotation.coords;
        w.f64s(&[q.x, q.y, q.z, q.w]);
    }
}

/// An occupancy grid of `width` × `height` cells of `resolution` (m), row-major from the cell
/// whose corner is at `origin` (in `frame`), values in `data` (0–100, −1 unknown).
pub fn occupancy_grid(
    w: &mut CdrWriter,
    stamp_ns: u64,
    frame: &str,
    (resolution, width, height): (f32, u32, u32),
    origin: &Isometry3<f64>,
    data: &[i8],
) {
    w.reset();
    std_header(w, stamp_ns, frame);
    w.i32((stamp_ns / 1_000_000_000) as i32);
    w.u32((stamp_ns % 1_000_000_000) as u32);
    w.f32(resolution);
    w.u32(width);
    w.u32(height);
    w.f64s(origin.translation.vector.as_slice());
    let q = origin.rotation.coords;
    w.f64s(&[q.x, q.y, q.z, q.w]);
    w.i8_seq(data);
}

pub fn string(w: &mut CdrWriter, s: &str) {
    w.reset();
    w.string(s);
}
