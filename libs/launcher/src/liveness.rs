//! Which component is alive but silent, and whether the graph keeps its cycle.
//!
//! The supervisor sees a component that exits. A component that is alive but produces nothing —
//! stopped, deadlocked, or cut off from the graph's shared memory — is found here, from what the
//! launcher's monitor sees anyway: a stage is *hung* when every one of its inputs has flowed
//! within `stall_timeout_s` while none of its outputs has. Only the first silent stage of the
//! chain is blamed (the ones behind it are silent because it is). The plant is the robot's clock:
//! when it publishes nothing for that long, the whole graph is stalled.
//!
//! A lockstep graph has no flow to judge by: the plant waits for the answer to one sample at a
//! time, so when a stage stops answering everything is silent. There the *holder* is blamed
//! instead: once the plant has been silent for the timeout, the stage that has been given the
//! outstanding sample (its inputs' newest sample is newer than its answers') but has answered
//! nothing. Its restart tells the plant the sample is lost (see `crate::skips`).
//!
//! [`MissedWindow`] turns the plant's count of missed control cycles into a rate over a sliding
//! window, so that a run which keeps missing its cycles ends with a named fault instead of a clean
//! "duration reached".

use crate::topology::Component;
use cabwipe_interfaces::services::*;
use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

/// The monitored service that flows whenever `service` does (see [`crate::topology::Edge`]); a
/// user node's output is monitored itself.
fn seen_as(service: &'static str) -> Option<&'static str> {
    match crate::topology::edge(service) {
        Some(e) => Some(e.seen_as),
        None => Some(service),
    }
}

/// A component found alive but silent.
#[derive(Debug, Clone, PartialEq)]
pub struct Hung {
    pub name: &'static str,
    pub silent_for: Duration,
}

/// A component as liveness judges it: its name, the services it reads as wired (a built-in
/// stage may read a user node's output), and those it publishes.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    pub name: &'static str,
    pub inputs: Vec<&'static str>,
    pub outputs: Vec<&'static str>,
    /// The plant: never judged itself (a silent plant is a stalled graph).
    pub plant: bool,
}

impl Judged {
    /// A built-in stage with the topology's wiring.
    pub fn stage(s: Component) -> Judged {
        Judged {
            name: s.name(),
            inputs: s.inputs().iter().map(|(i, _)| *i).collect(),
            outputs: s.outputs().iter().map(|(o, _)| *o).collect(),
            plant: s == Component::Sim,
        }
    }

    /// The inputs that give it a sample to answer, and the outputs by which it answers: for the
    /// actuator bridge the command and its status (it also reads the robot and publishes the
    /// joint state of a sample before the sample's command arrives), else all of them.
    fn given_and_answers(&self) -> (Vec<&'static str>, Vec<&'static str>) {
        if self.name == Component::ActuatorBridge.name() {
            return (vec![JOINT_COMMAND], vec![ACTUATOR_STATUS]);
        }
        (self.inputs.clone(), self.outputs.clone())
    }
}

/// `judged` in data-flow order: each after the components it reads from (the plant and the
/// actuator bridge, the graph's delays, excepted), otherwise as given — so that the first silent
/// component of the chain, a user node among the stages too, is the one blamed.
pub fn data_flow_order(judged: Vec<Judged>) -> Vec<Judged> {
    let delay = |j: &Judged| j.plant || j.name == Component::ActuatorBridge.name();
    let mut rest = judged;
    let mut out: Vec<Judged> = Vec::with_capacity(rest.len());
    while !rest.is_empty() {
        let ready = |j: &Judged, pending: &[Judged]| {
            !pending.iter().any(|p| !delay(p) && p.name != j.name && p.outputs.iter().any(|o| j.inputs.contains(o)))
        };
        // The first whose feeders are all placed; in a cycle (refused by the manifest) the first.
        let i = (0..rest.len()).find(|&i| ready(&rest[i], &rest)).unwrap_or(0);
        out.push(rest.remove(i));
    }
    out
}

