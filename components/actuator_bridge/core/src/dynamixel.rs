//! The `dynamixel` backend's parameters (`[actuator_bridge.dynamixel]`) and its pure parts:
//! which servo is which joint, and what a joint velocity is in each model's registers.
//!
//! Velocity on the two families (ARCHITECTURE.md, "Dynamixel: velocity on an AX-12"):
//! - X-series (Protocol 2.0): Velocity Control Mode (Operating Mode 1), Goal Velocity in
//!   0.229 rpm units within ±Velocity Limit. The servo does not enforce position limits in this
//!   mode: the bridge's clamp does (a joint at a limit is not driven further into it).
//! - AX-12 (Protocol 1.0): joint mode, with the CW/CCW Angle Limits set to the URDF's limits,
//!   Goal Position at the limit on the side of travel and Moving Speed = |q̇| (0.111 rpm units).
//!   The servo's own position loop then stops the joint at its limit even if the bridge dies;
//!   wheel mode would spin through it. Zero velocity is "hold here": Goal Position = the
//!   position just read (Moving Speed 0 would mean full speed, not zero).

use cabwipe_dynamixel::model::{self, Model};
use cabwipe_kinematics::JointLimits;
use serde::Deserialize;

/// `[actuator_bridge.dynamixel]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DynamixelParams {
    /// The serial device (a U2D2 or similar USB adapter: `/dev/ttyUSB0`, or a stable
    /// `/dev/serial/by-id/...` name). Not used with `emulate`.
    #[serde(default)]
    pub port: String,
    /// The bus's baud rate (bit/s), as the servos are set.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// 1 (AX-12) or 2 (X-series).
    #[serde(default = "default_protocol")]
    pub protocol: u8,
    /// One per joint in chain order (default: ids 1..n, `ax12` on Protocol 1.0, `xm430` on 2.0).
    #[serde(default)]
    pub servos: Vec<ServoParams>,
    /// Each servo's Return Delay Time (µs, 2 µs steps); written at start when it differs.
    #[serde(default)]
    pub return_delay_us: u32,
    /// How long a status packet may take beyond its bytes' time on the wire (ms).
    #[serde(default = "default_timeout")]
    pub timeout_ms: f64,
    /// X-series: the servos' Bus Watchdog (ms, 20 ms steps, 20–2540): no instruction for this
    /// long and they stop by themselves.
    #[serde(default = "default_bus_watchdog")]
    pub bus_watchdog_ms: f64,
    /// Reads of one servo that may fail in a row (timeout, damaged packet) before the bridge
    /// stops the arm and names it.
    #[serde(default = "default_missed")]
    pub missed_reads: u32,
    /// Torque off after the zero-velocity stop on exit (the arm then sags under gravity).
    #[serde(default)]
    pub torque_off_on_exit: bool,
    /// What paces the bridge: `graph` (the sim plant's sample clock, `sim/joint_state`) or
    /// `device` (its own timer at the control rate, for a graph without the plant).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// Simulation: the sim plant serves an emulated bus on a pseudo-terminal (its servos are
    /// the plant's joints) and the bridge opens it instead of `port`.
    #[serde(default)]
    pub emulate: bool,
    #[serde(default)]
    pub faults: DynamixelFaults,
}

/// One servo: `[[actuator_bridge.dynamixel.servos]]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    /// The servo's bus ID (0–252), in chain order.
    pub id: u8,
    /// The servo's model (`AX-12A`, `XL430-W250`, …): its control table and units; checked against the servo's own model number at start.
    pub model: String,
    /// +1: the joint turns as the servo's CCW; −1 the other way.
    #[serde(default = "cabwipe_params::one")]
    pub direction: f64,
    /// The joint angle (rad) at the servo's centre position.
    #[serde(default)]
    pub offset: f64,
}

