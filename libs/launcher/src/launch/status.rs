//! The live status table on a terminal: the run's phase and progress, the sensor and command
//! rates, and one line per component (pid, state, restarts, last error), redrawn twice a second.

use super::Proc;
use crate::metrics::GraphMetrics;
use cabwipe_interfaces::phase_name;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

pub(super) struct Table {
    last: Instant,
    drawn: usize,
    last_counts: BTreeMap<&'static str, u64>,
}

impl Table {
    pub(super) fn new() -> Table {
        Table { last: Instant::now(), drawn: 0, last_counts: BTreeMap::new() }
    }

    /// Redraws the table in place if half a second has passed.
    pub(super) fn draw(
        &mut self,
        name: &str,
        gm: &GraphMetrics,
        counts: &BTreeMap<&'static str, u64>,
        procs: &[Proc],
        elapsed_s: f64,
    ) {
        if self.last.elapsed() < Duration::from_millis(500) {
            return;
        }
        let dt = self.last.elapsed().as_secs_f64();
        self.last = Instant::now();
        let mut out = String::new();
        if self.drawn > 0 {
            out.push_str(&format!("\x1b[{}A", self.drawn));
        }
        let phase = gm.last_status.map_or("starting", |s| phase_name(s.phase));
        let theta = gm.last_status.map_or(0.0, |s| 100.0 * s.theta_hat / s.path_length.max(1e-9));
        let rate = |k: &'static str| {
            (counts.get(k).copied().unwrap_or(0) - self.last_counts.get(k).copied().unwrap_or(0)) as f64 / dt
        };
        out.push_str(&format!(
            "\x1b[2K{name}  {phase}  {theta:.0}% of the pattern  {:.0} Hz sensor  {:.0} Hz commands  t={elapsed_s:.1}s\n",
            rate("wrench"),
            rate("command"),
        ));
        out.push_str(&format!(
            "\x1b[2K{:<16} {:>8} {:<11} {:>8}  last error\n",
            "component", "pid", "state", "restarts"
        ));
        for pr in procs {
            let err = pr.last_error.lock().map(|e| e.chars().take(60).collect::<String>()).unwrap_or_default();
            out.push_str(&format!(
                "\x1b[2K{:<16} {:>8} {:<11} {:>8}  {}\n",
                pr.plan.name(),
                pr.pid,
                pr.state.name(),
                pr.restarts,
                err
            ));
        }
        self.drawn = procs.len() + 2;
        self.last_counts = counts.clone();
        eprint!("{out}");
    }
}
