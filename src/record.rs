//! The recorder component (`cabwipe component recorder --out FILE.mcap`, started by
//! `cabwipe launch --record`): subscribes to every service of the graph and writes each message
//! to MCAP as it arrives — the full-fidelity `cabwipe_msgs` channel, plus the standard ROS 2
//! views (joint states, wrenches, twists, TF) for Foxglove. Polls on a 2 ms timer rather than
//! waking per message, so that it costs the control graph no wake-ups; the subscribers' buffers
//! (1024 samples) hold far more than a poll period at 1 kHz. Chunks are closed every 250 ms, so a
//! killed recorder loses at most the last 250 ms.

use crate::manifest::Manifest;
use crate::taps::Taps;
use crate::topology::Component;
use anyhow::{Context, Result};
use cabwipe_recording::{realtime_ns, RecordingInfo, Writer};
use cabwipe_runtime::{monotonic_ns, Graph};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// The run's description, stored in the `cabwipe` metadata record.
fn run_info(m: &Manifest, seed: u64, lockstep: bool, graph: &Graph) -> BTreeMap<String, String> {
    let mut run = BTreeMap::new();
    run.insert("format".into(), "cabwipe recording 1".into());
    run.insert("cabwipe_version".into(), env!("CARGO_PKG_VERSION").into());
    run.insert("name".into(), m.raw.run.name.clone());
    run.insert("rate_hz".into(), m.raw.run.rate_hz.to_string());
    run.insert("seed".into(), seed.to_string());
    run.insert("mode".into(), if lockstep { "lockstep" } else { "realtime" }.into());
    run.insert(
        "manifest_file".into(),
        m.path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
    );
    run.insert("urdf_file".into(), m.raw.robot.urdf.display().to_string());
    // Where the user nodes' programs were found from (their paths are relative to the manifest).
    run.insert("manifest_dir".into(), m.path.parent().map(|d| d.display().to_string()).unwrap_or_default());
    run.insert("base".into(), m.raw.robot.base.clone());
    run.insert("tip".into(), m.raw.robot.tip.clone());
    run.insert("joints".into(), m.chain.joint_names().collect::<Vec<_>>().join(","));
    run.insert("graph".into(), graph.prefix().into());
    run.insert("started_realtime_ns".into(), realtime_ns().to_string());
    run
}

pub fn run(
    m: &Manifest,
    graph: &Graph,
    node: &cabwipe_runtime::GraphNode,
    out: &Path,
    seed: u64,
    lockstep: bool,
) -> Result<()> {
    // A file-size limit met mid-run is then a write error that names the file, not a signal
    // that kills the recorder.
    // SAFETY: setting a signal's disposition to ignore has no preconditions.
    unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    let urdf_text = m.urdf_text()?;
    let info = RecordingInfo {
        manifest_text: m.text.clone(),
        urdf_text: urdf_text.clone(),
        run: run_info(m, seed, lockstep, graph),
    };
    let mut w = Writer::create(out, &info)?;

    let mut taps = Taps::open(crate::component::taps_config(m, urdf_text), graph, node, &mut w)?;
    // A lockstep plant publishes nothing until the recorder is subscribed (see `crate::skips`).
    let ports = crate::transport::Ports {
        node,
        graph,
        transport: &crate::transport::Transport::Iceoryx2,
        me: Component::Recorder.name(),
        inbox: None,
        remap: Vec::new(),
    };
    let ready = crate::skips::Skips::open(&ports, 0)?;
    ready.ready()?;

    w.flush()?;

    let mut last_flush = monotonic_ns();
    let result = crate::taps::poll_on_timer(graph, Duration::from_millis(2), || {
        taps.poll(&mut w)?;
        if monotonic_ns() - last_flush >= 250_000_000 {
            w.flush()?;
            last_flush = monotonic_ns();
        }
        Ok(())
    });
    // The first failure is the one to report (later writes only say that an earlier one failed).
    let on = || format!("recording to {}", out.display());
    if let Some(e) = result? {
        return Err(e.context(on()));
    }
    // Stopped (SIGTERM from the launcher, after every other component): take what is left.
    taps.poll(&mut w).with_context(on)?;
    let mut counts = taps.counts(w.written());
    counts.insert("stopped_realtime_ns".into(), realtime_ns().to_string());
    w.finish(counts).with_context(on)?;
    Ok(())
}
