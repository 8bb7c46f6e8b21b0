//! A parsed manifest checked before anything runs: each section's own `validate()`, the checks
//! across sections (the set-point within the sensor's range, the plane within reach, a real
//! cell's sensor), the robot's chain from its URDF and its joints, the user nodes' wiring. Every
//! refusal names the file, the line and the field.

use crate::manifest::{find_line, Manifest, ManifestError, RawManifest, WakeupMode};
use cabwipe_kinematics::Chain;
use std::path::Path;

/// Where a refusal points: the file and its text (for the line of a field).
struct At<'a> {
    path: &'a Path,
    text: &'a str,
}

impl At<'_> {
    /// An error about `section.field`; `field` may be dotted (`pad.radius`): its prefix names a
    /// sub-table of `section`.
    fn at(&self, section: &str, field: &str, reason: String) -> ManifestError {
        let full = if field.is_empty() { section.to_string() } else { format!("{section}.{field}") };
        let (table, key) = full.rsplit_once('.').unwrap_or((section, field));
        ManifestError {
            file: self.path.to_path_buf(),
            line: find_line(self.text, table, key),
            field: Some(full.clone()),
            reason,
        }
    }

    /// A section's `(field, reason)` refusal, named.
    fn check(&self, section: &str, r: Result<(), (&'static str, String)>) -> Result<(), ManifestError> {
        cabwipe_params::tag_recorded(section);
        r.map_err(|(f, why)| self.at(section, f, why))
    }
}

pub(crate) fn validate(path: &Path, text: &str, raw: RawManifest) -> Result<Manifest, ManifestError> {
    let e = At { path, text };
    check_sections(&raw, &e)?;
    let chain = chain_of(&raw, path.parent().unwrap_or(Path::new(".")), &e)?;
    let posture = check_joints(&raw, &chain, &e)?;
    check_arm(&raw, &chain, &e)?;
    let nodes = crate::nodes::check(path, text, &raw)?;
    if raw.launch.wakeup == Some(WakeupMode::Inbox) {
        let why = if !nodes.is_empty() {
            Some("user nodes ([[launch.node]]) need `wait-set` wake-ups: their producers do not ring inboxes")
        } else if !raw.hosts.is_empty() {
            Some("a graph over several hosts ([hosts.*]) needs `wait-set` wake-ups: its gateways do not ring inboxes")
        } else {
            None
        };
        if let Some(why) = why {
            return Err(e.at("launch", "wakeup", why.into()));
        }
    }
    let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    Ok(Manifest { path: abs, raw, text: text.to_string(), chain, posture, nodes })
}