/// `[actuator_bridge.dynamixel.faults]`: what the emulated bus does wrong (tests).
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DynamixelFaults {
    /// This servo stops answering (and acting) `silent_after_s` after the start (the bus's clock: the plant's time in lockstep, the first bytes on the line in real time).
    #[serde(default)]
    pub silent_id: Option<u8>,
    /// When `silent_id` falls silent (s).
    #[serde(default)]
    pub silent_after_s: f64,
    /// Every n-th status packet goes out with a wrong checksum (0: none).
    #[serde(default)]
    pub corrupt_every: u32,
    /// This servo reports an overload `overload_after_s` after the start.
    #[serde(default)]
    pub overload_id: Option<u8>,
    /// When `overload_id` overloads (s).
    #[serde(default)]
    pub overload_after_s: f64,
    /// The emulated servos are set to this baud rate instead of `baud`.
    #[serde(default)]
    pub baud: Option<u32>,
}

fn default_baud() -> u32 {
    1_000_000
}
fn default_protocol() -> u8 {
    2
}
fn default_timeout() -> f64 {
    10.0
}
fn default_bus_watchdog() -> f64 {
    100.0
}
fn default_missed() -> u32 {
    3
}
fn default_pace() -> String {
    "graph".into()
}

type Invalid = (&'static str, String);

impl DynamixelParams {
    /// The checks that need no robot; [`DynamixelParams::joints`] checks the joint count.
    pub fn validate(&self) -> Result<(), Invalid> {
        if !matches!(self.protocol, 1 | 2) {
            return Err(("dynamixel.protocol", format!("{}: must be 1 (AX-12) or 2 (X-series)", self.protocol)));
        }
        if !cabwipe_dynamixel::serial::supported_baud(self.baud) {
            return Err(("dynamixel.baud", format!("{} is not a rate the serial driver takes", self.baud)));
        }
        if self.port.is_empty() && !self.emulate {
            return Err(("dynamixel.port", "the serial device is needed (or `emulate = true`)".into()));
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, s) in self.servos.iter().enumerate() {
            let Some(m) = model::by_name(&s.model) else {
                let known: Vec<&str> = model::MODELS.iter().map(|m| m.name).collect();
                return Err((
                    "dynamixel.servos",
                    format!("[{i}]: unknown model `{}` (known: {})", s.model, known.join(", ")),
                ));
            };
            if m.protocol != self.protocol {
                return Err((
                    "dynamixel.servos",
                    format!(
                        "[{i}]: a {} speaks Protocol {}.0, the bus is set to {}.0",
                        s.model, m.protocol, self.protocol
                    ),
                ));
            }
            if s.id > 252 {
                return Err(("dynamixel.servos", format!("[{i}]: id {} (servo ids are 0–252)", s.id)));
            }
            if !seen.insert(s.id) {
                return Err(("dynamixel.servos", format!("[{i}]: id {} twice", s.id)));
            }
            if s.direction != 1.0 && s.direction != -1.0 {
                return Err(("dynamixel.servos", format!("[{i}]: direction {} (must be 1 or -1)", s.direction)));
            }
            if !(s.offset.is_finite() && s.offset.abs() <= 2.0 * std::f64::consts::PI) {
                return Err(("dynamixel.servos", format!("[{i}]: offset must be within ±2π rad, got {}", s.offset)));
            }
        }
        if self.return_delay_us > 508 {
            return Err(("dynamixel.return_delay_us", format!("{}: at most 508 µs", self.return_delay_us)));
        }
        cabwipe_params::positive("dynamixel.timeout_ms", self.timeout_ms)?;
        cabwipe_params::within("dynamixel.timeout_ms", self.timeout_ms, 0.0, 1000.0, "ms")?;
        let w = self.bus_watchdog_ms;
        if !(20.0..=2540.0).contains(&w) {
            return Err(("dynamixel.bus_watchdog_ms", format!("{w}: must be 20–2540 ms")));
        }
        if self.missed_reads == 0 {
            return Err(("dynamixel.missed_reads", "must be at least 1".into()));
        }
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("dynamixel.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        if let Some(b) = self.faults.baud {
            if !cabwipe_dynamixel::serial::supported_baud(b) {
                return Err(("dynamixel.faults.baud", format!("{b} is not a rate the serial driver takes")));
            }
        }
        Ok(())
    }

    /// The servos of a chain of `dof` joints, in chain order.
    pub fn joints(&self, dof: usize) -> Result<Vec<Joint>, Invalid> {
        if self.servos.is_empty() {
            let m = if self.protocol == 1 { model::AX12 } else { model::XM430 };
            return Ok((0..dof).map(|i| Joint { id: i as u8 + 1, model: m, direction: 1.0, offset: 0.0 }).collect());
        }
        if self.servos.len() != dof {
            return Err((
                "dynamixel.servos",
                format!("{} servos for a chain of {dof} joints (one per joint, in chain order)", self.servos.len()),
            ));
        }
        Ok(self
            .servos
            .iter()
            .map(|s| Joint {
                id: s.id,
                model: model::by_name(&s.model).expect("validated"),
                direction: s.direction,
                offset: s.offset,
            })
            .collect())
    }
}

/// One joint's servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    pub id: u8,
    pub model: Model,
    pub direction: f64,
    pub offset: f64,
}