/// Last sightings of every monitored service and of every component's start.
#[derive(Debug)]
pub struct Liveness {
    timeout: Duration,
    lockstep: bool,
    seen: BTreeMap<&'static str, Instant>,
    /// Newest plant sample (`header.source_seq`) each monitored service has carried.
    newest: BTreeMap<&'static str, u64>,
    started: BTreeMap<&'static str, Instant>,
    /// When each service began to flow again after a silence of `timeout` (or first flowed).
    resumed: BTreeMap<&'static str, Instant>,
}

impl Liveness {
    pub fn new(timeout: Duration, lockstep: bool) -> Liveness {
        Liveness {
            timeout,
            lockstep,
            seen: BTreeMap::new(),
            newest: BTreeMap::new(),
            started: BTreeMap::new(),
            resumed: BTreeMap::new(),
        }
    }

    /// A message of `service` descending from plant sample `source_seq` was seen.
    pub fn seen_sample(&mut self, service: &'static str, source_seq: u64) {
        let e = self.newest.entry(service).or_insert(source_seq);
        *e = (*e).max(source_seq);
    }

    fn newest(&self, service: &'static str) -> Option<u64> {
        seen_as(service).and_then(|s| self.newest.get(s)).copied()
    }

    /// `n` new messages of `service` were seen at `now`.
    pub fn seen(&mut self, service: &'static str, n: usize, now: Instant) {
        if n > 0 {
            if let Some(prev) = self.seen.insert(service, now) {
                if now.duration_since(prev) < self.timeout {
                    return;
                }
            }
            self.resumed.insert(service, now);
        }
    }

    /// A component (re)started at `now`: it is given `timeout` before it is judged.
    pub fn started(&mut self, name: &'static str, now: Instant) {
        self.started.insert(name, now);
    }

    /// The launcher itself was not running (stopped, or descheduled) until `now`: nothing it did
    /// not see can be held against the components, so every clock starts again.
    pub fn resume(&mut self, now: Instant) {
        for t in self.seen.values_mut().chain(self.started.values_mut()).chain(self.resumed.values_mut()) {
            *t = now;
        }
    }

    fn fresh(&self, service: &'static str, now: Instant) -> bool {
        seen_as(service).and_then(|s| self.seen.get(s)).is_some_and(|t| now.duration_since(*t) < self.timeout)
    }

    /// The first stage of `stages` (in data-flow order) whose inputs all flow while its outputs
    /// have been silent for `timeout`, among those running for at least that long. In lockstep:
    /// the stage holding the outstanding sample, once the plant has been silent that long.
    pub fn hung(&self, stages: &[Judged], now: Instant) -> Option<Hung> {
        if self.lockstep {
            let silent_for = self.plant_stalled(now)?;
            let stage = stages.iter().find(|s| self.holds_sample(s))?;
            return Some(Hung { name: stage.name, silent_for });
        }
        for stage in stages {
            if stage.plant || stage.outputs.is_empty() {
                continue;
            }
            let Some(start) = self.started.get(stage.name) else { continue };
            if now.duration_since(*start) < self.timeout {
                continue;
            }
            let inputs_flow = stage.inputs.iter().all(|s| self.fresh(s, now));
            let outputs_flow = stage.outputs.iter().any(|s| self.fresh(s, now));
            // An input that began to flow again less than `timeout` ago (a user node upstream
            // restarted after a silence) gives the stage that long to answer it.
            let input_resumed =
                stage.inputs.iter().filter_map(|s| seen_as(s).and_then(|s| self.resumed.get(s))).max().copied();
            let answering = input_resumed.is_some_and(|r| now.duration_since(r) < self.timeout);
            if inputs_flow && !outputs_flow && !answering {
                let last = stage
                    .outputs
                    .iter()
                    .filter_map(|s| seen_as(s).and_then(|s| self.seen.get(s)))
                    .max()
                    .copied()
                    .unwrap_or(*start);
                // Its inputs went on for a while after its last output: when a stage upstream
                // stops, the last input and the last answer to it are seen a monitor tick
                // apart, and that is no hang.
                let newest_input = stage.inputs.iter().filter_map(|s| seen_as(s).and_then(|s| self.seen.get(s))).min();
                if newest_input.is_some_and(|t| t.saturating_duration_since(last) < self.timeout / 2) {
                    continue;
                }
                return Some(Hung { name: stage.name, silent_for: now.duration_since(last) });
            }
        }
        None
    }

