//! `cabwipe swap COMPONENT [--set key=value ...] [--backend NAME]`: asks a running launch to
//! replace a component (see `crate::registry` for how launches are found, and `launch/swap.rs`
//! for the launcher's side).

use crate::registry::*;
use anyhow::{bail, Context, Result};
use cabwipe_interfaces::{field_text, text_field, SwapRequest, SwapResponse, CONTROL_TEXT};
use cabwipe_runtime::Graph;
use std::process::ExitCode;
use std::time::Duration;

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
    /// The launch's graph (see `cabwipe swap --list`); needed only when several run.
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
    let v = serde_json::json!({
        "graph": target.graph,
        "component": component,
        "ok": r.ok == 1,
        "old_generation": r.old_generation,
        "new_generation": r.new_generation,
        "old_pid": r.old_pid,
        "new_pid": r.new_pid,
        "gap_cycles": r.gap_cycles,
        "duration_ms": r.duration_us as f64 / 1e3,
        "message": message,
        "refused": r.refused == 1,
    });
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

/// The running launch named by `graph`, or the only one.
pub fn find_launch<'a>(launches: &'a [Announced], graph: Option<&str>) -> Result<&'a Announced> {
    Ok(match graph {
        Some(g) => {
            launches.iter().find(|l| l.graph == g).with_context(|| format!("--graph {g}: no such launch is running"))?
        }
        None => match launches {
            [one] => one,
            [] => bail!("no `cabwipe launch` is running (for this user)"),
            many => bail!(
                "{} launches are running; choose one with --graph ({})",
                many.len(),
                many.iter().map(|l| l.graph.as_str()).collect::<Vec<_>>().join(", ")
            ),
        },
    })
}

/// Asks the launch of the graph `graph` to replace `component` with `sets` (`key=value`, the
/// manifest's keys) and `backend` (empty: the same), and waits for its answer: the launcher's
/// own checks refuse a bad request (`refused`), make-before-break does the rest.
pub fn request(graph: &str, component: &str, backend: &str, sets: &[String], timeout: f64) -> Result<SwapResponse> {
    let sets = sets.join("\n");
    if sets.len() >= CONTROL_TEXT {
        bail!("--set: {} bytes of overrides, at most {} fit", sets.len(), CONTROL_TEXT - 1);
    }
    let req = SwapRequest {
        component: text_field(component),
        backend: text_field(backend),
        sets: text_field(&sets),
        timeout_ms: (timeout * 1000.0) as u32,
        _reserved: 0,
    };
    let graph = Graph::new(graph)?;
    Ok(cabwipe_runtime::control_call(&graph, req, Duration::from_secs_f64(timeout + 10.0))?)
}
