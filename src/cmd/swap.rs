//! `cabwipe swap COMPONENT [--set key=value ...] [--backend NAME]`: asks a running launch to
//! replace a component (see `crate::registry` for how launches are found, and `launch/swap.rs`
//! for the launcher's side).

use crate::registry::*;
use anyhow::{bail, Context, Result};
use cabwipe_interfaces::field_text;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct SwapArgs {
    /// The component to replace: a stage (sensor, frame_transform, admittance, path_tracker,
    /// ik_solver, actuator_bridge) or a user node (`[[launch.node]]`) by its name.
    #[arg(required_unless_present = "list")]
    component: Option<String>,
    /// Change a manifest parameter for the replacement (repeatable), e.g. `sensor.noise_force_std=1.0`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Another backend for the replacement (e.g. `--backend replay` for the sensor, with
    /// `--set sensor.replay_file=run.mcap`).
    #[arg(long)]
    backend: Option<String>,
    /// The launch: its run's name (`[run] name`) or its graph id (`cabwipe swap --list` lists
    /// both); needed only when several run.
    #[arg(long)]
    graph: Option<String>,
    /// Seconds the replacement may take to start publishing.
    #[arg(long, default_value_t = 5.0)]
    timeout: f64,
    /// List the running launches and exit.
    #[arg(long)]
    list: bool,
    #[arg(long)]
    json: bool,
}

pub fn run(a: &SwapArgs) -> Result<ExitCode> {
    let launches = running()?;
    if a.list {
        if a.json {
            println!("{}", serde_json::to_string_pretty(&launches)?);
        } else {
            for l in &launches {
                println!("{}  pid {}  {}  ({})", l.graph, l.pid, l.name, l.manifest);
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    let component = a.component.clone().unwrap_or_default();
    if !(a.timeout > 0.0 && a.timeout.is_finite()) {
        bail!("--timeout {}: must be a positive number of seconds", a.timeout);
    }
    let target = find_launch(&launches, a.graph.as_deref())?;
    let r = request(&target.graph, &component, a.backend.as_deref().unwrap_or(""), &a.sets, a.timeout)
        .with_context(|| format!("launch {} (pid {})", target.graph, target.pid))?;
    let message = field_text(&r.message);
    let v = response_json(&target.graph, &component, &r);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else if r.ok == 1 {
        println!(
            "{}: generation {} (pid {}) replaced generation {} (pid {}) in {:.0} ms; {} control cycles without a fresh sample",
            component,
            r.new_generation,
            r.new_pid,
            r.old_generation,
            r.old_pid,
            r.duration_us as f64 / 1e3,
            r.gap_cycles
        );
    }
    if r.ok != 1 {
        eprintln!("error: swap of `{component}` failed: {message}");
        // A request the launcher refused (bad component, bad override) is the caller's error.
        return Ok(ExitCode::from(if r.refused == 1 { 2 } else { 1 }));
    }
    Ok(ExitCode::SUCCESS)
}
