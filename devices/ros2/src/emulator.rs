//! An emulated ros2_control arm on DDS ([`crate::arm`]'s model): a joint_state_broadcaster
//! that publishes every joint by name, sorted by name (as UR's driver lists them, not in the
//! chain's order), at its rate, and a forward_command_controller of the `velocity` interface
//! that takes `Float64MultiArray` commands in its `joints` order and holds the last one for
//! ever. The caller owns the time and the joints (the sim plant): each cycle ([`Emulated::cycle`])
//! it hands over the joints and takes the velocities. Commands are read on a thread of their
//! own as they arrive (counted there, so a lockstep plant can wait for the `k`-th); until the
//! plant's first cycle the joint states go out at their rate with the joints where they started
//! (stamped 0), so a client can connect before the plant runs.
//!
//! What it simplifies: no controller_manager (no services, no switching: the forward controller
//! is active from the start), no joint limits of its own (the plant's), no effort, and the
//! broadcaster's stamp is the plant's time, not the wall clock.

use crate::arm::{positions, ForwardController};
use crate::dds::{drain, Participant, Publisher, Qos, Range, Ros2Error, Subscription};
use crate::msgs::{Float64MultiArray, Header, JointState, Time};
use rustdds::mio1::{Events, Interest, Poll, Token};
use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// What the emulated arm is.
#[derive(Debug, Clone)]
pub struct ArmConfig {
    pub domain_id: u16,
    pub range: Range,
    pub qos: Qos,
    pub joint_states_topic: String,
    pub command_topic: String,
    /// The plant's joints, in the chain's order.
    pub chain: Vec<String>,
    /// The forward controller's `joints`, in its order (the chain's joints, permuted).
    pub controller_joints: Vec<String>,
    /// The broadcaster's rate (Hz).
    pub rate_hz: f64,
    /// The joints at the start, in the chain's order.
    pub q0: Vec<f64>,
}

/// What the emulator counted (`cabwipe emulate ros2 --json`, the plant's stats).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counters {
    pub joint_states: u64,
    pub commands: u64,
    pub refused: u64,
}

struct Core {
    ctl: ForwardController,
    /// Where each chain joint's value sits in the controller's order.
    ctl_at: Vec<usize>,
    /// The broadcaster's names (sorted) and where each sits in the chain.
    js_names: Vec<String>,
    js_at: Vec<usize>,
    js: Publisher<JointState>,
    period_s: f64,
    last_js_s: f64,
    q0: Vec<f64>,
    driven: bool,
    pending: Vec<Float64MultiArray>,
    events: Vec<String>,
    joint_states: u64,
}

impl Core {
    fn publish_joints(&mut self, q: &[f64], qd: &[f64], stamp_ns: u64) {
        let pick = |v: &[f64]| self.js_at.iter().map(|&i| v.get(i).copied().unwrap_or(0.0)).collect::<Vec<_>>();
        let m = JointState {
            header: Header { stamp: Time::from_ns(stamp_ns), frame_id: String::new() },
            name: self.js_names.clone(),
            position: pick(q),
            velocity: pick(qd),
            effort: vec![0.0; self.js_names.len()],
        };
        if self.js.publish(m).is_ok() {
            self.joint_states += 1;
        }
    }
}

pub struct Emulated {
    core: Arc<Mutex<Core>>,
    received: Arc<AtomicU64>,
    wake: UnixStream,
    done: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
    _participant: Participant,
}

fn lock(core: &Mutex<Core>) -> MutexGuard<'_, Core> {
    core.lock().unwrap_or_else(|e| e.into_inner())
}

