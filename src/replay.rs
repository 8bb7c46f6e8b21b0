//! `cabwipe replay FILE.mcap --component NAME`: one stage's real process, alone in its own
//! graph, fed the inputs it was fed during the recorded run; its outputs are recorded and
//! compared with the recorded ones.
//!
//! Feeding order. Every output names the inputs it was computed from (sequence numbers), and
//! descends from one sensor sample. The recorded outputs are taken in causal order (by sample,
//! then by the order the stage emits them within a sample); before each one, every input up to
//! those it names is published, in recorded order — so the stage sees each input after the same
//! inputs and outputs as it did in the run. With `--fast` the replayer then waits for the stage's
//! answer before going on (lockstep, as fast as the stage answers); with `--speed X` the inputs
//! are published at their samples' recorded times scaled by 1/X, without waiting.
//!
//! Comparison. Outputs are matched per channel by the sensor sample they descend from (in order
//! within a sample) and compared as CDR bytes: bit-identical or not. Lockstep (`--fast`) replay
//! with unchanged parameters is bit-identical; at recorded timing a stage may skip stale inputs
//! as in any run (the IK solves only the newest pair), which then shows as differences.
//! Fields that are clock readings are not compared (the sensor's acquisition time
//! `header.origin_wall_ns`, the bridge's `latency_ns`), nor the actuator bridge's deadline stops
//! (`COMMAND_DEADLINE_STOP`: sent because the wall clock ran, not because of the data).

use crate::manifest::Restart;
use crate::process::{signal, spawn, Planned, SpawnOptions};
use crate::topology::Stage;
use anyhow::{bail, Context, Result};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_recording::{realtime_ns, to_cdr, topic_of, Message, Recording, RecordingInfo, Stamped, Writer};
use cabwipe_runtime::ZeroCopySend;
use cabwipe_runtime::{Graph, Input, Output};
use std::collections::BTreeMap;
use std::fmt::Debug;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// A recording made with `cabwipe launch --record`.
    file: PathBuf,
    /// The stage to re-run: sensor, frame_transform, admittance, path_tracker, ik_solver,
    /// actuator_bridge.
    #[arg(long)]
    component: String,
    /// Change a manifest parameter for the replay (repeatable), e.g. `admittance.kz=-0.05`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Publish the inputs at their recorded timing, this many times faster (default 1).
    #[arg(long, conflicts_with = "fast")]
    speed: Option<f64>,
    /// Lockstep: each input as soon as the stage has answered the previous ones.
    #[arg(long)]
    fast: bool,
    /// Record the replayed stage's outputs to this MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    out: Option<PathBuf>,
    /// Print the result as one JSON object.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// Recorded inputs of the stage, published by the replayer.
