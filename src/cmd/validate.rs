//! `cabwipe validate MANIFEST`: every check `launch` makes, nothing started.

use crate::launch::plan;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct ValidateArgs {
    pub manifest: PathBuf,
    /// Check the manifest with this value overridden, e.g. `--set admittance.kz=-0.02`
    /// (repeatable; as `launch --set`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

pub fn run(a: &ValidateArgs) -> Result<ExitCode> {
    let (m, _derived) = cabwipe_config::derived::load_with_sets(&a.manifest, &a.sets)?;
    let p = plan(&m)?;
    // Python nodes' interpreters, where they run here (a graph over hosts: on `launch --host`).
    if m.raw.hosts.is_empty() {
        cabwipe_launcher::sdk::check_python_nodes(&m, &m.nodes)?;
    }
    println!(
        "{}: ok — {} components, {} joints ({} → {}), {} Hz",
        a.manifest.display(),
        p.len(),
        m.chain.dof(),
        m.raw.robot.base,
        m.raw.robot.tip,
        m.raw.run.rate_hz
    );
    let cell = crate::hardware::Cell::of(&m.raw);
    println!("  arm: {}; sensor: {}", cell.arm.describe(), cell.sensor.describe());
    // A graph over several hosts: what each runs and what crosses to it.
    for host in m.raw.hosts.keys() {
        let s = crate::hosts::share(&m, &p, host)?;
        let imports: Vec<String> = s.imports.iter().map(|(sv, _, from)| format!("{sv} (from {from})")).collect();
        println!(
            "  host {host} on {}: {}; imports {}",
            s.listen.join(", "),
            s.components.join(", "),
            if imports.is_empty() { "nothing".to_string() } else { imports.join(", ") }
        );
    }
    Ok(ExitCode::SUCCESS)
}