impl Joint {
    /// The joint angle of a Present Position count.
    pub fn q(&self, counts: i64) -> f64 {
        self.direction * self.model.angle(counts) + self.offset
    }

    /// The joint velocity of a velocity in the servo's units (the AX-12's with bit 10 the
    /// direction).
    pub fn qd(&self, units: i64) -> f64 {
        let u = if self.model.protocol == 1 { Model::signed_from_direction_bit(units) } else { units };
        self.direction * self.model.velocity(u)
    }

    /// The servo's own angle (rad from its centre) at joint angle `q`.
    pub fn servo_angle(&self, q: f64) -> f64 {
        (q - self.offset) * self.direction
    }

    /// An AX-12's CW and CCW Angle Limits for the joint's limits (the whole 0–1023 for an
    /// unlimited joint).
    pub fn angle_limits(&self, l: &JointLimits) -> (i64, i64) {
        if !(l.lower.is_finite() && l.upper.is_finite()) {
            return self.model.position_counts;
        }
        let (a, b) = (self.model.counts(self.servo_angle(l.lower)), self.model.counts(self.servo_angle(l.upper)));
        (a.min(b), a.max(b))
    }

    /// The bytes to write for joint velocity `qd`: Goal Velocity (X-series, within ±`limit`
    /// units), or Goal Position + Moving Speed (AX-12 joint mode: to the angle limit on the side
    /// of travel at |q̇|, or hold at `present` counts when |q̇| rounds to no speed unit).
    pub fn command(&self, qd: f64, limit: i64, angle_limits: (i64, i64), present: i64) -> Vec<u8> {
        let v = qd * self.direction;
        if self.model.protocol == 2 {
            return model::to_bytes(self.model.velocity_units(v, limit), 4);
        }
        let units = self.model.velocity_units(v, limit);
        let (goal, speed) = match units {
            0 => (present.clamp(angle_limits.0, angle_limits.1), 1),
            u if u > 0 => (angle_limits.1, u),
            u => (angle_limits.0, -u),
        };
        [model::to_bytes(goal, 2), model::to_bytes(speed, 2)].concat()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cabwipe_dynamixel::model::{AX12, XM430};
    use std::f64::consts::PI;

    #[test]
    fn joint_and_servo_units_agree_both_ways() {
        let j = Joint { id: 1, model: XM430, direction: -1.0, offset: 0.5 };
        // Joint at the offset: the servo's centre.
        assert!((j.q(2048) - 0.5).abs() < 1e-12);
        // A quarter turn CCW of the servo is a quarter turn the other way of the joint.
        assert!((j.q(2048 + 1024) - (0.5 - PI / 2.0)).abs() < 1e-12);
        assert!((j.servo_angle(0.5 - PI / 2.0) - PI / 2.0).abs() < 1e-12);
        // 1 rad/s of the joint is −41.7 → −42 units of the servo (0.229 rpm each).
        let b = j.command(1.0, 350, (0, 0), 0);
        assert_eq!(model::from_bytes(&b), -((60.0 / (2.0 * PI) / 0.229_f64).round() as i64));
        assert!((j.qd(-42) - 42.0 * 0.229 * 2.0 * PI / 60.0).abs() < 1e-12);
        assert_eq!(model::from_bytes(&j.command(-100.0, 350, (0, 0), 0)), 350, "within the Velocity Limit");
    }

    #[test]
    fn an_ax12_goes_to_the_limit_on_its_side_of_travel_or_holds() {
        let j = Joint { id: 1, model: AX12, direction: 1.0, offset: 0.0 };
        let lim = j.angle_limits(&JointLimits { lower: -1.0, upper: 1.5, velocity: 2.0 });
        assert_eq!(lim, (AX12.counts(-1.0), AX12.counts(1.5)));
        let cmd = |qd: f64| {
            let b = j.command(qd, 1023, lim, 600);
            (model::from_bytes(&b[..2]), model::from_bytes(&b[2..]))
        };
        let unit = AX12.rad_s_per_unit;
        assert_eq!(cmd(10.0 * unit), (lim.1, 10));
        assert_eq!(cmd(-10.0 * unit), (lim.0, 10));
        assert_eq!(cmd(0.4 * unit), (600, 1), "below half a unit: hold where it is");
        // Flipped: positive joint velocity is the servo's CW, towards its lower count.
        let f = Joint { direction: -1.0, ..j };
        let lim_f = f.angle_limits(&JointLimits { lower: -1.0, upper: 1.5, velocity: 2.0 });
        assert_eq!(lim_f, (AX12.counts(-1.5), AX12.counts(1.0)));
        assert_eq!(model::from_bytes(&f.command(10.0 * unit, 1023, lim_f, 512)[..2]), lim_f.0);
        let unlimited = JointLimits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, velocity: 2.0 };
        assert_eq!(j.angle_limits(&unlimited), (0, 1023));
        assert!((j.qd(1024 + 10) + 10.0 * unit).abs() < 1e-12, "Present Speed's bit 10");
    }

