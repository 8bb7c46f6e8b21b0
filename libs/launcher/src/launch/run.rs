//! A running launch, one tick (every 10 ms) at a time: drain the monitor and the components'
//! accounts, supervise (exits, restarts), judge liveness (hung stages, a stalled plant, the
//! missed-cycle rate), follow swaps, decide whether the run ends, draw the status table.

use super::monitor::{ActuatorCounts, Monitor, Observers};
use super::*;
use crate::liveness::{Judged, Liveness, MissedWindow};

/// What a run is judged against, fixed for its length.
pub(super) struct Ends<'a> {
    pub(super) manifest: &'a Manifest,
    pub(super) args: &'a LaunchOptions,
    pub(super) opts: &'a SpawnOptions<'a>,
    pub(super) graph: &'a Graph,
    pub(super) start: Instant,
}

/// The run's state: what has been seen, and how it stands.
/// What a finished run leaves for its summary.
pub(super) struct Ended {
    pub(super) gm: GraphMetrics,
    pub(super) lat: Latencies,
    pub(super) actuator: ActuatorCounts,
    pub(super) accounts: Accounts,
    pub(super) swaps: Coordinator,
    pub(super) fatal: Option<String>,
    pub(super) recorder_error: Option<String>,
    pub(super) end_reason: &'static str,
}

pub(super) struct Run {
    pub(super) gm: GraphMetrics,
    pub(super) lat: Latencies,
    counts: BTreeMap<&'static str, u64>,
    pub(super) actuator: ActuatorCounts,
    pub(super) accounts: Accounts,
    witness: Witness,
    live: Liveness,
    missed_window: MissedWindow,
    pub(super) swaps: Coordinator,
    table: Option<status::Table>,
    last_iteration: Instant,
    /// The reason the run ends with, when it is not a component failing for good.
    fatal_end: Option<&'static str>,
    pub(super) fatal: Option<String>,
    pub(super) recorder_error: Option<String>,
    pub(super) end_reason: &'static str,
    pub(super) finished: bool,
    /// Every component as liveness judges it, in data-flow order (the wiring is fixed for the run).
    wired: Vec<Judged>,
    /// `launch --host`: since when another host of the cell has been away.
    away_since: Option<Instant>,
}

impl Run {
    pub(super) fn new(e: &Ends, gm: GraphMetrics, procs: &[Proc]) -> Run {
        let lp = &e.manifest.raw.launch;
        let mut live = Liveness::new(Duration::from_secs_f64(lp.stall_timeout_s), e.args.lockstep);
        for pr in procs {
            live.started(pr.plan.static_name(), Instant::now());
        }
        Run {
            gm,
            lat: Latencies::default(),
            counts: BTreeMap::new(),
            actuator: ActuatorCounts::default(),
            accounts: Accounts::default(),
            witness: Witness::default(),
            live,
            missed_window: MissedWindow::new(Duration::from_secs_f64(lp.missed_window_s), lp.max_missed_pct),
            swaps: Coordinator::default(),
            table: (std::io::stderr().is_terminal() && !e.args.quiet).then(status::Table::new),
            last_iteration: Instant::now(),
            fatal_end: None,
            fatal: None,
            recorder_error: None,
            end_reason: "interrupted",
            finished: false,
            wired: crate::liveness::data_flow_order(procs.iter().map(|p| judged(e.manifest, &p.plan)).collect()),
            away_since: None,
        }
    }