trait Feed {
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
struct Expected {
    sink: usize,
    /// Its index among the sink's compared outputs.
    index: usize,
    sample: u64,
    rank: u32,
    deps: Vec<(&'static str, u64)>,
}

/// Per-field difference.
#[derive(Debug, Default, Clone, serde::Serialize)]
struct FieldDiff {
    max_abs: f64,
    rms: f64,
    #[serde(skip)]
    sum_sq: f64,
    differing: u64,
}

#[derive(Debug, Default, Clone, serde::Serialize)]
struct ChannelReport {
    recorded: usize,
    replayed: usize,
    compared: usize,
    identical: usize,
    differing: usize,
    missing: usize,
    extra: usize,
    /// Recorded outputs whose inputs are not in the recording (it was cut off before them):
    /// they cannot be replayed, and are neither compared nor missing.
    unreplayable: usize,
    /// Outputs not compared (deadline stops), recorded / replayed.
    not_compared: (usize, usize),
    fields: BTreeMap<String, FieldDiff>,
}

/// The stage's outputs: recorded ones, and those the replayed process publishes.
trait Sink {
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
    deps: fn(&T) -> Vec<(&'static str, u64)>,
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
    deps: fn(&T) -> Vec<(&'static str, u64)>,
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
        deps,
        timing,
        mask,
    }))
}

fn feed<T: Message + Debug + ZeroCopySend>(
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
    service: &'static str,
) -> Result<Box<dyn Feed>> {
    Ok(Box::new(FeedOf {
        service,
        msgs: rec.topic::<T>(&topic_of(service))?,
        out: Output::<T>::open(node, graph, service)?,
    }))
}

fn deadline_stop(c: &JointVelocityCommand) -> bool {
    c.limited & COMMAND_DEADLINE_STOP != 0
}

type Ports = (Vec<Box<dyn Feed>>, Vec<Box<dyn Sink>>);

/// The stage's recorded inputs, and its outputs with what each was computed from.
fn ports(
    stage: Stage,
    node: &cabwipe_runtime::GraphNode,
    graph: &cabwipe_runtime::Graph,
    rec: &Recording,
) -> Result<Ports> {
    let mut feeds: Vec<Box<dyn Feed>> = Vec::new();
    // The inputs and their types from the topology table; the type picks the typed feed.
    for (service, ty) in stage.inputs() {
        feeds.push(match ty {
            "RawWrench" => feed::<RawWrench>(node, graph, rec, service)?,
            "JointState" => feed::<JointState>(node, graph, rec, service)?,
            "JointVelocityCommand" => feed::<JointVelocityCommand>(node, graph, rec, service)?,
            "ContactState" => feed::<ContactState>(node, graph, rec, service)?,
            "ForceTwist" => feed::<ForceTwist>(node, graph, rec, service)?,
            "MotionTwist" => feed::<MotionTwist>(node, graph, rec, service)?,
            other => bail!("replay cannot feed `{service}` ({other})"),
        });
    }
    let contact = |m: &ContactState| vec![(RAW_WRENCH, m.wrench_seq), (JOINT_STATE, m.joint_state_seq)];
    let sinks: Vec<Box<dyn Sink>> = match stage {
        Stage::Sensor => vec![sink::<RawWrench>(
            node,
            graph,
            rec,
            RAW_WRENCH,
            0,
            |m| vec![(SIM_TRUE_WRENCH, m.header.source_seq)],
            never,
            |m| m.header.origin_wall_ns = 0,
        )?],
        Stage::FrameTransform => vec![sink::<ContactState>(node, graph, rec, CONTACT_STATE, 0, contact, never, keep)?],
        Stage::Admittance => {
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
        Stage::PathTracker => vec![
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
        Stage::IkSolver => vec![sink::<JointVelocityCommand>(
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
        Stage::ActuatorBridge => vec![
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
        ],
        Stage::Sim | Stage::Recorder => bail!("`{}` cannot be replayed", stage.name()),
    };
    Ok((feeds, sinks))
}

pub const REPLAYABLE: [Stage; 6] = [
    Stage::Sensor,
    Stage::FrameTransform,
    Stage::Admittance,
    Stage::PathTracker,
    Stage::IkSolver,
    Stage::ActuatorBridge,
];

pub fn run(a: &ReplayArgs) -> Result<ExitCode> {
    let names: Vec<&str> = REPLAYABLE.iter().map(|s| s.name()).collect();
    let stage = Stage::from_name(&a.component)
        .filter(|s| REPLAYABLE.contains(s))
        .with_context(|| format!("--component `{}`: not a stage (stages: {})", a.component, names.join(", ")))?;
    if let Some(s) = a.speed {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--speed {s}: must be a positive number");
        }
    }
    if let Some(out) = &a.out {
        if same_file(out, &a.file) {
            bail!("--out {}: that is the recording being replayed; write the replay elsewhere", out.display());
        }
    }
    let rec = crate::recorded::open(&a.file)?;
    let counts = rec.counts();
    for (service, _) in stage.inputs().into_iter().chain(stage.outputs()) {
        if counts.get(&topic_of(service)).copied().unwrap_or(0) == 0 {
            bail!(
                "{}: component `{}` is not in the recording (no messages on {})",
                a.file.display(),
                stage.name(),
                topic_of(service)
            );
        }
    }
    let dir = crate::tempdir::TempDir::new("replay")?;
    let m = crate::recorded::manifest(&rec, &a.sets, &dir.0)?;
    let seed: u64 =
        rec.metadata[cabwipe_recording::META_RUN].get("seed").and_then(|s| s.parse().ok()).unwrap_or(m.raw.run.seed);

    let graph = Graph::unique();
    // Declared before the node and the ports: dropped after them, on every way out.
    let _release = cabwipe_runtime::ReleaseOnDrop(graph.clone());
    let node = graph.node("replay")?;
    let (feeds, mut sinks) = ports(stage, &node, &graph, &rec)?;
    let mut expected = Vec::new();
    for (i, s) in sinks.iter().enumerate() {
        s.expected(i, &mut expected);
    }
    expected.sort_by_key(|e| (e.sample, e.rank, e.index));
    let total_inputs: usize = feeds.iter().map(|f| f.len()).sum();

    let planned = Planned { stage, command: None, restart: Restart::Never, max_restarts: 0, backoff_ms: 0 };
    let opts = SpawnOptions {
        manifest: &m.path,
        graph: &graph,
        seed: Some(seed),
        lockstep: false,
        lockstep_peers: Vec::new(),
        rt_priority: 0,
        cpus: Vec::new(),
        record: None,
        uds_dir: None,
    };
    let (mut child, last_error) = spawn(&planned, &opts, 0, None)?;
    let pid = child.id();
    let died = |child: &mut std::process::Child| -> Option<String> {
        match child.try_wait() {
            Ok(Some(st)) => Some(format!(
                "component `{}` exited ({st}): {}",
                stage.name(),
                last_error.lock().map(|e| e.clone()).unwrap_or_default()
            )),
            _ => None,
        }
    };
    // Ready when its subscribers are connected to every feed.
    let t0 = Instant::now();
    while feeds.iter().any(|f| f.subscribers() == 0) {
        if let Some(e) = died(&mut child) {
            bail!(e);
        }
        if t0.elapsed() > Duration::from_secs(10) {
            signal(pid, libc::SIGKILL);
            bail!("component `{}` did not subscribe to its inputs within 10 s", stage.name());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(20));

    let bar = if a.quiet || a.json {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(expected.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("replay {prefix} [{bar:40}] {pos}/{len} outputs {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_prefix(stage.name());
        b
    };
    let mut cursor = vec![0usize; feeds.len()];
    let mut unresolved = 0usize;
    let mut unreplayable = 0usize;
    let mut timeouts = 0usize;
    let mut unpublished = 0usize;
    let start = Instant::now();
    let result = (|| -> Result<()> {
        if a.fast {
            for (k, e) in expected.iter().enumerate() {
                let mut cut_off = false;
                for (service, seq) in &e.deps {
                    let Some(fi) = feeds.iter().position(|f| f.service() == *service) else { continue };
                    let f = &feeds[fi];
                    match (cursor[fi]..f.len()).find(|&i| f.seq(i) == *seq) {
                        Some(last) => {
                            for i in cursor[fi]..=last {
                                f.publish(i)?;
                            }
                            cursor[fi] = last + 1;
                        }
                        // Beyond the last recorded input: the recording ends before it.
                        None if f.len() == 0 || *seq > f.seq(f.len() - 1) => cut_off = true,
                        None => unresolved += 1,
                    }
                }
                if cut_off {
                    sinks[e.sink].unreplayable(e.index);
                    unreplayable += 1;
                    continue;
                }
                // Wait for this output (1 s, then it counts as missing). A stage may hold an
                // input until a later one comes (frame_transform releases a wrench whose joint
                // state never came when the next wrench arrives): after 50 ms without an answer,
                // the next recorded input is published, and so on every 50 ms.
                let waiting = Instant::now();
                let deadline = waiting + Duration::from_secs(1);
                let mut nudged = 0u32;
                loop {
                    for s in sinks.iter_mut() {
                        s.drain()?;
                    }
                    if sinks[e.sink].replayed() > e.index {
                        break;
                    }
                    if Instant::now() >= deadline {
                        timeouts += 1;
                        break;
                    }
                    if waiting.elapsed() > Duration::from_millis(50) * (nudged + 1) {
                        nudged += 1;
                        // The input that released it is one the next output needs: the first of
                        // those, in the order the stage's outputs name them; else the earliest.
                        let needed = expected.get(k + 1).and_then(|n| {
                            n.deps.iter().find_map(|(service, seq)| {
                                let fi = feeds.iter().position(|f| f.service() == *service)?;
                                (cursor[fi] < feeds[fi].len() && feeds[fi].seq(cursor[fi]) <= *seq).then_some(fi)
                            })
                        });
                        let next = needed.or_else(|| {
                            (0..feeds.len())
                                .filter(|&fi| cursor[fi] < feeds[fi].len())
                                .min_by_key(|&fi| feeds[fi].time(cursor[fi]))
                        });
                        if let Some(fi) = next {
                            feeds[fi].publish(cursor[fi])?;
                            cursor[fi] += 1;
                        }
                    }
                    // Spin for the first 2 ms (an answer takes tens of µs; a wake-up from a
                    // blocking wait costs as much again), then block.
                    if deadline - Instant::now() < Duration::from_millis(998) {
                        if let Some(err) = died(&mut child) {
                            bail!(err);
                        }
                        sinks[e.sink].wait(Duration::from_millis(5))?;
                    } else {
                        std::hint::spin_loop();
                    }
                }
                if timeouts > 20 {
                    bail!("component `{}` stopped answering (20 outputs missing)", stage.name());
                }
                if k % 256 == 0 {
                    bar.set_position(k as u64);
                }
            }
            // Inputs after the last recorded output are not published: their outputs were
            // never recorded (the run was being stopped).
            unpublished = feeds.iter().enumerate().map(|(fi, f)| f.len() - cursor[fi]).sum();
        } else {
            // Recorded timing: every input at its sample's time / speed, in that order.
            let speed = a.speed.unwrap_or(1.0);
            let mut order: Vec<(u64, usize, usize)> = Vec::with_capacity(total_inputs);
            for (fi, f) in feeds.iter().enumerate() {
                for i in 0..f.len() {
                    order.push((f.time(i), fi, i));
                }
            }
            order.sort();
            let t_first = order.first().map_or(0, |o| o.0);
            bar.set_length(order.len() as u64);
            for (k, (t, fi, i)) in order.iter().enumerate() {
                let due = start + Duration::from_secs_f64((t - t_first) as f64 * 1e-9 / speed);
                while Instant::now() < due {
                    for s in sinks.iter_mut() {
                        s.drain()?;
                    }
                    let left = due.saturating_duration_since(Instant::now());
                    std::thread::sleep(left.min(Duration::from_millis(1)));
                }
                feeds[*fi].publish(*i)?;
                if k % 256 == 0 {
                    bar.set_position(k as u64);
                }
            }
        }
        // The last answers.
        let quiet_since = Instant::now();
        while quiet_since.elapsed() < Duration::from_millis(200) {
            let mut n = 0;
            for s in sinks.iter_mut() {
                n += s.drain()?;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        Ok(())
    })();
    let wall = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    signal(pid, libc::SIGTERM);
    let _ = child.wait();
    drop(feeds);
    graph.release();
    result?;

    let mut channels = BTreeMap::new();
    let mut all_identical = true;
    for s in &sinks {
        let r = s.compare();
        // Extra outputs (answers to inputs whose answers the recording does not have, e.g. at
        // its end) are reported, not held against the replay.
        all_identical &= r.differing == 0 && r.missing == 0;
        channels.insert(topic_of(s.service()), r);
    }
    if let Some(out) = &a.out {
        let mut run = rec.metadata[cabwipe_recording::META_RUN].clone();
        run.insert("replay_of".into(), a.file.display().to_string());
        run.insert("component".into(), stage.name().into());
        run.insert("sets".into(), a.sets.join(" "));
        let info = RecordingInfo {
            manifest_text: std::fs::read_to_string(&m.path)?,
            urdf_text: rec.attachment_text(cabwipe_recording::ATTACH_URDF)?,
            run,
        };
        let mut w = Writer::create(out, &info)?;
        for s in &sinks {
            s.write(&mut w)?;
        }
        w.finish(BTreeMap::new())?;
    }
    let recorded_s = {
        let t: Vec<u64> = expected.iter().map(|e| e.sample).collect();
        let period = 1.0 / m.raw.run.rate_hz;
        (t.iter().max().copied().unwrap_or(0) - t.iter().min().copied().unwrap_or(0)) as f64 * period
    };
    let v = serde_json::json!({
        "file": a.file.display().to_string(),
        "recording_closed_cleanly": rec.clean,
        "component": stage.name(),
        "mode": if a.fast { "fast".to_string() } else { format!("speed {}", a.speed.unwrap_or(1.0)) },
        "sets": a.sets,
        "inputs_published": total_inputs,
        "unresolved_inputs": unresolved,
        "unreplayable_outputs": unreplayable,
        "inputs_not_published": unpublished,
        "bit_identical": all_identical,
        "channels": channels,
        "wall_time_s": wall,
        "recorded_time_s": recorded_s,
        "speedup": recorded_s / wall.max(1e-9),
        "out": a.out.as_ref().map(|p| p.display().to_string()),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_result(&v, &channels);
    }
    // Bit identity is what lockstep replay guarantees; at recorded timing the stage may, as in any
    // run, skip stale inputs, and the report says what that changed.
    Ok(if a.sets.is_empty() && a.fast && !all_identical { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// Whether two paths name the same file (also through links): an `--out` must not overwrite the
/// recording it is made from.
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

fn print_result(v: &serde_json::Value, channels: &BTreeMap<String, ChannelReport>) {
    println!(
        "replay of {} from {} ({}): {:.1} s of recording in {:.2} s ({:.0}x)",
        v["component"].as_str().unwrap_or(""),
        v["file"].as_str().unwrap_or(""),
        v["mode"].as_str().unwrap_or(""),
        v["recorded_time_s"].as_f64().unwrap_or(0.0),
        v["wall_time_s"].as_f64().unwrap_or(0.0),
        v["speedup"].as_f64().unwrap_or(0.0)
    );
    for (topic, r) in channels {
        println!(
            "  {topic:<20} compared {:>6}  identical {:>6}  differing {:>6}  missing {:>4}  extra {:>4}{}",
            r.compared,
            r.identical,
            r.differing,
            r.missing,
            r.extra,
            if r.unreplayable > 0 {
                format!("  not replayable (inputs cut off) {}", r.unreplayable)
            } else {
                String::new()
            }
        );
        let mut f: Vec<(&String, &FieldDiff)> = r.fields.iter().collect();
        f.sort_by(|a, b| b.1.max_abs.total_cmp(&a.1.max_abs));
        for (name, d) in f.iter().take(8) {
            println!("      {name:<28} max {:.3e}  rms {:.3e}  ({} messages)", d.max_abs, d.rms, d.differing);
        }
    }
    if v["bit_identical"].as_bool() == Some(true) {
        println!("  every compared output is bit-identical to the recording");
    }
}
