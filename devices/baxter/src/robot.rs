//! The emulated Baxter's limb controller, as a pure model of what the SDK documents: enabled or
//! not, stopped (e-stop, `set_super_stop`) until reset, and a limb in velocity or position mode.
//! A velocity command names its joints (any order, any subset of the limb's); it holds until
//! the command timeout passes without another, then the limb leaves velocity mode and holds its
//! position where it is. Position mode moves each joint toward its target.
//!
//! Simplified (said in the README): position mode is a proportional joint servo at
//! [`POSITION_GAIN`] within the velocity limits, not Baxter's motor controllers; a velocity
//! command is followed exactly (clamped to the limits), with no acceleration limit.

use crate::msgs::{AssemblyState, JointCommand};

/// Position mode: joint velocity per radian of error (1/s).
pub const POSITION_GAIN: f64 = 4.0;

#[derive(Debug, Clone, PartialEq)]
pub enum Mode {
    /// Holding still (disabled, or no command yet).
    Idle,
    Velocity(Vec<f64>),
    Position(Vec<f64>),
}

/// Something the robot did that a user watching it would notice.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    Enabled,
    Disabled,
    Stopped,
    Reset,
    /// The command timeout passed in velocity mode: the limb holds its position.
    Timeout {
        after_s: f64,
    },
    /// A command the limb does not take (unknown joint, a mode it does not run, disabled).
    Ignored(String),
}

pub struct Limb {
    names: Vec<String>,
    vmax: Vec<f64>,
    enabled: bool,
    stopped: bool,
    mode: Mode,
    last_command_s: f64,
    pub timeout_s: f64,
    pub events: Vec<Event>,
    pub commands: u64,
    /// Commands in position mode taken (a client's hold, as at its exit).
    pub position_commands: u64,
    pub timeouts: u64,
}

impl Limb {
    /// A limb of `names` (in the order its joints are kept) with these velocity limits (rad/s).
    pub fn new(names: Vec<String>, vmax: Vec<f64>) -> Limb {
        Limb {
            names,
            vmax,
            enabled: false,
            stopped: false,
            mode: Mode::Idle,
            last_command_s: f64::NEG_INFINITY,
            timeout_s: crate::limb::DEFAULT_COMMAND_TIMEOUT_S,
            events: Vec::new(),
            commands: 0,
            position_commands: 0,
            timeouts: 0,
        }
    }

    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    pub fn state(&self) -> AssemblyState {
        AssemblyState {
            ready: self.enabled && !self.stopped,
            enabled: self.enabled,
            stopped: self.stopped,
            error: false,
            estop_button: AssemblyState::ESTOP_BUTTON_UNPRESSED,
            estop_source: if self.stopped {
                AssemblyState::ESTOP_SOURCE_USER
            } else {
                AssemblyState::ESTOP_SOURCE_NONE
            },
        }
    }

    /// `set_super_enable`: a stopped robot stays disabled until reset.
    pub fn enable(&mut self, on: bool) {
        if on && self.stopped {
            self.events.push(Event::Ignored("enable while stopped: reset first".into()));
        } else if on != self.enabled {
            self.enabled = on;
            self.mode = Mode::Idle;
            self.events.push(if on { Event::Enabled } else { Event::Disabled });
        }
    }

    /// `set_super_stop`.
    pub fn stop(&mut self) {
        self.stopped = true;
        self.enabled = false;
        self.mode = Mode::Idle;
        self.events.push(Event::Stopped);
    }

    /// `set_super_reset`: the stop cleared, the robot disabled.
    pub fn reset(&mut self) {
        self.stopped = false;
        self.enabled = false;
        self.mode = Mode::Idle;
        self.events.push(Event::Reset);
    }

