//! `cabwipe emulate dynamixel --manifest M`: an emulated Dynamixel bus on a pseudo-terminal,
//! its servos the joints of the manifest's robot in the sim plant (servo lag, joint limits, the
//! surface), running in real time. The first line of output is the pty's path (`/dev/pts/N`):
//! point a client at it (the bridge's `port`, ROBOTIS' DynamixelSDK, ...). With a manifest whose
//! bridge has an `[actuator_bridge.dynamixel]` table, its servos (ids, models, baud, return delay,
//! faults); otherwise ids 1..n, AX-12 on Protocol 1.0, XM430-W350 on 2.0.

use crate::manifest::Manifest;
use anyhow::{bail, Result};
use cabwipe_actuator_bridge::dynamixel::Joint;
use cabwipe_actuator_bridge::DynamixelParams;
use cabwipe_sim::Plant;
use cabwipe_sim_process::dynamixel::DxlHost;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct DynamixelArgs {
    /// The robot (and, if it has one, the `[actuator_bridge.dynamixel]` table).
    #[arg(long)]
    manifest: PathBuf,
    /// 1 (AX-12) or 2 (X-series); default: the manifest's, else 2.
    #[arg(long)]
    protocol: Option<u8>,
    /// The servos' baud rate; default: the manifest's, else 1,000,000.
    #[arg(long)]
    baud: Option<u32>,
    /// Also link the pty at this path (a stable name for a client's configuration).
    #[arg(long)]
    link: Option<PathBuf>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// The counters at exit as JSON.
    #[arg(long)]
    json: bool,
}

/// The bus the manifest describes, or the default one for its robot.
fn bus_of(a: &DynamixelArgs, m: &Manifest) -> Result<(DynamixelParams, Vec<Joint>)> {
    let dof = m.chain.dof();
    let mut p = match m.raw.actuator_bridge.dynamixel.clone() {
        Some(p) if a.protocol.is_none_or(|x| x == p.protocol) => p,
        _ => {
            let protocol = a.protocol.unwrap_or(2);
            let p: DynamixelParams = toml::from_str(&format!("protocol = {protocol}\nemulate = true"))?;
            p
        }
    };
    if let Some(b) = a.baud {
        p.baud = b;
    }
    p.emulate = true;
    if let Err((field, why)) = p.validate() {
        bail!("{}: actuator_bridge.{field}: {why}", a.manifest.display());
    }
    let joints =
        p.joints(dof).map_err(|(f, why)| anyhow::anyhow!("{}: actuator_bridge.{f}: {why}", a.manifest.display()))?;
    Ok((p, joints))
}

pub fn run(a: &DynamixelArgs) -> Result<ExitCode> {
    if let Some(d) = a.duration {
        if !(d > 0.0 && d.is_finite()) {
            bail!("--duration {d}: must be a positive number of seconds");
        }
    }
    let m = Manifest::load(&a.manifest)?;
    let (p, joints) = bus_of(a, &m)?;
    let r = &m.raw;
    let mut plant = Plant::new(m.chain.clone(), &r.tool, &r.sim, &r.robot.q0).map_err(anyhow::Error::msg)?;
    let host = DxlHost::serve_at(&p, joints.clone(), a.link.clone(), false)?;
    println!("{}", host.path().display());
    std::io::stdout().flush()?;
    let ids: Vec<String> = joints.iter().map(|j| j.id.to_string()).collect();
    let models: std::collections::BTreeSet<&str> = joints.iter().map(|j| j.model.name).collect();
    eprintln!(
        "emulate dynamixel: {} servos (ids {}; {}) on Protocol {}.0 at {} baud on {}{}; Ctrl-C to stop",
        joints.len(),
        ids.join(", "),
        models.into_iter().collect::<Vec<_>>().join(", "),
        p.protocol,
        p.baud,
        host.path().display(),
        a.link.as_ref().map(|l| format!(" (linked at {})", l.display())).unwrap_or_default(),
    );
    super::stop_on_signals();
    let values = cabwipe_sim_process::dynamixel::serve_standalone(host, &mut plant, a.duration, super::stopped)?;
    let names = cabwipe_interfaces::DYNAMIXEL_EMULATOR_COUNTERS;
    if a.json {
        let o: serde_json::Map<String, serde_json::Value> =
            names.iter().zip(values).map(|(k, v)| (k.to_string(), v.into())).collect();
        println!("{}", serde_json::Value::Object(o));
    } else {
        let text: Vec<String> = names.iter().zip(values).map(|(k, v)| format!("{k} {v}")).collect();
        eprintln!("emulate dynamixel: {}", text.join(", "));
    }
    Ok(ExitCode::SUCCESS)
}
