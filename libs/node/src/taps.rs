//! The graph's observers' taps (the recorder's and the live view's): a polled subscriber on every
//! service of the topology and on every user node's output, each message put on a sink
//! ([`cabwipe_recording::Sink`]) as its full-fidelity `cabwipe_msgs` channel plus the standard
//! ROS 2 views (joint states, wrenches, twists, TF, the URDF) for Foxglove. One set of taps for
//! both, so a live view shows the channels a recording holds, with the same schemas and bytes.
//! Polled: an observer costs the control graph no wake-ups.

use anyhow::Result;
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_kinematics::tree::LinkTree;
use cabwipe_recording::{realtime_ns, topic_of, views, ChannelId, Message, Sink};
use cabwipe_runtime::ZeroCopySend;
use cabwipe_runtime::{monotonic_ns, CallbackProgression, Graph, GraphNode, Input, RuntimeError};
use nalgebra::Isometry3;
use std::collections::BTreeMap;
use std::fmt::Debug;
use std::path::PathBuf;

/// What is tapped, with the types its taps are opened with (in this order): every service of
/// the topology (checked by a test).
pub const TAPPED: [(&str, &str); 12] = [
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

/// One tapped service.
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
    fn open<S: Sink>(node: &GraphNode, graph: &Graph, w: &mut S, service: &str) -> Result<Self> {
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
    fn drain<S: Sink>(&mut self, w: &mut S, mut view: impl FnMut(&T, u64, &mut S) -> Result<()>) -> Result<usize> {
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

/// A user node's output, on its own channel (`/node/<name>/<output>`, its type's schema).
trait UserTap<S> {
    fn drain(&mut self, w: &mut S) -> Result<usize>;
    fn counts(&self, written: &BTreeMap<String, u64>, out: &mut BTreeMap<String, String>);
}

impl<T: Message + Debug + ZeroCopySend, S: Sink> UserTap<S> for Tap<T> {
    fn drain(&mut self, w: &mut S) -> Result<usize> {
        Tap::drain(self, w, |_, _, _| Ok(()))
    }
    fn counts(&self, written: &BTreeMap<String, u64>, out: &mut BTreeMap<String, String>) {
        Tap::counts(self, written, out)
    }
}

/// The standard views' channels.
struct ViewChannels {
    joint_states: ChannelId,
    tf: ChannelId,
    wrench_f: ChannelId,
    wrench_s: ChannelId,
    twist_force: ChannelId,
    twist_motion: ChannelId,
    robot_description: ChannelId,
}

/// What the TF view needs: the arm's link tree, its joints' names, the tool frames F and S.
struct Arm {
    tree: LinkTree,
    names: Vec<String>,
    tip: String,
    n_t_f: Isometry3<f64>,
    n_t_s: Isometry3<f64>,
    urdf_text: String,
}

/// What the taps need of the configuration: the arm for the standard views, the control rate,
/// and the user nodes' outputs (tapped too).
pub struct TapsConfig {
    /// The robot's URDF (read by the caller, which may also store it) and where it was read.
    pub urdf_text: String,
    pub urdf_path: PathBuf,
    /// The chain's joints, base to tip, and its tip link.
    pub joint_names: Vec<String>,
    pub tip: String,
    /// F's and S's poses in N.
    pub n_t_f: Isometry3<f64>,
    pub n_t_s: Isometry3<f64>,
    pub rate_hz: f64,
    /// (service, message type) of every user node's output.
    pub user_outputs: Vec<(String, String)>,
    /// The coverage maps' settings (`/viz/coverage/*`), `None`: no maps.
    pub coverage: Option<crate::coverage_view::CoverageConfig>,
}

/// Every tap of a graph, on one sink.
pub struct Taps<S: Sink> {
    raw: Tap<RawWrench>,
    js: Tap<JointState>,
    cmd: Tap<JointVelocityCommand>,
    contact: Tap<ContactState>,
    force: Tap<ForceTwist>,
    motion: Tap<MotionTwist>,
    status: Tap<TrackingStatus>,
    act: Tap<ActuatorStatus>,
    truth: Tap<SimTruth>,
    sim_w: Tap<RawWrench>,
    sim_js: Tap<JointState>,
    sim_cmd: Tap<JointVelocityCommand>,
    user: Vec<Box<dyn UserTap<S>>>,
    views: ViewChannels,
    map: Option<crate::coverage_view::LiveMap>,
    arm: Arm,
    /// The 3D view at most 50 Hz (TF of a whole URDF is large), the joint states at most 100 Hz.
    tf_every: u64,
    js_every: u64,
    js_count: u64,
}

impl<S: Sink + 'static> Taps<S> {
    /// Opens every tap and channel on `w`. Writes `/robot_description` once.
    pub fn open(c: TapsConfig, graph: &Graph, node: &GraphNode, w: &mut S) -> Result<Self> {
        let tree = LinkTree::from_urdf_str(&c.urdf_text, &c.urdf_path)?;
        let [raw, js, cmd, contact, force, motion, status, act, truth, sim_w, sim_js, sim_cmd] = TAPPED.map(|(s, _)| s);
        let mut user: Vec<Box<dyn UserTap<S>>> = Vec::new();
        let mut taps = Taps {
            raw: Tap::open(node, graph, w, raw)?,
            js: Tap::open(node, graph, w, js)?,
            cmd: Tap::open(node, graph, w, cmd)?,
            contact: Tap::open(node, graph, w, contact)?,
            force: Tap::open(node, graph, w, force)?,
            motion: Tap::open(node, graph, w, motion)?,
            status: Tap::open(node, graph, w, status)?,
            act: Tap::open(node, graph, w, act)?,
            truth: Tap::open(node, graph, w, truth)?,
            sim_w: Tap::open(node, graph, w, sim_w)?,
            sim_js: Tap::open(node, graph, w, sim_js)?,
            sim_cmd: Tap::open(node, graph, w, sim_cmd)?,
            user: Vec::new(),
            views: ViewChannels {
                joint_states: w.view_channel("/joint_states", &views::JOINT_STATE)?,
                tf: w.view_channel("/tf", &views::TF_MESSAGE)?,
                wrench_f: w.view_channel("/viz/wrench_f", &views::WRENCH_STAMPED)?,
                wrench_s: w.view_channel("/viz/wrench_s", &views::WRENCH_STAMPED)?,
                twist_force: w.view_channel("/viz/twist_force", &views::TWIST_STAMPED)?,
                twist_motion: w.view_channel("/viz/twist_motion", &views::TWIST_STAMPED)?,
                robot_description: w.view_channel("/robot_description", &views::STRING)?,
            },
            arm: Arm { tree, names: c.joint_names, tip: c.tip, n_t_f: c.n_t_f, n_t_s: c.n_t_s, urdf_text: c.urdf_text },
            tf_every: 1,
            js_every: 1,
            js_count: 0,
            map: None,
        };
        if let Some(cov) = c.coverage {
            taps.map = Some(crate::coverage_view::LiveMap::open(cov, c.rate_hz, w)?);
        }
        for (service, ty) in &c.user_outputs {
            let service = service.as_str();
            user.push(
                cabwipe_graph::with_message_type!(ty.as_str(), T => Box::new(Tap::<T>::open(node, graph, w, service)?),
                else anyhow::bail!("`{service}`: unknown message type {ty}")),
            );
        }
        taps.user = user;
        let every = |hz: f64| (c.rate_hz / hz).ceil().max(1.0) as u64;
        (taps.tf_every, taps.js_every) = (every(50.0), every(100.0));
        taps.describe(w)?;
        Ok(taps)
    }

    /// Writes `/robot_description` (the URDF), which a 3D view needs to draw the arm.
    pub fn describe(&mut self, w: &mut S) -> Result<()> {
        let text = &self.arm.urdf_text;
        w.write_view(self.views.robot_description, realtime_ns(), 0, |c| views::string(c, text))?;
        Ok(())
    }

    /// Takes what every tap has received since the last poll and puts it on `w`.
    pub fn poll(&mut self, w: &mut S) -> Result<()> {
        let v = &self.views;
        self.raw.drain(w, |m, now, w| {
            let stamp = m.header.source_stamp_ns;
            Ok(w.write_view(v.wrench_f, now, stamp, |c| views::stamped6(c, stamp, "F", &m.wrench))?)
        })?;
        let (arm, js_count, tf_every, js_every) = (&self.arm, &mut self.js_count, self.tf_every, self.js_every);
        self.js.drain(w, |m, now, w| {
            let stamp = m.header.source_stamp_ns;
            let names = &arm.names;
            let n = (m.count as usize).min(names.len());
            if js_count.is_multiple_of(js_every) {
                w.write_view(v.joint_states, now, stamp, |c| {
                    views::joint_state(c, stamp, &names[..n], &m.position[..n], &m.velocity[..n])
                })?;
            }
            if js_count.is_multiple_of(tf_every) {
                let q = |name: &str| names.iter().position(|x| x == name).filter(|i| *i < n).map(|i| m.position[i]);
                let mut list: Vec<(&str, &str, Isometry3<f64>)> =
                    arm.tree.transforms(q).map(|(j, t)| (j.parent.as_str(), j.child.as_str(), t)).collect();
                list.push((arm.tip.as_str(), "F", arm.n_t_f));
                list.push((arm.tip.as_str(), "S", arm.n_t_s));
                w.write_view(v.tf, now, stamp, |c| views::tf(c, stamp, list.into_iter()))?;
            }
            *js_count += 1;
            Ok(())
        })?;
        self.cmd.drain(w, |_, _, _| Ok(()))?;
        let map = &mut self.map;
        self.contact.drain(w, |m, now, w| {
            let stamp = m.header.source_stamp_ns;
            w.write_view(v.wrench_s, now, stamp, |c| views::stamped6(c, stamp, "S", &m.wrench_s))?;
            map.as_mut().map_or(Ok(()), |map| map.contact(m, now, w))
        })?;
        self.force.drain(w, |m, now, w| {
            let stamp = m.header.source_stamp_ns;
            Ok(w.write_view(v.twist_force, now, stamp, |c| views::stamped6(c, stamp, "S", &m.twist))?)
        })?;
        self.motion.drain(w, |m, now, w| {
            let stamp = m.header.source_stamp_ns;
            Ok(w.write_view(v.twist_motion, now, stamp, |c| views::stamped6(c, stamp, "S", &m.twist))?)
        })?;
        let map = &mut self.map;
        self.status.drain(w, |m, _, _| {
            if let Some(map) = map.as_mut() {
                map.status(m);
            }
            Ok(())
        })?;
        self.act.drain(w, |_, _, _| Ok(()))?;
        self.truth.drain(w, |_, _, _| Ok(()))?;
        self.sim_w.drain(w, |_, _, _| Ok(()))?;
        self.sim_js.drain(w, |_, _, _| Ok(()))?;
        self.sim_cmd.drain(w, |_, _, _| Ok(()))?;
        for u in self.user.iter_mut() {
            u.drain(w)?;
        }
        Ok(())
    }

    /// The views that are sent only now and then, as they stand now (the coverage maps): once
    /// the run is over, so that the recording ends with the whole map.
    pub fn last_views(&mut self, w: &mut S) -> Result<()> {
        match self.map.as_mut() {
            Some(m) => m.write(realtime_ns(), w),
            None => Ok(()),
        }
    }

    /// Per channel: received, written, lost before the tap (the recorder's metadata record).
    pub fn counts(&self, written: &BTreeMap<String, u64>) -> BTreeMap<String, String> {
        let mut out = BTreeMap::new();
        self.raw.counts(written, &mut out);
        self.js.counts(written, &mut out);
        self.cmd.counts(written, &mut out);
        self.contact.counts(written, &mut out);
        self.force.counts(written, &mut out);
        self.motion.counts(written, &mut out);
        self.status.counts(written, &mut out);
        self.act.counts(written, &mut out);
        self.truth.counts(written, &mut out);
        self.sim_w.counts(written, &mut out);
        self.sim_js.counts(written, &mut out);
        self.sim_cmd.counts(written, &mut out);
        for u in &self.user {
            u.counts(written, &mut out);
        }
        out
    }
}

/// An observer's loop: `tick` on a `period` timer (not per message: the graph's producers ring
/// nobody for it) until SIGTERM / SIGINT. Returns the first failure of `tick` (later ticks only
/// repeat it), else the wait set's own outcome.
/// A live sink's loop (the live view's, the ROS 2 views'): polls `taps` onto `sink` every
/// `period` until the process is told to stop, and sends `/robot_description` again every 2 s —
/// live transports have no latched channels, and a client that joins late needs the URDF.
pub fn serve_live<S: Sink + 'static>(
    graph: &Graph,
    taps: &mut Taps<S>,
    sink: &mut S,
    period: std::time::Duration,
) -> Result<Option<anyhow::Error>> {
    const DESCRIBE_EVERY_NS: u64 = 2_000_000_000;
    let mut described = monotonic_ns();
    poll_on_timer(graph, period, || {
        taps.poll(sink)?;
        if monotonic_ns() - described >= DESCRIBE_EVERY_NS {
            taps.describe(sink)?;
            described = monotonic_ns();
        }
        Ok(())
    })
}

pub fn poll_on_timer(
    graph: &Graph,
    period: std::time::Duration,
    mut tick: impl FnMut() -> Result<()>,
) -> Result<Option<anyhow::Error>> {
    let ws = graph.waitset()?;
    let timer = cabwipe_runtime::PeriodicTimer::new(monotonic_ns() + period.as_nanos() as u64, period)?;
    let timer_guard = ws.attach_notification(&timer).map_err(|e| RuntimeError::wait_set("attach the poll timer", e))?;
    let mut failure: Option<anyhow::Error> = None;
    let result = cabwipe_runtime::run_waitset(&ws, |id| {
        if !id.has_event_from(&timer_guard) {
            return CallbackProgression::Continue;
        }
        timer.expirations();
        cabwipe_runtime::keep_going(tick(), &mut failure)
    });
    if failure.is_some() {
        return Ok(failure);
    }
    result?;
    Ok(None)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_taps_cover_every_service_of_the_topology_with_its_type() {
        let mut mine: Vec<(&str, &str)> = super::TAPPED.to_vec();
        let mut table: Vec<(&str, &str)> = cabwipe_graph::EDGES.iter().map(|e| (e.service, e.ty)).collect();
        mine.sort_unstable();
        table.sort_unstable();
        assert_eq!(mine, table);
    }
}
