//! The replayer's ports: the stage's recorded inputs as feeds it publishes, its outputs as
//! sinks that collect what the stage answers and compare it, output by output, with the
//! recorded ones (matched by the sensor sample they descend from).

use crate::topology::Component;
use anyhow::{bail, Result};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_recording::Sink as _;
use cabwipe_recording::{realtime_ns, to_cdr, topic_of, Message, Recording, Stamped, Writer};
use cabwipe_runtime::ZeroCopySend;
use cabwipe_runtime::{Input, Output};
use std::collections::BTreeMap;
use std::fmt::Debug;
use std::time::Duration;

/// Recorded inputs of the stage, published by the replayer.
pub(super) trait Feed {
    fn service(&self) -> &'static str;
    fn len(&self) -> usize;
    fn seq(&self, i: usize) -> u64;
    fn time(&self, i: usize) -> u64;
    fn publish(&self, i: usize) -> Result<()>;
    fn subscribers(&self) -> usize;
}

struct FeedOf<T: Message + Debug + ZeroCopySend> {
    service: &'static str,
    msgs: Vec<Stamped<T>>,
    out: Output<T>,
}

impl<T: Message + Debug + ZeroCopySend> Feed for FeedOf<T> {
    fn service(&self) -> &'static str {
        self.service
    }
    fn len(&self) -> usize {
        self.msgs.len()
    }
    fn seq(&self, i: usize) -> u64 {
        self.msgs[i].msg.header().seq
    }
    fn time(&self, i: usize) -> u64 {
        self.msgs[i].publish_time
    }
    fn publish(&self, i: usize) -> Result<()> {
        Ok(self.out.send(self.msgs[i].msg)?)
    }
    fn subscribers(&self) -> usize {
        self.out.subscribers()
    }
}

