//! The supervisor's view of one component: its process, and a state that says what happens
//! next. The decision after an exit is a pure function (unit-tested); the launcher's loop applies
//! it.

use super::{signal, spawn, Planned, SpawnOptions};
use crate::liveness::Hung;
use crate::manifest::Restart;
use crate::topology::Component;
use anyhow::Result;
use cabwipe_runtime::Graph;
use std::path::PathBuf;
use std::process::Child;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What a component is doing, as the status table and the summary name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Running,
    /// Exited; started again at this time (the back-off).
    RestartingAt(Instant),
    /// Exited while its replacement is starting: the replacement takes over, or, if the swap
    /// fails, it is restarted then.
    Swapping,
    /// Will not be started again.
    Failed,
}

impl State {
    pub fn name(&self) -> &'static str {
        match self {
            State::Running => "running",
            State::RestartingAt(_) => "restarting",
            State::Swapping => "swapping",
            State::Failed => "failed",
        }
    }

    /// Whether a restart is due at `now`.
    pub fn restart_due(&self, now: Instant) -> bool {
        matches!(self, State::RestartingAt(t) if now >= *t)
    }
}

/// The state after a component's process exits: during its swap it waits for the replacement;
/// with restarts left under `on-failure` it is restarted after `backoff_ms · 2^restarts`; else
/// it has failed for good.
pub fn after_exit(plan: &Planned, restarts: u32, swapping: bool, now: Instant) -> State {
    if swapping {
        return State::Swapping;
    }
    if plan.restart == Restart::OnFailure && restarts < plan.max_restarts {
        let delay = plan.backoff_ms.saturating_mul(1 << restarts.min(16));
        return State::RestartingAt(now + Duration::from_millis(delay));
    }
    State::Failed
}

/// A running (or waiting-to-restart) component.
pub struct Proc {
    pub plan: Planned,
    pub child: Option<Child>,
    pub pid: u32,
    pub generation: u32,
    pub restarts: u32,
    pub state: State,
    pub last_error: Arc<Mutex<String>>,
    /// Times it was found hung (alive, inputs flowing, no output) and killed.
    pub stalls: u32,
    /// The manifest a swap gave this component (restarts keep it), in its own directory.
    pub swapped: Option<(PathBuf, crate::tempdir::TempDir)>,
}

impl Proc {
    /// Starts generation 0 of a component.
    pub fn start(p: &Planned, opts: &SpawnOptions) -> Result<Proc> {
        let (child, last_error) = spawn(p, opts, 0, None)?;
        Ok(Proc {
            plan: p.clone(),
            pid: child.id(),
            child: Some(child),
            generation: 0,
            restarts: 0,
            state: State::Running,
            last_error,
            stalls: 0,
            swapped: None,
        })
    }
}

/// What a supervision pass found: a component that failed for good (the run ends), or the
/// recorder lost (the run goes on).
#[derive(Debug, Default)]
pub struct Failures {
    pub fatal: Option<String>,
    pub recorder: Option<String>,
}

