//! The recorder component (`cabwipe component recorder --out FILE.mcap`, started by
//! `cabwipe launch --record`): subscribes to every service of the graph and writes each message
//! to MCAP as it arrives — the full-fidelity `cabwipe_msgs` channel, plus the standard ROS 2
//! views (joint states, wrenches, twists, TF) for Foxglove. Polls on a 2 ms timer rather than
//! waking per message, so that it costs the control graph no wake-ups; the subscribers' buffers
//! (1024 samples) hold far more than a poll period at 1 kHz. Chunks are closed every 250 ms, so a
//! killed recorder loses at most the last 250 ms.

use crate::manifest::Manifest;
use crate::topology::Component;
use anyhow::{Context, Result};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_kinematics::tree::LinkTree;
use cabwipe_recording::{realtime_ns, topic_of, views, ChannelId, Message, RecordingInfo, Writer};
use cabwipe_runtime::ZeroCopySend;
use cabwipe_runtime::{monotonic_ns, CallbackProgression, Graph, Input, RuntimeError};
use std::collections::BTreeMap;
use std::fmt::Debug;
use std::path::Path;
use std::time::Duration;

/// What the recorder taps, with the types its taps are opened with (in this order): every
/// service of the topology (checked by a test).
const TAPPED: [(&str, &str); 12] = [
    (RAW_WRENCH, "RawWrench"),
    (JOINT_STATE, "JointState"),
    (JOINT_COMMAND, "JointVelocityCommand"),
    (CONTACT_STATE, "ContactState"),
    (FORCE_TWIST, "ForceTwist"),
    (MOTION_TWIST, "MotionTwist"),
    (TRACKING_STATUS, "TrackingStatus"),
    (ACTUATOR_STATUS, "ActuatorStatus"),
    (SIM_TRUTH, "SimTruth"),
    (SIM_TRUE_WRENCH, "RawWrench"),
    (SIM_JOINT_STATE, "JointState"),
    (SIM_JOINT_COMMAND, "JointVelocityCommand"),
];

/// One recorded service.
struct Tap<T: Debug + ZeroCopySend + Copy + 'static> {
    input: Input<T>,
    ch: ChannelId,
    topic: String,
    /// Whether the publisher numbers its messages 0, 1, 2, … (then a gap is a lost message).
    numbered: bool,
    received: u64,
    lost: u64,
    last: Option<(u32, u64)>,
    batch: Vec<T>,
}

impl<T: Message + Debug + ZeroCopySend> Tap<T> {
    fn open(node: &cabwipe_runtime::GraphNode, graph: &Graph, w: &mut Writer, service: &str) -> Result<Self> {
        let topic = topic_of(service);
        Ok(Tap {
            input: Input::open_polled(node, graph, service)?,
            ch: w.channel::<T>(&topic)?,
            topic,
            // The bridge forwards the ik_solver's commands with their numbers, and its stops.
            numbered: service != SIM_JOINT_COMMAND,
            received: 0,
            lost: 0,
            last: None,
            batch: Vec::with_capacity(256),
        })
    }

    /// `view` writes the message's standard views, with the same receive time.
    fn drain(&mut self, w: &mut Writer, mut view: impl FnMut(&T, u64, &mut Writer) -> Result<()>) -> Result<usize> {
        self.batch.clear();
        let batch = &mut self.batch;
        self.input.drain(|x| batch.push(x))?;
        let now = realtime_ns();
        for m in self.batch.iter() {
            let h = m.header();
            if self.numbered {
                if let Some((g, s)) = self.last {
                    if g == h.generation && h.seq > s + 1 {
                        self.lost += h.seq - s - 1;
                    }
                }
                self.last = Some((h.generation, h.seq));
            }
            self.received += 1;
            w.write(self.ch, m, now)?;
            view(m, now, w)?;
        }
        Ok(self.batch.len())
    }

    fn counts(&self, written: &BTreeMap<String, u64>, out: &mut BTreeMap<String, String>) {
        out.insert(format!("{}.received", self.topic), self.received.to_string());
        out.insert(format!("{}.written", self.topic), written.get(&self.topic).copied().unwrap_or(0).to_string());
        out.insert(format!("{}.lost_before_recorder", self.topic), self.lost.to_string());
    }
}

/// A user node's output, recorded on its own channel (`/node/<name>/<output>`, its type's schema).
trait UserTap {
    fn drain(&mut self, w: &mut Writer) -> Result<usize>;
    fn counts(&self, written: &BTreeMap<String, u64>, out: &mut BTreeMap<String, String>);
}

