//! A Baxter limb's topics and names, as RethinkRobotics' SDK documents them (the Baxter SDK
//! wiki's "API Reference": "Joint Control", "Robot Enable", "Joint States"; baxter_interface's
//! `Limb` and `RobotEnable` docs).

/// The arm joints of a side, in the SDK's order (shoulder s0 s1, elbow e0 e1, wrist w0 w1 w2).
pub fn joint_names(side: &str) -> Vec<String> {
    ["s0", "s1", "e0", "e1", "w0", "w1", "w2"].iter().map(|j| format!("{side}_{j}")).collect()
}

/// Every joint `/robot/joint_states` lists: both arms, the head and the torso, by name.
pub fn all_joint_names() -> Vec<String> {
    let mut v = vec!["head_nod".to_string(), "head_pan".to_string()];
    v.extend(joint_names("left"));
    v.extend(joint_names("right"));
    v.push("torso_t0".into());
    v
}

pub const SIDES: [&str; 2] = ["right", "left"];

/// The topics of one limb and of the robot.
#[derive(Debug, Clone)]
pub struct Topics {
    /// `baxter_core_msgs/JointCommand`, subscribed by the robot with `tcp_nodelay`.
    pub joint_command: String,
    /// `std_msgs/Float64`: the command timeout (s).
    pub joint_command_timeout: String,
}

impl Topics {
    pub fn of(side: &str) -> Topics {
        Topics {
            joint_command: format!("/robot/limb/{side}/joint_command"),
            joint_command_timeout: format!("/robot/limb/{side}/joint_command_timeout"),
        }
    }
}

/// `sensor_msgs/JointState` of every joint.
pub const JOINT_STATES: &str = "/robot/joint_states";
/// `std_msgs/UInt16`: the joint states' rate (Hz).
pub const JOINT_STATE_PUBLISH_RATE: &str = "/robot/joint_state_publish_rate";
/// `baxter_core_msgs/AssemblyState`.
pub const STATE: &str = "/robot/state";
/// `std_msgs/Bool`: enable (true) or disable the robot.
pub const SET_SUPER_ENABLE: &str = "/robot/set_super_enable";
/// `std_msgs/Empty`: stop the robot (as the e-stop does, from software).
pub const SET_SUPER_STOP: &str = "/robot/set_super_stop";
/// `std_msgs/Empty`: clear a stop or an error (the robot is then disabled).
pub const SET_SUPER_RESET: &str = "/robot/set_super_reset";

/// The robot's default command timeout (s): no command for this long and the limb leaves
/// velocity (or torque) mode and holds its position.
pub const DEFAULT_COMMAND_TIMEOUT_S: f64 = 0.2;
/// The joint states' default rate (Hz).
pub const DEFAULT_JOINT_STATE_RATE_HZ: f64 = 100.0;
