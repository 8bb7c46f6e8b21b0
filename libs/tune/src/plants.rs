//! The plants a candidate is scored on: the manifest's own, and perturbed copies of it (as
//! `--set` lists), so that gains tuned on the profile still work on an arm that differs from it.

use anyhow::{bail, Result};
use cabwipe_config::manifest::Manifest;

/// A perturbation of the manifest's plant.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Plant {
    pub name: String,
    /// `key=value` overrides that make it.
    pub sets: Vec<String>,
}

/// The perturbations `--robust` names: `stiffness0.5`, `stiffness2` (the pad's contact
/// stiffness halved, doubled), `delay10ms` (10 ms more command delay), `noise2` (twice the
/// sensor's noise).
pub const ROBUST: [&str; 4] = ["stiffness0.5", "stiffness2", "delay10ms", "noise2"];

/// The perturbed plants named in `names` (`none`: no perturbation).
pub fn perturbed(m: &Manifest, names: &[String]) -> Result<Vec<Plant>> {
    let effects = m.raw.sim.effects(m.chain.dof()).map_err(|(f, why)| anyhow::anyhow!("sim.{f}: {why}"))?;
    let k = m.raw.sim.pad.stiffness;
    let s = &m.raw.sensor;
    let mut out = Vec::new();
    for n in names {
        let sets = match n.as_str() {
            "none" => continue,
            "stiffness0.5" => vec![format!("sim.pad.stiffness={:?}", k * 0.5)],
            "stiffness2" => vec![format!("sim.pad.stiffness={:?}", k * 2.0)],
            "delay10ms" => vec![format!("sim.servo.delay_s={:?}", effects.delay_s + 0.01)],
            "noise2" => vec![
                format!("sensor.noise_force_std={:?}", s.noise_force_std * 2.0),
                format!("sensor.noise_torque_std={:?}", s.noise_torque_std * 2.0),
            ],
            other => bail!("--robust: unknown perturbation `{other}` (known: {}, or none)", ROBUST.join(", ")),
        };
        out.push(Plant { name: n.clone(), sets });
    }
    Ok(out)
}

/// A tunable parameter's value in the manifest as loaded (defaults included), by its key.
pub fn value_of(m: &Manifest, key: &str) -> Option<f64> {
    let (a, t, s) = (&m.raw.admittance, &m.raw.path_tracker, &m.raw.sensor);
    Some(match key {
        "admittance.kz" => a.kz,
        "admittance.kxy" => a.kxy,
        "admittance.ki" => a.ki,
        "admittance.kd" => a.kd,
        "admittance.force_cutoff_hz" => a.force_cutoff_hz,
        "admittance.torque_cutoff_hz" => a.torque_cutoff_hz,
        "admittance.curvature_ff" => a.curvature_ff,
        "admittance.curvature_tau_s" => a.curvature_tau_s,
        "path_tracker.kp" => t.kp,
        "path_tracker.kd" => t.kd,
        "path_tracker.settle_s" => t.settle_s,
        "sensor.cutoff_hz" => s.cutoff_hz,
        _ => return None,
    })
}

/// The keys [`value_of`] knows.
pub const TUNABLE: [&str; 12] = [
    "admittance.kz",
    "admittance.kxy",
    "admittance.ki",
    "admittance.kd",
    "admittance.force_cutoff_hz",
    "admittance.torque_cutoff_hz",
    "admittance.curvature_ff",
    "admittance.curvature_tau_s",
    "path_tracker.kp",
    "path_tracker.kd",
    "path_tracker.settle_s",
    "sensor.cutoff_hz",
];

/// The default parameters: the law's force and tilt gains and its filter cut-offs, and the
/// tracker's gain.
pub fn default_params(m: &Manifest) -> Vec<String> {
    let mut keys = vec!["admittance.kz", "admittance.kxy"];
    if m.raw.admittance.law == cabwipe_admittance::Law::Damped {
        keys.extend(["admittance.ki", "admittance.kd", "admittance.torque_cutoff_hz", "admittance.curvature_ff"]);
    }
    keys.push("path_tracker.kp");
    keys.into_iter().map(String::from).collect()
}

/// For a parameter that starts at zero (a term that is off): the order of magnitude the search
/// steps it by, with the sign the conventions require (force gains negative).
pub fn zero_scale(key: &str) -> Option<f64> {
    Some(match key {
        "admittance.ki" => -0.01,
        "admittance.kd" => -0.001,
        "admittance.force_cutoff_hz" | "admittance.torque_cutoff_hz" => 5.0,
        "admittance.curvature_ff" => 0.5,
        "admittance.curvature_tau_s" => 0.5,
        "path_tracker.settle_s" => 1.0,
        "sensor.cutoff_hz" => 20.0,
        _ => return None,
    })
}