    #[test]
    fn bad_tables_are_named() {
        let ok = DynamixelParams {
            port: String::new(),
            baud: 1_000_000,
            protocol: 1,
            servos: vec![ServoParams { id: 1, model: "ax12".into(), direction: 1.0, offset: 0.0 }],
            return_delay_us: 0,
            timeout_ms: 10.0,
            bus_watchdog_ms: 100.0,
            missed_reads: 3,
            torque_off_on_exit: false,
            pace: "graph".into(),
            emulate: true,
            faults: DynamixelFaults::default(),
        };
        assert_eq!(ok.validate(), Ok(()));
        let field = |p: DynamixelParams| p.validate().unwrap_err().0;
        assert_eq!(field(DynamixelParams { protocol: 2, ..ok.clone() }), "dynamixel.servos");
        assert_eq!(field(DynamixelParams { baud: 1234, ..ok.clone() }), "dynamixel.baud");
        assert_eq!(field(DynamixelParams { emulate: false, ..ok.clone() }), "dynamixel.port");
        assert_eq!(field(DynamixelParams { bus_watchdog_ms: 5.0, ..ok.clone() }), "dynamixel.bus_watchdog_ms");
        let mut two = ok.clone();
        two.servos.push(two.servos[0].clone());
        assert!(two.validate().unwrap_err().1.contains("id 1 twice"));
        assert!(ok.joints(6).unwrap_err().1.contains("1 servos for a chain of 6"));
        let defaults = DynamixelParams { servos: vec![], ..ok };
        assert_eq!(defaults.joints(3).unwrap().iter().map(|j| j.id).collect::<Vec<_>>(), [1, 2, 3]);
    }
}
