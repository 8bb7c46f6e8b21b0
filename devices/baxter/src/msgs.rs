//! baxter_core_msgs, from RethinkRobotics' `.msg` text (vendored in `devices/baxter/msg`, with
//! its licence): the MD5 sums and definitions come from that text, as for every ROS 1 type here.

use cabwipe_ros1::spec::Sources;
use cabwipe_ros1::wire::{Reader, WireError, Writer};
use cabwipe_ros1::{vendored_msg, Message};

/// `baxter_core_msgs/JointCommand`: a mode and one value per named joint.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointCommand {
    pub mode: i32,
    pub command: Vec<f64>,
    pub names: Vec<String>,
}

impl JointCommand {
    pub const POSITION_MODE: i32 = 1;
    pub const VELOCITY_MODE: i32 = 2;
    pub const TORQUE_MODE: i32 = 3;
    pub const RAW_POSITION_MODE: i32 = 4;
}

impl Message for JointCommand {
    const TYPE: &'static str = "baxter_core_msgs/JointCommand";
    fn sources() -> Sources {
        [vendored_msg!("../msg", "baxter_core_msgs", "JointCommand")].into_iter().collect()
    }
    fn write(&self, w: &mut Writer) {
        w.i32(self.mode);
        w.f64s(&self.command);
        w.strings(&self.names);
    }
    fn read(r: &mut Reader) -> Result<Self, WireError> {
        Ok(JointCommand { mode: r.i32()?, command: r.f64s()?, names: r.strings()? })
    }
}

/// `baxter_core_msgs/AssemblyState`: the robot's enable and e-stop state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AssemblyState {
    pub ready: bool,
    pub enabled: bool,
    pub stopped: bool,
    pub error: bool,
    pub estop_button: u8,
    pub estop_source: u8,
}

impl AssemblyState {
    pub const ESTOP_BUTTON_UNPRESSED: u8 = 0;
    pub const ESTOP_BUTTON_PRESSED: u8 = 1;
    pub const ESTOP_BUTTON_UNKNOWN: u8 = 2;
    pub const ESTOP_BUTTON_RELEASED: u8 = 3;
    pub const ESTOP_SOURCE_NONE: u8 = 0;
    pub const ESTOP_SOURCE_USER: u8 = 1;
    pub const ESTOP_SOURCE_UNKNOWN: u8 = 2;
    pub const ESTOP_SOURCE_FAULT: u8 = 3;
    pub const ESTOP_SOURCE_BRAIN: u8 = 4;

    /// The e-stop in words.
    pub fn estop(&self) -> String {
        let button = ["unpressed", "pressed", "unknown", "released"].get(self.estop_button as usize).unwrap_or(&"?");
        let source =
            ["none", "the user (the red button)", "unknown", "a joint fault", "a lapse of the brain heartbeat"]
                .get(self.estop_source as usize)
                .unwrap_or(&"?");
        format!("e-stop button {button}, source {source}")
    }
}

impl Message for AssemblyState {
    const TYPE: &'static str = "baxter_core_msgs/AssemblyState";
    fn sources() -> Sources {
        [vendored_msg!("../msg", "baxter_core_msgs", "AssemblyState")].into_iter().collect()
    }
    fn write(&self, w: &mut Writer) {
        for b in [self.ready, self.enabled, self.stopped, self.error] {
            w.bool(b);
        }
        w.u8(self.estop_button);
        w.u8(self.estop_source);
    }
    fn read(r: &mut Reader) -> Result<Self, WireError> {
        Ok(AssemblyState {
            ready: r.bool()?,
            enabled: r.bool()?,
            stopped: r.bool()?,
            error: r.bool()?,
            estop_button: r.u8()?,
            estop_source: r.u8()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cabwipe_ros1::msgs::info;

    /// The sum baxter_interface's JointCommand carries (the figure; genpy's in the tests).
    #[test]
    fn joint_command_md5_is_the_sdk_one() {
        assert_eq!(info::<JointCommand>().md5sum, "19bfec8434dd568ab3c633d187c36f2e");
        let c = JointCommand { mode: 2, command: vec![0.5], names: vec!["right_s0".into()] };
        assert_eq!(JointCommand::decode(&c.encode()).unwrap(), c);
    }
}
