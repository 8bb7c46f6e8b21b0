//! Rethink Robotics' Baxter over ROS 1, as its SDK documents it (the Baxter SDK wiki's API
//! Reference, baxter_interface's documentation, the baxter_core_msgs definitions):
//!
//! - [`msgs`]: `JointCommand` and `AssemblyState`, from the vendored `.msg` text;
//! - [`limb`]: the topics, the joint names, the defaults (0.2 s command timeout, 100 Hz states);
//! - [`robot`]: the limb controller as a pure model (enable, stop, reset, velocity and position
//!   modes, the command timeout, the velocity limits);
//! - [`emulator`]: that model as a Baxter on a ROS graph, with the caller's joints behind it.

pub mod emulator;
pub mod limb;
pub mod msgs;
pub mod robot;