    /// Whether `stage` has been given a newer sample than any it has answered (given: on every
    /// one of its inputs, as it needs them all).
    fn holds_sample(&self, stage: &Judged) -> bool {
        if stage.plant || stage.outputs.is_empty() {
            return false;
        }
        let (inputs, outputs) = stage.given_and_answers();
        let given: Option<Vec<u64>> = inputs.into_iter().map(|s| self.newest(s)).collect();
        let Some(given) = given.and_then(|g| g.into_iter().min()) else { return false };
        match outputs.into_iter().filter_map(|s| self.newest(s)).max() {
            Some(answered) => given > answered,
            None => true,
        }
    }

    /// How long the plant has published nothing, if it started and that is at least `timeout`
    /// (before its first sample: at least [`STARTUP_GRACE`] too, since a graph of seven
    /// processes starting at once on a busy machine can take seconds to open its ports).
    /// A component's (re)start gives the graph the timeout again.
    pub fn plant_stalled(&self, now: Instant) -> Option<Duration> {
        self.started.get(Component::Sim.name())?;
        let first = self.seen.get(SIM_TRUTH);
        let last = self.started.values().chain(first).max()?;
        let silent = now.duration_since(*last);
        let allowed = if first.is_some() { self.timeout } else { self.timeout.max(STARTUP_GRACE) };
        (silent >= allowed).then_some(silent)
    }
}

/// The least time a graph is given from its components' start to the plant's first sample.
pub const STARTUP_GRACE: Duration = Duration::from_secs(10);

/// The rate of missed control cycles over a sliding window of wall time.
#[derive(Debug)]
pub struct MissedWindow {
    window: Duration,
    limit_pct: f64,
    /// (when, sample number, missed cycles so far) as the plant reported them.
    samples: VecDeque<(Instant, u64, u64)>,
}

impl MissedWindow {
    pub fn new(window: Duration, limit_pct: f64) -> MissedWindow {
        MissedWindow { window, limit_pct, samples: VecDeque::new() }
    }

    /// Forgets the history: after a restart or a swap the graph is recovering, and the misses
    /// of the recovery say nothing about whether it keeps its cycle.
    pub fn reset(&mut self) {
        self.samples.clear();
    }

