//! The recorder component (`cabwipe component recorder --out FILE.mcap`, started by
//! `cabwipe launch --record`): subscribes to every service of the graph and writes each message
//! to MCAP as it arrives — the full-fidelity `cabwipe_msgs` channel, plus the standard ROS 2
//! views (joint states, wrenches, twists, TF) for Foxglove. Polls on a 2 ms timer rather than
//! waking per message, so that it costs the control graph no wake-ups; the subscribers' buffers
//! (1024 samples) hold far more than a poll period at 1 kHz. Chunks are closed every 250 ms, so a
//! killed recorder loses at most the last 250 ms.

use anyhow::{Context, Result};
use cabwipe_graph::Component;
use cabwipe_node::taps::{Taps, TapsConfig};
use cabwipe_recording::{realtime_ns, RecordingInfo, Writer};
use cabwipe_runtime::{monotonic_ns, Graph};
use std::path::Path;
use std::time::Duration;

/// Records the graph to `out`: `info` is stored as the file's metadata, `taps` says what else
/// than the topology's services is tapped.
pub fn run(
    graph: &Graph,
    node: &cabwipe_runtime::GraphNode,
    out: &Path,
    info: RecordingInfo,
    taps: TapsConfig,
) -> Result<()> {
    // A file-size limit met mid-run is then a write error that names the file, not a signal
    // that kills the recorder.
    // SAFETY: setting a signal's disposition to ignore has no preconditions.
    unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    let mut w = Writer::create(out, &info)?;

    let mut taps = Taps::open(taps, graph, node, &mut w)?;
    // A lockstep plant publishes nothing until the recorder is subscribed (see `cabwipe_node::skips`).
    let ports = cabwipe_node::transport::Ports {
        node,
        graph,
        transport: &cabwipe_node::transport::Transport::Iceoryx2,
        me: Component::Recorder.name(),
        inbox: None,
        remap: Vec::new(),
    };
    let ready = cabwipe_node::skips::Skips::open(&ports, 0)?;
    ready.ready()?;

    w.flush()?;

    let mut last_flush = monotonic_ns();
    let result = cabwipe_node::taps::poll_on_timer(graph, Duration::from_millis(2), || {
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
    taps.last_views(&mut w).with_context(on)?;
    let mut counts = taps.counts(w.written());
    counts.insert("stopped_realtime_ns".into(), realtime_ns().to_string());
    w.finish(counts).with_context(on)?;
    Ok(())
}