/// Each section's own checks and those across sections, before the robot is read.
fn check_sections(raw: &RawManifest, e: &At) -> Result<(), ManifestError> {
    let run = &raw.run;
    use cabwipe_params::within;
    e.check("run", cabwipe_params::positive("rate_hz", run.rate_hz))?;
    e.check("run", within("rate_hz", run.rate_hz, 1.0, 10_000.0, "Hz"))?;
    e.check("run", cabwipe_params::positive("max_duration_s", run.max_duration_s))?;
    e.check("run", within("max_duration_s", run.max_duration_s, 1e-3, 86_400.0, "s"))?;
    if let Some(r) = &run.reference {
        let v = [r.tracking_error_mean_mm, r.tracking_error_std_mm, r.force_z_mean_n, r.force_z_std_n];
        e.check("run.reference", cabwipe_params::finite("", &v).map_err(|(_, why)| ("", why)))?;
        if let Some(x) = v.iter().find(|x| x.abs() > 1e4) {
            return Err(e.at(
                "run",
                "reference",
                format!("{x}: the paper's figures are millimetres and newtons (at most 1e4)"),
            ));
        }
    }
    let l = &raw.launch;
    e.check("launch", within("stall_timeout_s", l.stall_timeout_s, 0.1, 3600.0, "s"))?;
    e.check("launch", within("max_missed_pct", l.max_missed_pct, 0.0, 100.0, "%"))?;
    e.check("launch", within("missed_window_s", l.missed_window_s, 0.1, 3600.0, "s"))?;
    e.check("launch", within("spin_us", l.spin_us, 0.0, 10_000.0, "µs"))?;
    if let Some(r) = &l.ros2 {
        if r.domain_id > 232 {
            return Err(e.at("launch", "ros2", format!("domain_id {}: ROS 2 domains are 0–232", r.domain_id)));
        }
        if !matches!(r.discovery.as_str(), "localhost" | "subnet") {
            return Err(e.at("launch", "ros2", format!("discovery `{}`: \"localhost\" or \"subnet\"", r.discovery)));
        }
    }
    if let Some(a) = &l.live {
        crate::addr::parse_addr(a).map_err(|err| e.at("launch", "live", format!("{err:#}")))?;
    }
    if raw.sim.physics_rate_hz < run.rate_hz {
        return Err(e.at(
            "sim",
            "physics_rate_hz",
            format!("{} Hz is slower than the control rate {} Hz", raw.sim.physics_rate_hz, run.rate_hz),
        ));
    }
    e.check("tool", raw.tool.validate())?;
    e.check("sensor", raw.sensor.validate())?;
    let c = raw.sensor.cutoff_hz;
    if !(c == 0.0 || (c > 0.0 && c < 0.45 * run.rate_hz)) {
        return Err(e.at(
            "sensor",
            "cutoff_hz",
            format!("{c}: must be 0 (off) or below 0.45 × the control rate ({} Hz)", 0.45 * run.rate_hz),
        ));
    }
    if let Some(n) = &raw.sensor.netft {
        e.check("sensor", n.validate(run.rate_hz))?;
    }
    e.check("frame_transform", raw.frame_transform.validate())?;
    e.check("admittance", raw.admittance.validate())?;
    forces_within_limits(raw).map_err(|(s, k, why)| e.at(s, k, why))?;
    e.check("path_tracker", raw.path_tracker.validate())?;
    e.check("ik_solver", raw.ik_solver.validate())?;
    e.check("actuator_bridge", raw.actuator_bridge.validate())?;
    if let Some(u) = &raw.actuator_bridge.ur_rtde {
        e.check("actuator_bridge", u.validate(run.rate_hz))?;
    }
    if let Some(b) = &raw.actuator_bridge.baxter {
        e.check("actuator_bridge", b.validate(run.rate_hz))?;
    }
    if raw.sensor.backend == "ur_rtde" {
        let bridge = raw.actuator_bridge.ur_rtde.as_ref();
        let s = raw.sensor.ur_rtde.clone().unwrap_or_default();
        if s.address.is_empty() && !s.emulate && bridge.is_none_or(|b| b.address.is_empty() && !b.emulate) {
            return Err(e.at(
                "sensor",
                "ur_rtde",
                "the ur_rtde sensor needs the controller: [sensor.ur_rtde] address, or emulate, or an \
                 [actuator_bridge.ur_rtde] table"
                    .into(),
            ));
        }
    }
    e.check("sim", raw.sim.validate())?;
    crate::hardware::check(raw).map_err(|(s, k, why)| e.at(s, k, why))?;

    Ok(())
}

/// The recorded stream a replayed sensor reads, and the robot's chain from its URDF.
fn chain_of(raw: &RawManifest, dir: &Path, e: &At) -> Result<Chain, ManifestError> {
    if let Some(f) = &raw.sensor.replay_file {
        if raw.sensor.backend == "replay" && !dir.join(f).is_file() {
            return Err(e.at("sensor", "replay_file", format!("{} is not a file", dir.join(f).display())));
        }
    }
    let urdf_path = dir.join(&raw.robot.urdf);
    Chain::from_urdf_file(&urdf_path, &raw.robot.base, &raw.robot.tip).map_err(|err| {
        let field = match &err {
            cabwipe_kinematics::KinematicsError::UnknownLink { link, .. } if *link == raw.robot.base => "base",
            cabwipe_kinematics::KinematicsError::UnknownLink { .. } => "tip",
            cabwipe_kinematics::KinematicsError::NoChain { .. } => "tip",
            _ => "urdf",
        };
        e.at("robot", field, err.to_string())
    })
}

/// The start and posture joints: one per joint of the chain, within its limits. The posture.
fn check_joints(raw: &RawManifest, chain: &Chain, e: &At) -> Result<Vec<f64>, ManifestError> {
    let n = chain.dof();
    if raw.robot.q0.len() != n {
        return Err(e.at(
            "robot",
            "q0",
            format!(
                "has {} values but the chain {} → {} has {n} joints",
                raw.robot.q0.len(),
                raw.robot.base,
                raw.robot.tip
            ),
        ));
    }
    for (i, (q, l)) in raw.robot.q0.iter().zip(chain.limits()).enumerate() {
        if !(q.is_finite() && *q >= l.lower && *q <= l.upper) {
            return Err(e.at(
                "robot",
                "q0",
                format!(
                    "value {} ({q}) is outside joint `{}`'s limits [{}, {}]",
                    i + 1,
                    chain.joints()[i].name,
                    l.lower,
                    l.upper
                ),
            ));
        }
    }
    let posture = raw.robot.posture.clone().unwrap_or_else(|| raw.robot.q0.clone());
    if posture.len() != n || !posture.iter().all(|v| v.is_finite()) {
        return Err(e.at("robot", "posture", format!("needs {n} finite values, got {}", posture.len())));
    }
    // Unlimited joints still have a posture of a few turns at most.
    for (i, (q, l)) in posture.iter().zip(chain.limits()).enumerate() {
        let (lo, hi) = (l.lower.max(-100.0), l.upper.min(100.0));
        if !(*q >= lo && *q <= hi) {
            return Err(e.at(
                "robot",
                "posture",
                format!("value {} ({q}) is outside joint `{}`'s range [{lo}, {hi}]", i + 1, chain.joints()[i].name),
            ));
        }
    }
    Ok(posture)
}

