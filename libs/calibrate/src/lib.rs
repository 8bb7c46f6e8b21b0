//! `cabwipe calibrate tool`: the tool's mass and centre of mass and the F/T sensor's bias,
//! identified from static wrist poses the arm is moved through by its own actuator bridge.
//!
//! - [`ident`]: the least-squares identification (pure);
//! - [`poses`]: the poses, planned from the manifest's start pose (pure);
//! - [`session`]: the graph's sensor, actuator bridge (and sim plant, with its emulated devices)
//!   started as in a launch; the poses driven and the wrench sampled at each;
//! - [`write`]: the identified values written into a copy of the manifest, comments kept.

pub mod ident;
pub mod poses;
pub mod session;
pub mod write;

use anyhow::{Context, Result};
use nalgebra::Vector3;
use std::path::PathBuf;

/// What `cabwipe calibrate tool` is asked to do.
#[derive(Debug, Clone, Default)]
pub struct ToolOptions {
    pub manifest: PathBuf,
    /// `--set key=value` overrides, as for `launch`.
    pub sets: Vec<String>,
    pub plan: poses::PlanParams,
    pub motion: session::MoveParams,
    /// Where the calibrated manifest goes (default `<name>.calibrated.toml` beside it).
    pub out: Option<PathBuf>,
    /// Real hardware: the workspace is clear, start without asking.
    pub yes: bool,
    /// No progress bar.
    pub quiet: bool,
}

/// The checks of a real device before anything moves (the CLI's, which links the devices).
pub type Preflight = fn(&cabwipe_config::manifest::Manifest) -> Result<()>;

/// The calibration's result: what was identified, against what the manifest believed and, when
/// the plant is simulated, against its truth.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ToolReport {
    pub manifest: String,
    pub out: String,
    pub poses: usize,
    pub identified: ident::Identified,
    /// `[tool] mass, com` as the manifest had them.
    pub believed_mass: f64,
    pub believed_com: [f64; 3],
    /// The sim plant's true tool (`[sim.tool]`, else `[tool]`) and sensor bias, when simulated.
    pub truth: Option<Truth>,
    /// Joint positions of each sampled pose.
    pub pose_q: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Truth {
    pub mass: f64,
    pub com: [f64; 3],
    pub mass_error_pct: f64,
    pub com_error_mm: f64,
}

/// Plans the poses, moves the arm through them, identifies the tool and writes the calibrated
/// manifest.
pub fn tool(o: &ToolOptions, preflight: Preflight) -> Result<ToolReport> {
    // The components sleep on wait sets: this process's commands wake them without ringing the
    // inboxes of a launch (as replay's feeds do).
    let mut sets = vec!["launch.wakeup=\"wait-set\"".to_string()];
    sets.extend(o.sets.iter().cloned());
    let (m, _derived) = cabwipe_config::derived::load_with_sets(&o.manifest, &sets)?;
    let out = cabwipe_config::derived::copy_path(&o.manifest, o.out.as_deref(), "calibrated.toml", "calibrated")?;
    let gravity = Vector3::from(m.raw.frame_transform.gravity);
    let plan = poses::plan(&m.chain, &m.raw.tool, &m.raw.robot.q0, &gravity, &o.plan)
        .map_err(|e| anyhow::anyhow!("{}: {e}", o.manifest.display()))?;
    preflight(&m)?;
    cabwipe_config::hardware::confirm(&m, false, o.yes, true)?;
    let bar =
        if o.quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(plan.stops.len() as u64) };
    bar.set_style(
        indicatif::ProgressStyle::with_template("calibrate tool {bar:30} stop {pos}/{len} {elapsed}")
            .expect("template"),
    );
    let measured = session::measure(&m, &plan, &o.motion, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    let samples: Vec<ident::Sample> = measured.iter().map(|p| p.sample).collect();
    let identified = ident::identify(&samples, &gravity).map_err(|e| anyhow::anyhow!("the measured poses: {e}"))?;
    let text = std::fs::read_to_string(&o.manifest).with_context(|| format!("cannot read {}", o.manifest.display()))?;
    let written = write::calibrated(&text, &o.manifest, &identified, samples.len(), &write::today())?;
    std::fs::write(&out, written).with_context(|| format!("cannot write {}", out.display()))?;
    // The plant's truth, when both the arm and the sensor are the simulation's (or emulated).
    let simulated = !cabwipe_config::hardware::Cell::of(&m.raw).any_real();
    let truth = simulated.then(|| {
        let s = &m.raw.sim.tool;
        let mass = s.mass.unwrap_or(m.raw.tool.mass);
        let com = s.com.unwrap_or(m.raw.tool.com);
        Truth {
            mass,
            com,
            mass_error_pct: 100.0 * (identified.mass - mass).abs() / mass.max(1e-9),
            com_error_mm: 1e3 * (Vector3::from(identified.com) - Vector3::from(com)).norm(),
        }
    });
    Ok(ToolReport {
        manifest: o.manifest.display().to_string(),
        out: out.display().to_string(),
        poses: samples.len(),
        believed_mass: m.raw.tool.mass,
        believed_com: m.raw.tool.com,
        truth,
        pose_q: measured.into_iter().map(|p| p.q).collect(),
        identified,
    })
}

/// What `cabwipe calibrate tool` prints (`--json` gives the same as JSON).
impl std::fmt::Display for ToolReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = self;
        let id = &r.identified;
        let mm = |c: [f64; 3]| format!("[{:.1}, {:.1}, {:.1}] mm", c[0] * 1e3, c[1] * 1e3, c[2] * 1e3);
        writeln!(f, "{}: {} poses", r.manifest, r.poses)?;
        writeln!(f, "  mass   {:.4} kg   (manifest: {:.4} kg)", id.mass, r.believed_mass)?;
        writeln!(f, "  com    {}   (manifest: {})", mm(id.com), mm(r.believed_com))?;
        writeln!(
            f,
            "  bias   [{:.3}, {:.3}, {:.3}] N, [{:.4}, {:.4}, {:.4}] N·m",
            id.bias[0], id.bias[1], id.bias[2], id.bias[3], id.bias[4], id.bias[5]
        )?;
        writeln!(
            f,
            "  fit    residual {:.3} N, {:.4} N·m rms; condition {:.1} (force), {:.1} (torque)",
            id.residual_force_rms, id.residual_torque_rms, id.condition_force, id.condition_torque
        )?;
        if let Some(t) = &r.truth {
            writeln!(
                f,
                "  sim    true mass {:.4} kg, com {}: mass off by {:.2} %, com by {:.2} mm",
                t.mass,
                mm(t.com),
                t.mass_error_pct,
                t.com_error_mm
            )?;
        }
        writeln!(f, "  wrote  {}", r.out)?;
        Ok(())
    }
}