/// One recorded output, as the feeding schedule sees it.
#[derive(Debug, Clone)]
pub(super) struct Expected {
    pub(super) sink: usize,
    /// Its index among the sink's compared outputs.
    pub(super) index: usize,
    pub(super) sample: u64,
    pub(super) rank: u32,
    pub(super) deps: Vec<(&'static str, u64)>,
}

/// Per-field difference.
#[derive(Debug, Default, Clone, serde::Serialize)]
pub(super) struct FieldDiff {
    pub(super) max_abs: f64,
    pub(super) rms: f64,
    #[serde(skip)]
    pub(super) sum_sq: f64,
    pub(super) differing: u64,
}

#[derive(Debug, Default, Clone, serde::Serialize)]
pub(super) struct ChannelReport {
    pub(super) recorded: usize,
    pub(super) replayed: usize,
    pub(super) compared: usize,
    pub(super) identical: usize,
    pub(super) differing: usize,
    pub(super) missing: usize,
    pub(super) extra: usize,
    /// Recorded outputs whose inputs are not in the recording (it was cut off before them):
    /// they cannot be replayed, and are neither compared nor missing.
    pub(super) unreplayable: usize,
    /// Outputs not compared (deadline stops), recorded / replayed.
    pub(super) not_compared: (usize, usize),
    pub(super) fields: BTreeMap<String, FieldDiff>,
}

/// The stage's outputs: recorded ones, and those the replayed process publishes.
pub(super) trait Sink {
    fn service(&self) -> &'static str;
    fn expected(&self, sink: usize, out: &mut Vec<Expected>);
    fn drain(&mut self) -> Result<usize>;
    fn replayed(&self) -> usize;
    fn wait(&self, t: Duration) -> Result<()>;
    fn compare(&self) -> ChannelReport;
    fn write(&self, w: &mut Writer) -> Result<()>;
    /// The recorded output `index` cannot be replayed: its inputs were cut off.
    fn unreplayable(&mut self, index: usize);
}

/// What a recorded output names as its inputs: (service, seq) of each.
type Deps<T> = Box<dyn Fn(&T) -> Vec<(&'static str, u64)>>;

struct SinkOf<T: Message + Debug + ZeroCopySend> {
    service: &'static str,
    rank: u32,
    recorded: Vec<Stamped<T>>,
    recorded_skipped: usize,
    replayed: Vec<(u64, T)>,
    replayed_skipped: usize,
    unreplayable: std::collections::HashSet<usize>,
    input: Input<T>,
    /// The inputs a message was computed from.
    deps: Deps<T>,
    /// Outputs that depend on timing, not data: not compared.
    timing: fn(&T) -> bool,
    /// Clears fields that are clock readings.
    mask: fn(&mut T),
}

impl<T: Message + Debug + ZeroCopySend> Sink for SinkOf<T> {
    fn service(&self) -> &'static str {
        self.service
    }
    fn expected(&self, sink: usize, out: &mut Vec<Expected>) {
        for (index, m) in self.recorded.iter().enumerate() {
            // Stops sent by the bridge's watchdog descend from the robot sample, commands from
            // the sensor sample before it: rank orders them as the stage emits them.
            let rank = self.rank + if (self.timing)(&m.msg) { 0 } else { 1 };
            out.push(Expected { sink, index, sample: m.msg.header().source_seq, rank, deps: (self.deps)(&m.msg) });
        }
    }
    fn drain(&mut self) -> Result<usize> {
        let mut got = Vec::new();
        self.input.drain(|m| got.push(m))?;
        let now = realtime_ns();
        let n = got.len();
        for m in got {
            if (self.timing)(&m) {
                self.replayed_skipped += 1;
            } else {
                self.replayed.push((now, m));
            }
        }
        Ok(n)
    }
    fn replayed(&self) -> usize {
        self.replayed.len()
    }
    fn wait(&self, t: Duration) -> Result<()> {
        Ok(self.input.wait(t)?)
    }
    fn compare(&self) -> ChannelReport {
        // Outputs are matched by the sensor sample they descend from (in order within one
        // sample): an output the replayed stage skipped, or added, does not shift the others.
        let mut by_sample: std::collections::HashMap<u64, std::collections::VecDeque<usize>> = Default::default();
        for (i, (_, m)) in self.replayed.iter().enumerate() {
            by_sample.entry(m.header().source_seq).or_default().push_back(i);
        }
        let mut pairs = Vec::with_capacity(self.recorded.len());
        for (i, m) in self.recorded.iter().enumerate() {
            if self.unreplayable.contains(&i) {
                continue;
            }
            if let Some(j) = by_sample.get_mut(&m.msg.header().source_seq).and_then(|q| q.pop_front()) {
                pairs.push((i, j));
            }
        }
        let n = pairs.len();
        let mut r = ChannelReport {
            recorded: self.recorded.len(),
            replayed: self.replayed.len(),
            compared: n,
            missing: self.recorded.len() - self.unreplayable.len() - n,
            unreplayable: self.unreplayable.len(),
            extra: self.replayed.len() - n,
            not_compared: (self.recorded_skipped, self.replayed_skipped),
            ..Default::default()
        };
        for (i, j) in pairs {
            let (mut a, mut b) = (self.recorded[i].msg, self.replayed[j].1);
            (self.mask)(&mut a);
            (self.mask)(&mut b);
            if to_cdr(&a) == to_cdr(&b) {
                r.identical += 1;
                continue;
            }
            r.differing += 1;
            let mut fa = Vec::new();
            a.fields(&mut |name, k, v| fa.push((name.to_string(), k, v)));
            let mut fb = Vec::new();
            b.fields(&mut |_, _, v| fb.push(v));
            for ((name, k, va), vb) in fa.into_iter().zip(fb) {
                let d = (va - vb).abs();
                if d > 0.0 || (va.is_nan() != vb.is_nan()) {
                    let key = match k {
                        Some(i) => format!("{name}[{i}]"),
                        None => name,
                    };
                    let e = r.fields.entry(key).or_default();
                    e.max_abs = e.max_abs.max(if d.is_nan() { f64::INFINITY } else { d });
                    e.sum_sq += d * d;
                    e.differing += 1;
                }
            }
        }
        for f in r.fields.values_mut() {
            f.rms = (f.sum_sq / n.max(1) as f64).sqrt();
        }
        r
    }
    fn unreplayable(&mut self, index: usize) {
        self.unreplayable.insert(index);
    }
    fn write(&self, w: &mut Writer) -> Result<()> {
        let ch = w.channel::<T>(&topic_of(self.service))?;
        for (t, m) in &self.replayed {
            w.write(ch, m, *t)?;
        }
        Ok(())
    }
}

fn never<T>(_: &T) -> bool {
    false
}
fn keep<T>(_: &mut T) {}

// The ports of one output channel and how its messages are matched: one argument each.
#[allow(clippy::too_many_arguments)]
fn sink<T: Message + Debug + ZeroCopySend>(
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
    service: &'static str,
    rank: u32,
    deps: impl Fn(&T) -> Vec<(&'static str, u64)> + 'static,
    timing: fn(&T) -> bool,
    mask: fn(&mut T),
) -> Result<Box<dyn Sink>> {
    let all = rec.topic::<T>(&topic_of(service))?;
    let (recorded, skipped): (Vec<_>, Vec<_>) = all.into_iter().partition(|m| !timing(&m.msg));
    Ok(Box::new(SinkOf {
        service,
        rank,
        recorded,
        recorded_skipped: skipped.len(),
        replayed: Vec::new(),
        replayed_skipped: 0,
        unreplayable: Default::default(),
        input: Input::open(node, graph, service)?,
        deps: Box::new(deps),
        timing,
        mask,
    }))
}

/// The recorded messages of `source` published on it, known by the input `service` the stage's
/// outputs name (the same, unless the manifest remapped the input to a user node's output).
fn feed<T: Message + Debug + ZeroCopySend>(
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
    service: &'static str,
    source: &str,
) -> Result<Box<dyn Feed>> {
    Ok(Box::new(FeedOf {
        service,
        msgs: rec.topic::<T>(&topic_of(source))?,
        out: Output::<T>::open(node, graph, source)?,
    }))
}

fn deadline_stop(c: &JointVelocityCommand) -> bool {
    c.limited & COMMAND_DEADLINE_STOP != 0
}

pub(super) type Ports = (Vec<Box<dyn Feed>>, Vec<Box<dyn Sink>>);

/// The stage's recorded inputs, and its outputs with what each was computed from.
pub(super) fn ports(
    stage: Component,
    m: &crate::manifest::Manifest,
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
) -> Result<Ports> {
    let mut feeds: Vec<Box<dyn Feed>> = Vec::new();
    // The inputs and their types from the topology table (read where the manifest wired them);
    // the type picks the typed feed.
    for (service, ty) in stage.inputs() {
        let source = m.input_service(stage, service);
        feeds.push(cabwipe_graph::with_message_type!(ty, T => feed::<T>(node, graph, rec, service, &source)?,
            else bail!("replay cannot feed `{service}` ({ty})")));
    }
    Ok((feeds, sinks(stage, node, graph, rec)?))
}

/// The stage's outputs, each with the inputs it names (its lineage), its rank among the outputs
/// of one sample, and what differs between runs by design (zeroed before the comparison).
fn sinks(
    stage: Component,
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
) -> Result<Vec<Box<dyn Sink>>> {
    let contact = |m: &ContactState| vec![(RAW_WRENCH, m.wrench_seq), (JOINT_STATE, m.joint_state_seq)];
    Ok(match stage {
        Component::Sensor => vec![sink::<RawWrench>(
            node,
            graph,
            rec,
            RAW_WRENCH,
            0,
            |m| vec![(SIM_TRUE_WRENCH, m.header.source_seq)],
            never,
            |m| m.header.origin_wall_ns = 0,
        )?],
        Component::FrameTransform => {
            vec![sink::<ContactState>(node, graph, rec, CONTACT_STATE, 0, contact, never, keep)?]
        }
        Component::Admittance => {
            vec![sink::<ForceTwist>(
                node,
                graph,
                rec,
                FORCE_TWIST,
                0,
                |m| vec![(CONTACT_STATE, m.contact_seq)],
                never,
                keep,
            )?]
        }
        Component::PathTracker => vec![
            sink::<MotionTwist>(
                node,
                graph,
                rec,
                MOTION_TWIST,
                0,
                |m| vec![(CONTACT_STATE, m.contact_seq)],
                never,
                keep,
            )?,
            sink::<TrackingStatus>(
                node,
                graph,
                rec,
                TRACKING_STATUS,
                2,
                |m| vec![(CONTACT_STATE, m.contact_seq)],
                never,
                keep,
            )?,
        ],
        Component::IkSolver => vec![sink::<JointVelocityCommand>(
            node,
            graph,
            rec,
            JOINT_COMMAND,
            0,
            |m| {
                vec![
                    (JOINT_STATE, m.joint_state_seq),
                    (FORCE_TWIST, m.force_twist_seq),
                    (MOTION_TWIST, m.motion_twist_seq),
                ]
            },
            never,
            keep,
        )?],
        Component::ActuatorBridge => bridge_sinks(node, graph, rec)?,
        Component::Sim | Component::Recorder | Component::Gateway => bail!("`{}` cannot be replayed", stage.name()),
    })
}

/// The bridge's outputs. Per robot sample: the watchdog's stop (if any), then the joint state;
/// the command of that sample comes later (it needs the joint state), then its status.
fn bridge_sinks(
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
) -> Result<Vec<Box<dyn Sink>>> {
    Ok(vec![
        // Per robot sample: the watchdog's stop (if any), then the joint state; the command
        // of that sample comes later (it needs the joint state), then its status.
        sink::<JointState>(
            node,
            graph,
            rec,
            JOINT_STATE,
            1,
            |m| vec![(SIM_JOINT_STATE, m.header.source_seq)],
            never,
            keep,
        )?,
        sink::<JointVelocityCommand>(
            node,
            graph,
            rec,
            SIM_JOINT_COMMAND,
            2,
            |m| {
                if m.limited & COMMAND_WATCHDOG_STOP != 0 {
                    vec![(SIM_JOINT_STATE, m.header.source_seq)]
                } else {
                    vec![(JOINT_COMMAND, m.header.seq)]
                }
            },
            deadline_stop,
            keep,
        )?,
        sink::<ActuatorStatus>(
            node,
            graph,
            rec,
            ACTUATOR_STATUS,
            4,
            |m| vec![(JOINT_COMMAND, m.command_seq)],
            never,
            |m| m.latency_ns = 0,
        )?,
    ])
}

/// The components a recording replays one at a time: the six stages.
pub const REPLAYABLE: [Component; 6] = Component::STAGES;

/// A user node's recorded inputs and outputs. Its outputs name no inputs (the SDK writes only the
/// lineage): each is taken to need, on every input, the last recorded message of its sensor
/// sample or an earlier one — what a node that answers each sample sees.
pub(super) fn user_ports(
    u: &crate::nodes::UserNode,
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
) -> Result<Ports> {
    let mut feeds: Vec<Box<dyn Feed>> = Vec::new();
    let mut lineage: Vec<(&'static str, Vec<(u64, u64)>)> = Vec::new();
    for i in &u.spec.inputs {
        let service = crate::nodes::intern(&i.service);
        let (f, samples): (Box<dyn Feed>, Vec<(u64, u64)>) = cabwipe_graph::with_message_type!(i.ty.as_str(), T => {
            let msgs = rec.topic::<T>(&topic_of(service))?;
            let l = msgs.iter().map(|m| Message::header(&m.msg)).map(|h| (h.source_seq, h.seq)).collect();
            (feed::<T>(node, graph, rec, service, service)?, l)
        }, else bail!("replay cannot feed `{service}` ({})", i.ty));
        lineage.push((service, samples));
        feeds.push(f);
    }
    let lineage = std::rc::Rc::new(lineage);
    let mut sinks: Vec<Box<dyn Sink>> = Vec::new();
    for (k, o) in u.spec.outputs.iter().enumerate() {
        let service = crate::nodes::intern(&o.service);
        let l = lineage.clone();
        let deps = move |h: &Header| -> Vec<(&'static str, u64)> {
            l.iter()
                .filter_map(|(s, v)| {
                    let at = v.partition_point(|(src, _)| *src <= h.source_seq);
                    (at > 0).then(|| (*s, v[at - 1].1))
                })
                .collect()
        };
        sinks.push(cabwipe_graph::with_message_type!(o.ty.as_str(),
            T => sink::<T>(node, graph, rec, service, 2 * k as u32, move |m: &T| deps(Message::header(m)), never, keep)?,
            else bail!("replay cannot compare `{service}` ({})", o.ty)));
    }
    Ok((feeds, sinks))
}
