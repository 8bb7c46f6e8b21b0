//! The ROS 2 messages a ros2_control arm and an F/T broadcaster speak, field for field as their
//! `.msg` definitions in ros2/common_interfaces and ros2/rcl_interfaces give them (serialized
//! as CDR by ros2-client, in declaration order, as rosidl's type support does):
//!
//! - `builtin_interfaces/msg/Time`: `int32 sec`, `uint32 nanosec`;
//! - `std_msgs/msg/Header`: `builtin_interfaces/Time stamp`, `string frame_id`;
//! - `sensor_msgs/msg/JointState`: `Header header`, `string[] name`, `float64[] position`,
//!   `float64[] velocity`, `float64[] effort`;
//! - `std_msgs/msg/MultiArrayDimension`: `string label`, `uint32 size`, `uint32 stride`;
//!   `std_msgs/msg/MultiArrayLayout`: `MultiArrayDimension[] dim`, `uint32 data_offset`;
//!   `std_msgs/msg/Float64MultiArray`: `MultiArrayLayout layout`, `float64[] data`;
//! - `geometry_msgs/msg/Vector3`: `float64 x, y, z`; `Wrench`: `Vector3 force`,
//!   `Vector3 torque`; `WrenchStamped`: `Header header`, `Wrench wrench`.

use serde::{Deserialize, Serialize};

/// A ROS 2 message: its package and name (the DDS type is `<pkg>::msg::dds_::<Name>_`).
pub trait RosMessage: ros2_client::Message + Clone + Send + 'static {
    const PACKAGE: &'static str;
    const NAME: &'static str;
    /// The DDS type name, as rmw implementations write it in discovery.
    fn dds_type() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

macro_rules! message {
    ($t:ident, $pkg:literal, $name:literal) => {
        impl ros2_client::Message for $t {}
        impl RosMessage for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    pub fn from_ns(ns: u64) -> Time {
        Time { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 }
    }
    pub fn ns(&self) -> u64 {
        self.sec.max(0) as u64 * 1_000_000_000 + self.nanosec as u64
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
message!(JointState, "sensor_msgs", "JointState");

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    pub label: String,
    pub size: u32,
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`: what a forward_command_controller takes, one value per
/// joint in its `joints` order (an empty layout, as `ros2 topic pub` sends it).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f64>,
}
message!(Float64MultiArray, "std_msgs", "Float64MultiArray");

impl Float64MultiArray {
    pub fn of(data: Vec<f64>) -> Float64MultiArray {
        Float64MultiArray { layout: MultiArrayLayout::default(), data }
    }
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Wrench`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`: what a force_torque_sensor_broadcaster publishes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}
message!(WrenchStamped, "geometry_msgs", "WrenchStamped");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dds_type_names_are_rosidls() {
        assert_eq!(JointState::dds_type(), "sensor_msgs::msg::dds_::JointState_");
        assert_eq!(Float64MultiArray::dds_type(), "std_msgs::msg::dds_::Float64MultiArray_");
        assert_eq!(WrenchStamped::dds_type(), "geometry_msgs::msg::dds_::WrenchStamped_");
    }

    #[test]
    fn time_splits_nanoseconds() {
        let t = Time::from_ns(3_000_000_007);
        assert_eq!((t.sec, t.nanosec, t.ns()), (3, 7, 3_000_000_007));
    }
}