    /// The plant's sample `seq` reported `missed` cycles missed so far, at `now`. Returns the
    /// missed percentage over the last window once a whole window is covered and the rate is
    /// above the limit. A limit of 100 % is no limit: the misses counted over a window can
    /// overshoot its samples by the cycles in flight at its edges (a silent sensor reads 100.2 %).
    pub fn observe(&mut self, now: Instant, seq: u64, missed: u64) -> Option<f64> {
        self.samples.push_back((now, seq, missed));
        while self.samples.len() > 2 && now.duration_since(self.samples[1].0) >= self.window {
            self.samples.pop_front();
        }
        let (t0, s0, m0) = *self.samples.front()?;
        if now.duration_since(t0) < self.window || seq <= s0 {
            return None;
        }
        let pct = 100.0 * missed.saturating_sub(m0) as f64 / (seq - s0) as f64;
        (self.limit_pct < 100.0 && pct > self.limit_pct).then_some(pct)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every built-in component started at `t`.
    fn all_started(l: &mut Liveness, t: Instant) {
        for s in Component::ALL {
            l.started(s.name(), t);
        }
    }

    // Every stage in data-flow order; `hung` never judges the plant itself.
    fn chain() -> Vec<Judged> {
        Component::ALL.into_iter().map(Judged::stage).collect()
    }

    /// Every service of the graph flowing at `t`, except those of `silent` stages' outputs.
    fn flowing(l: &mut Liveness, t: Instant, silent: &[Component]) {
        let all = [SIM_TRUTH, RAW_WRENCH, CONTACT_STATE, FORCE_TWIST, TRACKING_STATUS, JOINT_STATE, JOINT_COMMAND];
        for s in all {
            let mine = silent.iter().any(|st| st.outputs().iter().any(|(o, _)| seen_as(o) == Some(s)));
            if !mine {
                l.seen(s, 1, t);
            }
        }
    }

    #[test]
    fn a_silent_stage_whose_inputs_flow_is_hung_and_only_it_is_blamed() {
        let t0 = Instant::now();
        let mut l = Liveness::new(Duration::from_secs(1), false);
        all_started(&mut l, t0);
        // Everything flows for 2 s: nobody is hung.
        for k in 0..20 {
            flowing(&mut l, t0 + Duration::from_millis(100 * k), &[]);
        }
        assert_eq!(l.hung(&chain(), t0 + Duration::from_millis(1950)), None);
        // Then admittance goes silent; ik_solver, fed by it, goes silent too.
        for k in 20..40 {
            flowing(&mut l, t0 + Duration::from_millis(100 * k), &[Component::Admittance, Component::IkSolver]);
        }
        let now = t0 + Duration::from_millis(3950);
        let h = l.hung(&chain(), now).expect("admittance is hung");
        assert_eq!(h.name, "admittance");
        assert!(h.silent_for >= Duration::from_millis(1900), "{h:?}");
        // Just under the timeout, not yet.
        let mut l2 = Liveness::new(Duration::from_secs(1), false);
        all_started(&mut l2, t0);
        for k in 0..30 {
            let silent: &[Component] = if k >= 21 { &[Component::Admittance] } else { &[] };
            flowing(&mut l2, t0 + Duration::from_millis(100 * k), silent);
        }
        assert_eq!(l2.hung(&chain(), t0 + Duration::from_millis(2950)), None, "silent 0.9 s only");
    }

    #[test]
    fn a_user_node_is_judged_before_the_stages_it_feeds_and_a_stop_upstream_is_no_hang() {
        let node = Judged { name: "notch", inputs: vec![RAW_WRENCH], outputs: vec!["node/notch/wrench"], plant: false };
        let mut ft = Judged::stage(Component::FrameTransform);
        ft.inputs = vec![JOINT_STATE, "node/notch/wrench"];
        let mut all: Vec<Judged> = Component::ALL.into_iter().map(Judged::stage).collect();
        all[3] = ft;
        all.push(node);
        let order: Vec<&str> = data_flow_order(all.clone()).iter().map(|j| j.name).collect();
        let at = |n: &str| order.iter().position(|o| *o == n).unwrap();
        assert!(at("sensor") < at("notch") && at("notch") < at("frame_transform"), "{order:?}");
        assert!(at("frame_transform") < at("admittance") && at("admittance") < at("ik_solver"), "{order:?}");
        // The node stops at t0 + 1 s; the contact state's last message and the tracker's answer
        // to it are seen a monitor tick apart. At no time is the tracker blamed; the node is.
        let t0 = Instant::now();
        let mut l = Liveness::new(Duration::from_secs(1), false);
        for j in &all {
            l.started(j.name, t0);
        }
        let ordered = data_flow_order(all);
        let mut blamed = Vec::new();
        for k in 0..300u64 {
            let t = t0 + Duration::from_millis(10 * k);
            for s in [SIM_TRUTH, RAW_WRENCH, JOINT_STATE, ACTUATOR_STATUS] {
                l.seen(s, 1, t);
            }
            if k <= 100 {
                l.seen("node/notch/wrench", 1, t);
            }
            // The last contact states are seen a few ticks after the tracker's last status (the
            // tracker's answer to it had not come when the monitor looked, and never does).
            if k <= 105 {
                for s in [CONTACT_STATE, FORCE_TWIST, JOINT_COMMAND] {
                    l.seen(s, 1, t);
                }
            }
            if k <= 100 {
                l.seen(TRACKING_STATUS, 1, t);
            }
            if let Some(h) = l.hung(&ordered, t) {
                blamed.push(h.name);
                l.started(h.name, t);
            }
        }
        assert!(!blamed.is_empty() && blamed.iter().all(|b| *b == "notch"), "{blamed:?}");
    }

    #[test]
    fn a_freshly_started_stage_and_a_paused_launcher_are_given_time() {
        let t0 = Instant::now();
        let mut l = Liveness::new(Duration::from_secs(1), false);
        all_started(&mut l, t0);
        flowing(&mut l, t0, &[]);
        // The launcher was stopped for 5 s: nothing was seen, but that is its own doing.
        let later = t0 + Duration::from_secs(5);
        l.resume(later);
        assert_eq!(l.hung(&chain(), later + Duration::from_millis(500)), None);
        assert_eq!(l.plant_stalled(later + Duration::from_millis(500)), None);
        // A plant that then stays silent for the timeout stalls the graph.
        assert!(l.plant_stalled(later + Duration::from_millis(1200)).is_some());
        // A restarted stage is judged only a timeout after its start.
        l.started("ik_solver", later + Duration::from_millis(1100));
        flowing(&mut l, later + Duration::from_millis(1500), &[Component::IkSolver]);
        assert_eq!(l.hung(&chain(), later + Duration::from_millis(1600)), None);
    }

    /// The flake of `user_nodes_cli` (frame_transform found hung): the node upstream stopped,
    /// was found hung and restarted; its first new output reached the monitor a tick before
    /// frame_transform's answer to it, and frame_transform, silent since the node stopped, was
    /// blamed. A stage whose input resumes after a silence has the timeout to answer it.
    #[test]
    fn a_stage_whose_input_resumes_after_a_silence_is_given_time_to_answer() {
        let mut ft = Judged::stage(Component::FrameTransform);
        ft.inputs = vec![JOINT_STATE, "node/notch/wrench"];
        let t0 = Instant::now();
        let mut l = Liveness::new(Duration::from_secs(1), false);
        l.started(ft.name, t0);
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        for k in 0..=200u64 {
            l.seen(JOINT_STATE, 1, at(10 * k));
            if k <= 100 {
                // Up to 1 s: the node publishes and frame_transform answers.
                l.seen("node/notch/wrench", 1, at(10 * k));
                l.seen(CONTACT_STATE, 1, at(10 * k));
            }
        }
        // At 2 s the restarted node's first output is seen, frame_transform's answer not yet.
        l.seen("node/notch/wrench", 1, at(2000));
        assert_eq!(l.hung(std::slice::from_ref(&ft), at(2000)), None);
        // Still unanswered a whole timeout later: that is a hang.
        for k in 201..=310u64 {
            l.seen(JOINT_STATE, 1, at(10 * k));
            l.seen("node/notch/wrench", 1, at(10 * k));
        }
        assert_eq!(l.hung(std::slice::from_ref(&ft), at(3100)).map(|h| h.name), Some("frame_transform"));
    }

    #[test]
    fn a_graph_is_given_the_startup_grace_before_its_first_sample_and_the_timeout_after() {
        let t0 = Instant::now();
        let mut l = Liveness::new(Duration::from_secs(2), true);
        all_started(&mut l, t0);
        // No sample yet: slow to start is not stalled, until the grace runs out.
        assert_eq!(l.plant_stalled(t0 + Duration::from_secs(3)), None);
        assert_eq!(l.plant_stalled(t0 + STARTUP_GRACE - Duration::from_millis(1)), None);
        assert_eq!(l.plant_stalled(t0 + STARTUP_GRACE), Some(STARTUP_GRACE));
        // Once the plant has sampled, silence for the timeout is a stall.
        let first = t0 + Duration::from_secs(4);
        l.seen(SIM_TRUTH, 1, first);
        assert_eq!(l.plant_stalled(first + Duration::from_millis(1999)), None);
        assert_eq!(l.plant_stalled(first + Duration::from_secs(2)), Some(Duration::from_secs(2)));
    }

    #[test]
    fn in_lockstep_the_stage_holding_the_outstanding_sample_is_blamed() {
        let t0 = Instant::now();
        let mut l = Liveness::new(Duration::from_secs(1), true);
        all_started(&mut l, t0);
        // Samples 0..=9 answered all the way; sample 10 reached admittance and path_tracker,
        // the tracker answered, admittance did not.
        for k in 0..=10u64 {
            for s in [SIM_TRUTH, RAW_WRENCH, JOINT_STATE, CONTACT_STATE, TRACKING_STATUS] {
                l.seen_sample(s, k);
            }
            if k < 10 {
                for s in [FORCE_TWIST, JOINT_COMMAND, ACTUATOR_STATUS] {
                    l.seen_sample(s, k);
                }
            }
        }
        l.seen(SIM_TRUTH, 1, t0 + Duration::from_millis(100));
        // Before the plant has been silent for the timeout, nobody.
        assert_eq!(l.hung(&chain(), t0 + Duration::from_millis(900)), None);
        let h = l.hung(&chain(), t0 + Duration::from_millis(1200)).expect("admittance holds sample 10");
        assert_eq!(h.name, "admittance");
        // The bridge has published the joint state of sample 10 but not forwarded a command
        // for it: that is no answer. With admittance's twist seen, the IK holds it; with the
        // IK's command seen, the bridge does.
        l.seen_sample(FORCE_TWIST, 10);
        assert_eq!(l.hung(&chain(), t0 + Duration::from_millis(1200)).map(|h| h.name), Some("ik_solver"));
        l.seen_sample(JOINT_COMMAND, 10);
        assert_eq!(l.hung(&chain(), t0 + Duration::from_millis(1200)).map(|h| h.name), Some("actuator_bridge"));
        // A restart gives the graph the timeout again.
        l.started("actuator_bridge", t0 + Duration::from_millis(1200));
        assert_eq!(l.plant_stalled(t0 + Duration::from_millis(2000)), None);
        assert_eq!(l.hung(&chain(), t0 + Duration::from_millis(2000)), None);
    }

    #[test]
    fn missed_rate_is_judged_over_whole_windows_and_forgotten_on_reset() {
        let t0 = Instant::now();
        let mut w = MissedWindow::new(Duration::from_secs(2), 10.0);
        // 100 samples per second, 20 % missed: reported once 2 s are covered.
        let mut verdicts = Vec::new();
        for k in 0..400u64 {
            let t = t0 + Duration::from_millis(10 * k);
            verdicts.push(w.observe(t, k, k / 5));
        }
        assert!(verdicts[..199].iter().all(|v| v.is_none()), "not before a whole window");
        let pct = verdicts[399].expect("20 % > 10 %");
        assert!((pct - 20.0).abs() < 1.0, "{pct}");
        // 5 % missed is within the limit.
        let mut ok = MissedWindow::new(Duration::from_secs(2), 10.0);
        assert!((0..400u64).all(|k| ok.observe(t0 + Duration::from_millis(10 * k), k, k / 20).is_none()));
        w.reset();
        assert_eq!(w.observe(t0 + Duration::from_secs(5), 500, 100), None);
        // 100 % is off, even for a count that overshoots the window's samples.
        let mut off = MissedWindow::new(Duration::from_secs(2), 100.0);
        assert!((0..400u64).all(|k| off.observe(t0 + Duration::from_millis(10 * k), k, k + k / 100).is_none()));
        let mut on = MissedWindow::new(Duration::from_secs(2), 99.0);
        assert!(on.observe(t0, 0, 0).is_none() && on.observe(t0 + Duration::from_secs(3), 300, 301).is_some());
    }
}
