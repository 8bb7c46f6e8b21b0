//! ros2msg schema text, shared by the `cabwipe_msgs` types (`messages`) and the standard views
//! (`views`): the definitions of the standard types both depend on, and how a definition and its
//! dependencies are joined into one schema.

/// Between a definition and each of its dependencies (ROS 2's concatenated ros2msg format).
pub const SEPARATOR: &str = "================================================================================";

pub const TIME: &str = "int32 sec\nuint32 nanosec\n";
pub const STD_HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
pub const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
pub const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
pub const QUATERNION: &str = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
pub const WRENCH: &str = "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n";
pub const TWIST: &str = "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n";
pub const TRANSFORM: &str = "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n";
pub const POSE: &str = "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n";
pub const MAP_META_DATA: &str = "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n";
pub const TRANSFORM_STAMPED: &str =
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n";

/// The full ros2msg schema text of `T`: definition, then each dependency after a separator.
pub fn schema_text(definition: &str, deps: &[(&str, &str)]) -> String {
    let mut s = definition.trim_end().to_string();
    s.push('\n');
    for (name, def) in deps {
        s.push_str(SEPARATOR);
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(def.trim_end());
        s.push('\n');
    }
    s
}