    /// One tick; true when the run ends.
    pub(super) fn tick(
        &mut self,
        e: &Ends,
        monitor: &Monitor,
        stats_in: &Input<ComponentStats>,
        control: &cabwipe_runtime::ControlServer,
        procs: &mut [Proc],
    ) -> bool {
        let now = Instant::now();
        if now.duration_since(self.last_iteration) > Duration::from_millis(250) {
            // The launcher itself was stopped or starved: what it did not watch is not judged.
            self.live.resume(now);
            self.missed_window.reset();
        }
        self.last_iteration = now;
        // 1. What arrived.
        let too_many_missed = monitor.drain(
            &mut Observers {
                witness: &mut self.witness,
                live: &mut self.live,
                gm: &mut self.gm,
                missed_window: &mut self.missed_window,
                latencies: &mut self.lat,
                counts: &mut self.counts,
                actuator: &mut self.actuator,
            },
            now,
        );
        let accounts = &mut self.accounts;
        let _ = stats_in.drain(|s| accounts.insert(s));
        self.judge_hosts(e, now);
        // 2. Pair status, contact and truth of each sample.
        self.gm.pair();
        // 3. Supervise.
        let swapping = self.swaps.swapping();
        let (gm, counts, live, missed_window) = (&self.gm, &self.counts, &mut self.live, &mut self.missed_window);
        let failures = supervise(
            procs,
            swapping,
            e.graph,
            e.opts,
            |stage| resume_state(stage, gm, counts),
            |stage| {
                live.started(stage, now);
                missed_window.reset();
            },
        );
        self.fatal = self.fatal.take().or(failures.fatal);
        self.recorder_error = self.recorder_error.take().or(failures.recorder);
        self.judge_liveness(e, procs, swapping, too_many_missed, now);
        // 3b. Hot swaps (one at a time) and the processes they retire.
        if let Some(stage) =
            self.swaps.tick(control, procs, e.opts, e.manifest, &self.gm, &self.counts, &mut self.witness)
        {
            self.live.started(stage, now);
            self.missed_window.reset();
            e.graph.cleanup_dead_nodes();
        }
        // 4. End conditions.
        let elapsed = e.start.elapsed().as_secs_f64();
        let max_s = e.manifest.raw.run.max_duration_s;
        if let Some(why) = end_of_run(&self.gm, e.args.duration, elapsed, max_s, self.fatal.is_some(), self.fatal_end) {
            self.end_reason = why;
            self.finished = true;
        }
        // 5. Status table.
        if let Some(t) = self.table.as_mut() {
            t.draw(&e.manifest.raw.run.name, &self.gm, &self.counts, procs, elapsed);
        }
        self.finished
    }

    /// While another host of the cell is away (by the gateway's account) the arm is held by the
    /// bridge's watchdog and the cycles it misses are that host's absence, not this machine's
    /// load: the missed-cycle window is not judged. Away longer than `[gateway] wait_for_peer_s`
    /// ends the run with a named fault.
    fn judge_hosts(&mut self, e: &Ends, now: Instant) {
        let away = self.accounts.hosts_away();
        if away == 0 {
            self.away_since = None;
            return;
        }
        self.missed_window.reset();
        let since = *self.away_since.get_or_insert(now);
        let wait = e.manifest.raw.gateway.wait_for_peer_s;
        if now.duration_since(since).as_secs_f64() > wait && self.fatal.is_none() {
            self.fatal = Some(format!(
                "{away} other host(s) of the cell away for {wait} s ([gateway] wait_for_peer_s); the arm was held"
            ));
            self.fatal_end = Some("host away");
        }
    }

    /// Alive but silent: a hung component is killed (the restart policy takes over); a silent
    /// plant, or a missed-cycle rate over the limit, ends the run with a named fault.
    fn judge_liveness(
        &mut self,
        e: &Ends,
        procs: &mut [Proc],
        swapping: Option<usize>,
        too_many_missed: Option<f64>,
        now: Instant,
    ) {
        let lp = &e.manifest.raw.launch;
        let replay = e.manifest.raw.sensor.backend == "replay";
        let judged_now = |j: &&Judged| {
            procs.iter().enumerate().any(|(i, p)| {
                p.plan.name() == j.name
                    && p.child.is_some()
                    && swapping != Some(i)
                    // A replayed stream that has run out is silent by design (a swapped-in sensor
                    // may be one: not judged either).
                    && !(p.plan.is(Component::Sensor) && (replay || p.swapped.is_some()))
            })
        };
        let judged: Vec<Judged> = self.wired.iter().filter(judged_now).cloned().collect();
        if let Some(h) = self.live.hung(&judged, now) {
            kill_hung(procs, &h, e.args.lockstep, lp.stall_timeout_s);
            // Judged again only once it has been restarted and given its time.
            self.live.started(h.name, now);
        }
        if let Some(silent) = self.live.plant_stalled(now) {
            if self.fatal.is_none() {
                self.fatal = Some(format!(
                    "the plant published no sample for {:.1} s: the graph is stalled (launch.stall_timeout_s = {})",
                    silent.as_secs_f64(),
                    lp.stall_timeout_s
                ));
                self.fatal_end = Some("graph stalled");
            }
        }
        if let (Some(pct), None) = (too_many_missed, &self.fatal) {
            self.fatal = Some(format!(
                "missed {pct:.1} % of the control cycles over the last {} s (launch.max_missed_pct = {} %)",
                lp.missed_window_s, lp.max_missed_pct
            ));
            self.fatal_end = Some("missed cycles over the limit");
        }
    }
}

/// A planned component as liveness judges it: the services it reads and publishes, as wired.
fn judged(m: &crate::manifest::Manifest, p: &crate::process::Planned) -> Judged {
    let (ins, outs) = crate::nodes::ports(m, p);
    let names = |v: Vec<(String, String)>| v.into_iter().map(|(s, _)| crate::nodes::intern(&s)).collect();
    Judged { name: p.static_name(), inputs: names(ins), outputs: names(outs), plant: p.is(Component::Sim) }
}