impl<T: Message + Debug + ZeroCopySend> UserTap for Tap<T> {
    fn drain(&mut self, w: &mut Writer) -> Result<usize> {
        Tap::drain(self, w, |_, _, _| Ok(()))
    }
    fn counts(&self, written: &BTreeMap<String, u64>, out: &mut BTreeMap<String, String>) {
        Tap::counts(self, written, out)
    }
}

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
    let urdf_path = m.path.parent().unwrap_or(Path::new(".")).join(&m.raw.robot.urdf);
    let urdf_text =
        std::fs::read_to_string(&urdf_path).with_context(|| format!("cannot read {}", urdf_path.display()))?;
    let tree = LinkTree::from_urdf_str(&urdf_text, &urdf_path)?;
    let info = RecordingInfo {
        manifest_text: m.text.clone(),
        urdf_text: urdf_text.clone(),
        run: run_info(m, seed, lockstep, graph),
    };
    let mut w = Writer::create(out, &info)?;

    let [raw, js, cmd, contact, force, motion, status, act, truth, sim_w, sim_js, sim_cmd] = TAPPED.map(|(s, _)| s);
    let mut raw = Tap::<RawWrench>::open(node, graph, &mut w, raw)?;
    let mut js = Tap::<JointState>::open(node, graph, &mut w, js)?;
    let mut cmd = Tap::<JointVelocityCommand>::open(node, graph, &mut w, cmd)?;
    let mut contact = Tap::<ContactState>::open(node, graph, &mut w, contact)?;
    let mut force = Tap::<ForceTwist>::open(node, graph, &mut w, force)?;
    let mut motion = Tap::<MotionTwist>::open(node, graph, &mut w, motion)?;
    let mut status = Tap::<TrackingStatus>::open(node, graph, &mut w, status)?;
    let mut act = Tap::<ActuatorStatus>::open(node, graph, &mut w, act)?;
    let mut truth = Tap::<SimTruth>::open(node, graph, &mut w, truth)?;
    let mut sim_w = Tap::<RawWrench>::open(node, graph, &mut w, sim_w)?;
    let mut sim_js = Tap::<JointState>::open(node, graph, &mut w, sim_js)?;
    let mut sim_cmd = Tap::<JointVelocityCommand>::open(node, graph, &mut w, sim_cmd)?;
    let mut user: Vec<Box<dyn UserTap>> = Vec::new();
    for o in m.nodes.iter().flat_map(|u| &u.spec.outputs) {
        let service = o.service.as_str();
        user.push(
            crate::with_message_type!(o.ty.as_str(), T => Box::new(Tap::<T>::open(node, graph, &mut w, service)?),
            else anyhow::bail!("`{service}`: unknown message type {}", o.ty)),
        );
    }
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

    let v_js = w.view_channel("/joint_states", &views::JOINT_STATE)?;
    let v_tf = w.view_channel("/tf", &views::TF_MESSAGE)?;
    let v_wf = w.view_channel("/viz/wrench_f", &views::WRENCH_STAMPED)?;
    let v_ws = w.view_channel("/viz/wrench_s", &views::WRENCH_STAMPED)?;
    let v_tfo = w.view_channel("/viz/twist_force", &views::TWIST_STAMPED)?;
    let v_tmo = w.view_channel("/viz/twist_motion", &views::TWIST_STAMPED)?;
    let v_desc = w.view_channel("/robot_description", &views::STRING)?;
    w.write_view(v_desc, realtime_ns(), 0, |c| views::string(c, &urdf_text))?;
    w.flush()?;

    let names: Vec<String> = m.chain.joint_names().map(String::from).collect();
    let n_t_f = m.raw.tool.n_t_f();
    let n_t_s = m.raw.tool.n_t_s();
    let tip = m.raw.robot.tip.clone();
    // The 3D views at most 50 Hz (TF of a whole URDF is large), the joint states at most 100 Hz.
    let every = |hz: f64| (m.raw.run.rate_hz / hz).ceil().max(1.0) as u64;
    let (tf_every, js_every) = (every(50.0), every(100.0));
    let mut js_count = 0u64;

    let ws = graph.waitset()?;
    let timer = cabwipe_runtime::PeriodicTimer::new(monotonic_ns() + 2_000_000, Duration::from_millis(2))?;
    let timer_guard = ws.attach_notification(&timer).map_err(|e| RuntimeError::wait_set("attach the poll timer", e))?;
    let mut last_flush = monotonic_ns();
    let mut failure: Option<anyhow::Error> = None;
    let mut poll = |w: &mut Writer| -> Result<()> {
        raw.drain(w, |m, now, w| {
            Ok(w.write_view(v_wf, now, m.header.source_stamp_ns, |c| {
                views::stamped6(c, m.header.source_stamp_ns, "F", &m.wrench)
            })?)
        })?;
        js.drain(w, |m, now, w| {
            let stamp = m.header.source_stamp_ns;
            let n = (m.count as usize).min(names.len());
            if js_count.is_multiple_of(js_every) {
                w.write_view(v_js, now, stamp, |c| {
                    views::joint_state(c, stamp, &names[..n], &m.position[..n], &m.velocity[..n])
                })?;
            }
            if js_count.is_multiple_of(tf_every) {
                let q = |name: &str| names.iter().position(|x| x == name).filter(|i| *i < n).map(|i| m.position[i]);
                let mut list: Vec<(&str, &str, nalgebra::Isometry3<f64>)> =
                    tree.transforms(q).map(|(j, t)| (j.parent.as_str(), j.child.as_str(), t)).collect();
                list.push((tip.as_str(), "F", n_t_f));
                list.push((tip.as_str(), "S", n_t_s));
                w.write_view(v_tf, now, stamp, |c| views::tf(c, stamp, list.into_iter()))?;
            }
            js_count += 1;
            Ok(())
        })?;
        cmd.drain(w, |_, _, _| Ok(()))?;
        contact.drain(w, |m, now, w| {
            Ok(w.write_view(v_ws, now, m.header.source_stamp_ns, |c| {
                views::stamped6(c, m.header.source_stamp_ns, "S", &m.wrench_s)
            })?)
        })?;
        force.drain(w, |m, now, w| {
            Ok(w.write_view(v_tfo, now, m.header.source_stamp_ns, |c| {
                views::stamped6(c, m.header.source_stamp_ns, "S", &m.twist)
            })?)
        })?;
        motion.drain(w, |m, now, w| {
            Ok(w.write_view(v_tmo, now, m.header.source_stamp_ns, |c| {
                views::stamped6(c, m.header.source_stamp_ns, "S", &m.twist)
            })?)
        })?;
        status.drain(w, |_, _, _| Ok(()))?;
        act.drain(w, |_, _, _| Ok(()))?;
        truth.drain(w, |_, _, _| Ok(()))?;
        sim_w.drain(w, |_, _, _| Ok(()))?;
        sim_js.drain(w, |_, _, _| Ok(()))?;
        sim_cmd.drain(w, |_, _, _| Ok(()))?;
        for u in user.iter_mut() {
            u.drain(w)?;
        }
        Ok(())
    };
    let result = cabwipe_runtime::run_waitset(&ws, |id| {
        if !id.has_event_from(&timer_guard) {
            return CallbackProgression::Continue;
        }
        timer.expirations();
        let mut step = || -> Result<()> {
            poll(&mut w)?;
            if monotonic_ns() - last_flush >= 250_000_000 {
                w.flush()?;
                last_flush = monotonic_ns();
            }
            Ok(())
        };
        cabwipe_runtime::keep_going(step(), &mut failure)
    });
    // The first failure is the one to report (later writes only say that an earlier one failed).
    let on = || format!("recording to {}", out.display());
    if let Some(e) = failure {
        return Err(e.context(on()));
    }
    result?;
    // Stopped (SIGTERM from the launcher, after every other component): take what is left.
    poll(&mut w).with_context(on)?;
    let mut counts = BTreeMap::new();
    let written = w.written().clone();
    raw.counts(&written, &mut counts);
    js.counts(&written, &mut counts);
    cmd.counts(&written, &mut counts);
    contact.counts(&written, &mut counts);
    force.counts(&written, &mut counts);
    motion.counts(&written, &mut counts);
    status.counts(&written, &mut counts);
    act.counts(&written, &mut counts);
    truth.counts(&written, &mut counts);
    sim_w.counts(&written, &mut counts);
    sim_js.counts(&written, &mut counts);
    sim_cmd.counts(&written, &mut counts);
    for u in &user {
        u.counts(&written, &mut counts);
    }
    counts.insert("stopped_realtime_ns".into(), realtime_ns().to_string());
    w.finish(counts).with_context(on)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_recorder_taps_every_service_of_the_topology_with_its_type() {
        let mut mine: Vec<(&str, &str)> = super::TAPPED.to_vec();
        let mut table: Vec<(&str, &str)> = crate::topology::EDGES.iter().map(|e| (e.service, e.ty)).collect();
        mine.sort_unstable();
        table.sort_unstable();
        assert_eq!(mine, table);
    }
}