/// One pass over the components: an exit is noticed and decided ([`after_exit`]); a restart
/// that is due is made, with `resume(stage)` as its state; `started(stage)` is told of every
/// restart.
pub fn supervise(
    procs: &mut [Proc],
    swapping: Option<usize>,
    graph: &Graph,
    opts: &SpawnOptions,
    mut resume: impl FnMut(Component) -> Option<String>,
    mut started: impl FnMut(&'static str),
) -> Failures {
    let mut out = Failures::default();
    for (index, pr) in procs.iter_mut().enumerate() {
        if let Some(child) = pr.child.as_mut() {
            if let Ok(Some(status)) = child.try_wait() {
                pr.child = None;
                graph.cleanup_dead_nodes();
                let err = last_words(&pr.last_error);
                pr.state = after_exit(&pr.plan, pr.restarts, swapping == Some(index), Instant::now());
                if pr.state == State::Failed {
                    let why = if err.is_empty() { format!("{status}") } else { err };
                    if pr.plan.is(Component::Recorder) {
                        // Losing the recording does not stop the robot's work.
                        out.recorder = Some(why);
                    } else {
                        let log =
                            opts.logs.as_ref().map(|l| format!(" (its output: {})", l.file(pr.plan.name()).display()));
                        out.fatal = Some(format!(
                            "component `{}` failed for good ({status}): {why}{}",
                            pr.plan.name(),
                            log.unwrap_or_default()
                        ));
                    }
                }
            }
        }
        if pr.state.restart_due(Instant::now()) {
            started(pr.plan.static_name());
            pr.generation += 1;
            pr.restarts += 1;
            let o = match &pr.swapped {
                Some((path, _)) => opts.with_manifest(path),
                None => opts.with_manifest(opts.manifest),
            };
            match spawn(&pr.plan, &o, pr.generation, pr.plan.stage().and_then(&mut resume)) {
                Ok((child, last)) => {
                    pr.pid = child.id();
                    pr.child = Some(child);
                    pr.last_error = last;
                    pr.state = State::Running;
                }
                Err(e) => {
                    pr.state = State::Failed;
                    out.fatal = Some(format!("cannot restart `{}`: {e}", pr.plan.name()));
                }
            }
        }
    }
    out
}

/// A component found hung is named (a warning even with `--quiet`: the run goes on, but
/// something was wrong), killed, and left to the restart policy.
pub fn kill_hung(procs: &mut [Proc], h: &Hung, lockstep: bool, stall_timeout_s: f64) {
    let Some(pr) = procs.iter_mut().find(|p| p.plan.name() == h.name) else { return };
    let what = if lockstep {
        "holds the lockstep sample and answered nothing for"
    } else {
        "published nothing while its inputs flowed for"
    };
    let mut why =
        format!("hung: {what} {:.1} s (launch.stall_timeout_s = {stall_timeout_s})", h.silent_for.as_secs_f64());
    if let Ok(mut e) = pr.last_error.lock() {
        // What it said last may be why (a user node's "not published: ... is not finite").
        if !e.is_empty() && !e.starts_with("hung:") {
            why = format!("{why}; its last words: {e}");
        }
        *e = why.clone();
    }
    eprintln!("launch: `{}` {why}; killed", h.name);
    pr.stalls += 1;
    signal(pr.pid, libc::SIGKILL);
}

/// An exited component's last stderr line: its reader thread may still be taking it from the
/// pipe when the exit is seen, so it is given a moment (up to 1 s on a loaded machine: the pipe
/// ends with the process, and one that exits saying nothing is rare).
pub(super) fn last_words(last: &Mutex<String>) -> String {
    let read = || last.lock().map(|e| e.clone()).unwrap_or_default();
    for _ in 0..200 {
        let e = read();
        if !e.is_empty() {
            return e;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    read()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(restart: Restart, max_restarts: u32) -> Planned {
        Planned {
            node: crate::process::Node::Stage(Component::Admittance),
            command: None,
            restart,
            max_restarts,
            backoff_ms: 100,
        }
    }

    #[test]
    fn restarts_back_off_exponentially_until_the_limit_then_fail() {
        let now = Instant::now();
        let p = plan(Restart::OnFailure, 3);
        for (k, ms) in [(0, 100), (1, 200), (2, 400)] {
            assert_eq!(after_exit(&p, k, false, now), State::RestartingAt(now + Duration::from_millis(ms)));
        }
        assert_eq!(after_exit(&p, 3, false, now), State::Failed);
        assert_eq!(after_exit(&plan(Restart::Never, 3), 0, false, now), State::Failed);
        // During its swap a component's exit waits for the replacement, whatever its policy.
        assert_eq!(after_exit(&plan(Restart::Never, 0), 0, true, now), State::Swapping);
        let s = State::RestartingAt(now + Duration::from_millis(100));
        assert!(!s.restart_due(now) && s.restart_due(now + Duration::from_millis(100)));
        assert!(!State::Running.restart_due(now) && !State::Failed.restart_due(now));
        assert_eq!(s.name(), "restarting");
    }
}