    /// A `JointCommand` at time `now` (s), with the joints at `q`.
    pub fn command(&mut self, c: &JointCommand, q: &[f64], now: f64) {
        if !self.enabled {
            self.events.push(Event::Ignored("a command while disabled".into()));
            return;
        }
        if c.names.len() != c.command.len() {
            self.events.push(Event::Ignored(format!("{} names for {} values", c.names.len(), c.command.len())));
            return;
        }
        let mut idx = Vec::with_capacity(c.names.len());
        for n in &c.names {
            match self.names.iter().position(|m| m == n) {
                Some(i) => idx.push(i),
                None => {
                    self.events.push(Event::Ignored(format!("no joint `{n}` in this limb")));
                    return;
                }
            }
        }
        let mut target = match (&self.mode, c.mode) {
            (Mode::Velocity(v), JointCommand::VELOCITY_MODE) => v.clone(),
            (_, JointCommand::VELOCITY_MODE) => vec![0.0; self.names.len()],
            (Mode::Position(p), JointCommand::POSITION_MODE) => p.clone(),
            (_, JointCommand::POSITION_MODE) => q.to_vec(),
            (_, m) => {
                self.events.push(Event::Ignored(format!("mode {m} is not emulated (velocity 2, position 1 are)")));
                return;
            }
        };
        for (k, i) in idx.iter().enumerate() {
            target[*i] = c.command[k];
        }
        self.mode = if c.mode == JointCommand::VELOCITY_MODE { Mode::Velocity(target) } else { Mode::Position(target) };
        self.last_command_s = now;
        self.commands += 1;
        self.position_commands += (c.mode == JointCommand::POSITION_MODE) as u64;
    }

    /// The joint velocities the limb runs at `now` with the joints at `q`.
    pub fn velocities(&mut self, q: &[f64], now: f64) -> Vec<f64> {
        if let Mode::Velocity(_) = self.mode {
            if now - self.last_command_s > self.timeout_s {
                self.events.push(Event::Timeout { after_s: now - self.last_command_s });
                self.timeouts += 1;
                self.mode = Mode::Position(q.to_vec());
            }
        }
        let raw: Vec<f64> = match (&self.mode, self.enabled && !self.stopped) {
            (_, false) | (Mode::Idle, _) => vec![0.0; self.names.len()],
            (Mode::Velocity(v), _) => v.clone(),
            (Mode::Position(p), _) => p.iter().zip(q).map(|(t, q)| POSITION_GAIN * (t - q)).collect(),
        };
        raw.iter().zip(&self.vmax).map(|(v, m)| v.clamp(-m, *m)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limb() -> Limb {
        Limb::new(crate::limb::joint_names("right"), vec![2.0; 7])
    }

    fn vel(names: &[&str], v: &[f64]) -> JointCommand {
        JointCommand {
            mode: JointCommand::VELOCITY_MODE,
            command: v.to_vec(),
            names: names.iter().map(|s| s.to_string()).collect(),
        }
    }

    #[test]
    fn a_velocity_command_holds_until_the_timeout_then_the_limb_holds_its_position() {
        let mut l = limb();
        let q = [0.1; 7];
        l.command(&vel(&["right_s0"], &[0.5]), &q, 0.0);
        assert!(l.events.iter().any(|e| matches!(e, Event::Ignored(_))), "disabled: ignored");
        l.enable(true);
        l.command(&vel(&["right_e1", "right_s0"], &[-0.3, 0.5]), &q, 1.0);
        let v = l.velocities(&q, 1.19);
        assert_eq!((v[0], v[3], v[1]), (0.5, -0.3, 0.0));
        let v = l.velocities(&[0.2; 7], 1.21);
        assert_eq!(v, vec![0.0; 7], "past 0.2 s: position hold at where it is");
        assert_eq!(l.mode(), &Mode::Position(vec![0.2; 7]));
        assert_eq!(l.timeouts, 1);
    }

    #[test]
    fn limits_clamp_and_a_stop_needs_a_reset() {
        let mut l = limb();
        l.enable(true);
        l.command(&vel(&["right_w2"], &[9.0]), &[0.0; 7], 0.0);
        assert_eq!(l.velocities(&[0.0; 7], 0.01)[6], 2.0);
        l.stop();
        assert_eq!(l.velocities(&[0.0; 7], 0.02), vec![0.0; 7]);
        l.enable(true);
        assert!(!l.state().enabled, "stopped: enable refused");
        l.reset();
        l.enable(true);
        assert!(l.state().enabled && l.state().ready);
        l.command(&vel(&["left_s0"], &[1.0]), &[0.0; 7], 0.0);
        assert!(matches!(l.events.last(), Some(Event::Ignored(_))), "another limb's joint");
    }

    #[test]
    fn position_mode_moves_toward_the_target() {
        let mut l = limb();
        l.enable(true);
        let c = JointCommand { mode: JointCommand::POSITION_MODE, command: vec![1.0], names: vec!["right_s1".into()] };
        l.command(&c, &[0.0; 7], 0.0);
        let v = l.velocities(&[0.0, 0.9, 0.0, 0.0, 0.0, 0.0, 0.0], 5.0);
        assert!((v[1] - POSITION_GAIN * 0.1).abs() < 1e-12 && v[0] == 0.0, "{v:?}");
    }
}
