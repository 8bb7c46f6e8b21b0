//! ROS 2 over DDS for cabwipe, on Atostek's ros2-client and RustDDS (pure Rust, RTPS on UDP):
//!
//! - [`msgs`]: the messages of a ros2_control arm (`sensor_msgs/JointState`,
//!   `std_msgs/Float64MultiArray`) and of a force_torque_sensor_broadcaster
//!   (`geometry_msgs/WrenchStamped`), from their `.msg` definitions;
//! - [`dds`]: participants on a domain, with discovery kept to this machine
//!   (`ROS_AUTOMATIC_DISCOVERY_RANGE=localhost`) or open to the subnet, and rclcpp's QoS
//!   profiles by name;
//! - [`arm`]: what a ros2_control arm is on the graph (a joint_state_broadcaster and a
//!   forward_command_controller of the `velocity` interface), as a pure model;
//! - [`emulator`]: that model as an arm on DDS, with the caller's joints behind it;
//! - [`raw`]: writers of messages already in CDR (the recording's standard views);
//! - [`guard`]: the bridge's zero-velocity guard, a process of its own that commands zero when
//!   the bridge is gone (a forward_command_controller holds its last command for ever).
//!
//! The wire: ros2-client writes rosidl's CDR (XCDR1, little-endian); it is built for Jazzy
//! (16-byte GIDs in `ros_discovery_info`, as Iron, Jazzy and Kilted; Humble's are 24 bytes,
//! which only `ros2 node list`'s view of cabwipe's nodes reads — topics match on every
//! distribution by name and type, and DDS carries no type hash to match).

pub mod arm;
pub mod dds;
pub mod emulator;
pub mod guard;
pub mod msgs;
pub mod raw;

pub use dds::{Participant, Qos, Range, Ros2Error};
