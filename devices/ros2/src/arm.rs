//! A ros2_control arm as cabwipe meets it on the ROS 2 graph, as a pure model:
//!
//! - a `joint_state_broadcaster` publishes `sensor_msgs/JointState` on `/joint_states`: every
//!   joint of the hardware, by name, in the hardware's order (not the controller's: UR's driver,
//!   for one, lists `elbow_joint` first) — a client matches by name;
//! - a `forward_command_controller` of the `velocity` interface (ros2_controllers'
//!   `forward_command_controller/ForwardCommandController`, UR's stock
//!   `forward_velocity_controller`) takes `std_msgs/Float64MultiArray` on
//!   `/<controller>/commands`, one value per joint in its `joints` parameter's order. A command
//!   of another size is refused (ros2_controllers' `forward_controllers_base`: "command size
//!   does not match number of interfaces", the update returns an error and writes nothing). It
//!   has **no timeout**: each update writes the last command it took, for as long as it runs.
//!
//! [`ForwardController`] is that controller: the emulator runs it, and the tests read its rule.

use crate::msgs::Float64MultiArray;

/// The controller's last command and what it refused.
#[derive(Debug, Clone)]
pub struct ForwardController {
    /// The `joints` parameter: the order of a command's values.
    pub joints: Vec<String>,
    /// What each update writes to the velocity interfaces (zero until the first command).
    held: Vec<f64>,
    /// Commands taken.
    pub commands: u64,
    /// Commands refused (wrong size; the emulator also refuses non-finite values, see
    /// [`ForwardController::command`]).
    pub refused: u64,
}

impl ForwardController {
    pub fn new(joints: Vec<String>) -> ForwardController {
        let n = joints.len();
        ForwardController { joints, held: vec![0.0; n], commands: 0, refused: 0 }
    }

    /// A command message. Of another size than the joints: refused, with the controller's
    /// words. Non-finite values: refused too (ros2_controllers passes them on to the hardware,
    /// whose interface decides; the emulator's plant would integrate them, so it refuses them
    /// and says so).
    pub fn command(&mut self, m: &Float64MultiArray) -> Result<(), String> {
        if m.data.len() != self.joints.len() {
            self.refused += 1;
            return Err(format!(
                "command size ({}) does not match number of interfaces ({})",
                m.data.len(),
                self.joints.len()
            ));
        }
        if let Some(i) = m.data.iter().position(|v| !v.is_finite()) {
            self.refused += 1;
            return Err(format!("command value {} of {} is not finite", m.data[i], self.joints[i]));
        }
        self.held.copy_from_slice(&m.data);
        self.commands += 1;
        Ok(())
    }

    /// The velocities the controller writes now, in its joint order: the last command taken.
    pub fn held(&self) -> &[f64] {
        &self.held
    }

    /// Whether it would keep the arm moving (a last command that is not zero).
    pub fn moving(&self) -> bool {
        self.held.iter().any(|v| *v != 0.0)
    }
}

/// Where each of `names` sits in `of` (`None` for one that is not there).
pub fn positions(names: &[String], of: &[String]) -> Vec<Option<usize>> {
    names.iter().map(|n| of.iter().position(|m| m == n)).collect()
}

/// The positions and velocities of `names` in a joint-state message, by name (a velocity the
/// message does not carry is 0); the names it lacks otherwise.
pub fn joints_of(m: &crate::msgs::JointState, names: &[String]) -> Result<(Vec<f64>, Vec<f64>), Vec<String>> {
    let at = positions(names, &m.name);
    let missing: Vec<String> = names.iter().zip(&at).filter(|(_, i)| i.is_none()).map(|(n, _)| n.clone()).collect();
    if !missing.is_empty() {
        return Err(missing);
    }
    let pick = |v: &[f64], d: f64| at.iter().map(|i| v.get(i.expect("found")).copied().unwrap_or(d)).collect();
    Ok((pick(&m.position, f64::NAN), pick(&m.velocity, 0.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn holds_the_last_command_and_refuses_a_wrong_size() {
        let mut c = ForwardController::new(names(&["a", "b"]));
        assert_eq!(c.held(), &[0.0, 0.0]);
        c.command(&Float64MultiArray::of(vec![0.1, -0.2])).unwrap();
        let e = c.command(&Float64MultiArray::of(vec![1.0])).unwrap_err();
        assert!(e.contains("command size (1) does not match number of interfaces (2)"), "{e}");
        assert!(c.command(&Float64MultiArray::of(vec![f64::NAN, 0.0])).is_err());
        // Refused commands change nothing; the last one taken is held (no timeout).
        assert_eq!((c.held(), c.commands, c.refused, c.moving()), (&[0.1, -0.2][..], 1, 2, true));
        c.command(&Float64MultiArray::of(vec![0.0, 0.0])).unwrap();
        assert!(!c.moving());
    }

    #[test]
    fn joints_are_read_by_name() {
        let m = crate::msgs::JointState {
            name: names(&["elbow", "pan", "lift"]),
            position: vec![1.0, 2.0, 3.0],
            velocity: vec![0.1],
            ..Default::default()
        };
        assert_eq!(joints_of(&m, &names(&["pan", "lift", "elbow"])), Ok((vec![2.0, 3.0, 1.0], vec![0.0, 0.0, 0.1])));
        assert_eq!(joints_of(&m, &names(&["pan", "wrist"])), Err(names(&["wrist"])));
    }

    #[test]
    fn positions_match_by_name() {
        assert_eq!(positions(&names(&["b", "c"]), &names(&["a", "b"])), vec![Some(1), None]);
    }
}
