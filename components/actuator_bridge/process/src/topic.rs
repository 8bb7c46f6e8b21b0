//! What the bridges of arms on a topic graph share — a Baxter over ROS 1 ([`crate::baxter`]), a
//! ros2_control arm over DDS ([`crate::ros2`]): how a tick waits for the joint state of its own
//! time, counts the ticks that had none, and ends a stream that stalled; and the joint state a
//! tick publishes.

use anyhow::{bail, Result};
use cabwipe_interfaces::{JointState, JointVelocityCommand, MAX_JOINTS};
use cabwipe_runtime::monotonic_ns;
use std::time::{Duration, Instant};

pub struct TickWait {
    /// How long a tick waits for the joint state of its own time: an emulated arm stamps them
    /// with the plant's time (in real time up to half a period: it left the plant just before
    /// the tick; in lockstep up to the stall time, at least 1 s); a real arm's are not waited for.
    wait: Option<Duration>,
    half_period_s: f64,
    stall: Duration,
    last_at: Instant,
    /// Ticks with no new joint state (of their own time, when emulated).
    pub stale: u64,
}

impl TickWait {
    pub fn new(emulate: bool, lossless: bool, stall_ms: f64, rate: f64) -> TickWait {
        TickWait {
            wait: match (emulate, lossless) {
                (_, true) => Some(Duration::from_secs_f64(stall_ms * 1e-3).max(Duration::from_secs(1))),
                (true, false) => Some(Duration::from_secs_f64(0.5 / rate)),
                (false, false) => None,
            },
            half_period_s: 0.5 / rate,
            stall: Duration::from_secs_f64(stall_ms * 1e-3),
            last_at: Instant::now(),
            stale: 0,
        }
    }

    /// When a tick stops waiting for its own joint state (`None`: it does not wait).
    pub fn deadline(&self) -> Option<Instant> {
        self.wait.map(|w| Instant::now() + w)
    }

    /// Whether a joint state stamped `stamp_s` is the one of the tick at `t_s`.
    pub fn current(&self, stamp_s: f64, t_s: f64) -> bool {
        stamp_s >= t_s - self.half_period_s
    }

    /// After a tick's reads: whether it `got` its joint state; if not, it is counted, and a
    /// stream silent past the stall time ends the run (`what`: "the arm's joint states").
    pub fn settle(&mut self, got: bool, what: &str) -> Result<()> {
        if got {
            self.last_at = Instant::now();
            return Ok(());
        }
        self.stale += 1;
        if self.last_at.elapsed() > self.stall {
            bail!(
                "{what} stalled: none for {:.0} ms (stall_ms = {:.0})",
                self.last_at.elapsed().as_secs_f64() * 1e3,
                self.stall.as_secs_f64() * 1e3
            );
        }
        Ok(())
    }
}

/// The lockstep notice of a command sent over the topic graph: the command, numbered as the
/// `published`-th the bridge sent (the plant waits until that many have arrived).
pub fn notice(c: &JointVelocityCommand, published: u64) -> JointVelocityCommand {
    let mut n = *c;
    n.header.seq = published;
    n
}

/// The joint state a tick publishes: the tick's lineage, the arm's joints `q`, `qd`.
pub fn tick_state(tick: &JointState, q: &[f64], qd: &[f64]) -> JointState {
    let n = q.len().min(MAX_JOINTS);
    let mut js = JointState { header: tick.header, stamp_ns: monotonic_ns(), count: n as u32, ..Default::default() };
    js.position[..n].copy_from_slice(&q[..n]);
    js.velocity[..n].copy_from_slice(&qd[..n]);
    js
}