impl Emulated {
    pub fn start(c: &ArmConfig) -> Result<Emulated, Ros2Error> {
        let ctl_at: Vec<usize> = positions(&c.chain, &c.controller_joints)
            .into_iter()
            .collect::<Option<_>>()
            .filter(|_| c.chain.len() == c.controller_joints.len())
            .ok_or_else(|| {
                Ros2Error::Setup(format!(
                    "the controller's joints ({}) are not the chain's ({})",
                    c.controller_joints.join(", "),
                    c.chain.join(", ")
                ))
            })?;
        let mut js_names = c.chain.clone();
        js_names.sort();
        let js_at = positions(&js_names, &c.chain).into_iter().map(|i| i.expect("a chain joint")).collect();
        let mut p = Participant::new("cabwipe_emulated_ros2_control", c.domain_id, c.range)?;
        let js = p.publisher::<JointState>(&c.joint_states_topic, c.qos)?;
        let cmd = p.subscription::<Float64MultiArray>(&c.command_topic, c.qos)?;
        let core = Arc::new(Mutex::new(Core {
            ctl: ForwardController::new(c.controller_joints.clone()),
            ctl_at,
            js_names,
            js_at,
            js,
            period_s: 1.0 / c.rate_hz,
            last_js_s: f64::NEG_INFINITY,
            q0: c.q0.clone(),
            driven: false,
            pending: Vec::new(),
            events: Vec::new(),
            joint_states: 0,
        }));
        let (wake, wake_tx) = UnixStream::pair().map_err(|e| Ros2Error::Setup(format!("wake-up pair: {e}")))?;
        for s in [&wake, &wake_tx] {
            s.set_nonblocking(true).map_err(|e| Ros2Error::Setup(e.to_string()))?;
        }
        let (received, done) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicBool::new(false)));
        let spawn = |name: &str, f: Box<dyn FnOnce() + Send>| {
            std::thread::Builder::new().name(name.into()).spawn(f).map_err(|e| Ros2Error::Setup(e.to_string()))
        };
        let (c1, r1, d1) = (core.clone(), received.clone(), done.clone());
        let commands = spawn("ros2-commands", Box::new(move || read_commands(cmd, &c1, &r1, &d1, wake_tx)))?;
        let (c2, d2) = (core.clone(), done.clone());
        let idle = spawn("ros2-idle-states", Box::new(move || idle_states(&c2, &d2)))?;
        Ok(Emulated { core, received, wake, done, threads: vec![commands, idle], _participant: p })
    }

    /// One controller update at time `now` (s), the joints at `q`, `qd` (chain order): the
    /// commands that arrived, in order, then the velocities it writes (chain order), and whether
    /// it took a command; the joint states go out when due (stamped `stamp_ns`).
    pub fn cycle(&mut self, q: &[f64], qd: &[f64], now: f64, stamp_ns: u64) -> (Vec<f64>, bool) {
        let mut sink = [0u8; 256];
        while matches!((&self.wake).read(&mut sink), Ok(n) if n > 0) {}
        let mut c = lock(&self.core);
        c.driven = true;
        let mut took = false;
        for m in std::mem::take(&mut c.pending) {
            match c.ctl.command(&m) {
                Ok(()) => took = true,
                Err(e) => c.events.push(format!("a command refused: {e}")),
            }
        }
        let v = c.ctl_at.iter().map(|&i| c.ctl.held()[i]).collect();
        if now - c.last_js_s >= c.period_s - 1e-9 {
            c.last_js_s = now;
            c.publish_joints(q, qd, stamp_ns);
        }
        (v, took)
    }

    /// Commands received so far (counted as they arrive, taken or not).
    pub fn commands_received(&self) -> u64 {
        self.received.load(Ordering::SeqCst)
    }

    /// Waits up to `timeout` until `k` commands have arrived; whether they did.
    pub fn wait_for_commands(&self, k: u64, timeout: Duration) -> bool {
        let t0 = Instant::now();
        while self.commands_received() < k {
            if t0.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_micros(20));
        }
        true
    }

    /// Readable when a command has arrived (to wake a plant on); the caller drains it.
    pub fn command_wake(&self) -> &UnixStream {
        &self.wake
    }

    /// What the controller said since the last call (refused commands).
    pub fn take_events(&mut self) -> Vec<String> {
        std::mem::take(&mut lock(&self.core).events)
    }

    pub fn counters(&self) -> Counters {
        let c = lock(&self.core);
        Counters { joint_states: c.joint_states, commands: c.ctl.commands, refused: c.ctl.refused }
    }

    /// Whether the controller holds a command that moves the arm.
    pub fn moving(&self) -> bool {
        lock(&self.core).ctl.moving()
    }

    pub fn shutdown(&mut self) {
        self.done.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

impl Drop for Emulated {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The command subscription, read as its samples arrive (mio, 50 ms polls to see `done`).
fn read_commands(
    mut cmd: Subscription<Float64MultiArray>,
    core: &Mutex<Core>,
    received: &AtomicU64,
    done: &AtomicBool,
    mut wake: UnixStream,
) {
    let Ok(mut poll) = Poll::new() else { return };
    if poll.registry().register(&mut cmd, Token(0), Interest::READABLE).is_err() {
        return;
    }
    let mut events = Events::with_capacity(4);
    while !done.load(Ordering::SeqCst) {
        let _ = poll.poll(&mut events, Some(Duration::from_millis(50)));
        match drain(&cmd) {
            Ok(ms) if ms.is_empty() => continue,
            Ok(ms) => {
                let n = ms.len() as u64;
                lock(core).pending.extend(ms);
                received.fetch_add(n, Ordering::SeqCst);
            }
            Err(e) => lock(core).events.push(format!("a command that does not decode: {e}")),
        }
        let _ = wake.write(&[1]);
    }
}

/// Until the plant's first cycle: the joint states where they started, at the broadcaster's rate.
fn idle_states(core: &Mutex<Core>, done: &AtomicBool) {
    while !done.load(Ordering::SeqCst) {
        let period = {
            let mut c = lock(core);
            if c.driven {
                return;
            }
            let q0 = c.q0.clone();
            c.publish_joints(&q0, &[], 0);
            c.period_s
        };
        std::thread::sleep(Duration::from_secs_f64(period));
    }
}