/// What depends on the chain: the plant's effects per joint, the reach, the messages' joint
/// capacity, the Dynamixel servos.
fn check_arm(raw: &RawManifest, chain: &Chain, e: &At) -> Result<(), ManifestError> {
    let n = chain.dof();
    e.check("sim", raw.sim.effects(n).map(|_| ()))?;
    within_reach(raw, chain.reach()).map_err(|(s, k, why)| e.at(s, k, why))?;
    if n > cabwipe_interfaces::MAX_JOINTS {
        return Err(e.at(
            "robot",
            "tip",
            format!("the chain has {n} joints; messages carry at most {}", cabwipe_interfaces::MAX_JOINTS),
        ));
    }
    if let Some(d) = &raw.actuator_bridge.dynamixel {
        let joints = d.joints(n).map_err(|(f, why)| e.at("actuator_bridge", f, why))?;
        for (f, id) in
            [("dynamixel.faults.silent_id", d.faults.silent_id), ("dynamixel.faults.overload_id", d.faults.overload_id)]
        {
            if let Some(id) = id.filter(|id| !joints.iter().any(|j| j.id == *id)) {
                return Err(e.at("actuator_bridge", f, format!("no servo has id {id}")));
            }
        }
    }
    if let Some(r) = &raw.actuator_bridge.ros2 {
        let names: Vec<String> = chain.joint_names().map(String::from).collect();
        e.check("actuator_bridge", r.validate(&names))?;
    }
    Ok(())
}

/// A refusal found across sections (`forces_within_limits`, `within_reach`, `crate::hardware`):
/// the section and the key it is about, and why (with what to change).
pub type Refusal = (&'static str, &'static str, String);

/// The force set-point within what the tracker allows and the sensor reads, and the
/// admittance's filters below the control rate's Nyquist limit.
fn forces_within_limits(raw: &RawManifest) -> Result<(), Refusal> {
    let a = &raw.admittance;
    let press = -a.setpoint_wrench()[2];
    let max_force = raw.path_tracker.max_force;
    if press >= max_force {
        return Err((
            "admittance",
            "fz",
            format!("asks for {press} N of pressure, at or above path_tracker.max_force ({max_force} N), which pauses the pattern"),
        ));
    }
    if press > raw.sensor.force_range {
        return Err((
            "admittance",
            "fz",
            format!("asks for {press} N, beyond the sensor's range (sensor.force_range {} N)", raw.sensor.force_range),
        ));
    }
    if max_force > raw.sensor.force_range {
        return Err((
            "path_tracker",
            "max_force",
            format!(
                "{max_force} N is beyond the sensor's range (sensor.force_range {} N): it could never trip",
                raw.sensor.force_range
            ),
        ));
    }
    let nyquist = 0.45 * raw.run.rate_hz;
    for (key, hz) in [("force_cutoff_hz", a.force_cutoff_hz), ("torque_cutoff_hz", a.torque_cutoff_hz)] {
        if hz >= nyquist {
            return Err((
                "admittance",
                key,
                format!("{hz} Hz: must be 0 (off) or below 0.45 × the control rate ({nyquist} Hz)"),
            ));
        }
    }
    Ok(())
}

/// The pattern plane where the tool can reach it, and the simulated surface near enough to
/// be touched: `reach` is the chain's bound on the flange's distance from the base.
fn within_reach(raw: &RawManifest, reach: f64) -> Result<(), Refusal> {
    let norm = |v: [f64; 3]| nalgebra::Vector3::from(v).norm();
    let tool = norm(raw.tool.contact.xyz);
    let d = norm(raw.path_tracker.plane.origin);
    if d > reach + tool {
        return Err((
            "path_tracker",
            "plane",
            format!(
                "its origin is {d:.3} m from the base; the arm with its tool reaches at most {:.3} m",
                reach + tool
            ),
        ));
    }
    // A surface farther than this can never be touched (a metre of slack for its extent).
    let far = reach + tool + 1.0;
    let s = norm(raw.sim.surface.pose().xyz);
    if s > far {
        return Err((
            "sim",
            "surface",
            format!("its pose is {s:.3} m from the base; the arm with its tool reaches at most {:.3} m", reach + tool),
        ));
    }
    Ok(())
}
