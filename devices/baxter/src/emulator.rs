//! An emulated Baxter on a ROS 1 graph: it registers with the master, publishes
//! `/robot/joint_states` (every joint, by name) at the joint-state rate and `/robot/state` at
//! [`STATE_RATE_HZ`] and on every change, and obeys `set_super_enable` / `set_super_stop` /
//! `set_super_reset`, the limb's `joint_command` (velocity and position modes, [`crate::robot`]),
//! its `joint_command_timeout` and `/robot/joint_state_publish_rate`. The caller owns the time
//! and the joints (the sim plant): each cycle ([`Emulated::cycle`]) it hands over the joints
//! and takes the velocities. The robot's supervisory side runs on a thread of its own, as on
//! the robot: enabling, stopping, resetting, the settings and `/robot/state` answer whether or
//! not the plant cycles, and until its first cycle the joint states go out at their rate with
//! the joints where they started (stamped 0).
//!
//! The emulator's own choices (the SDK says nothing of them): `/robot/state` at 10 Hz; the
//! other arm, the head and the torso report fixed angles at zero velocity; efforts are zero.

use crate::limb::{self, Topics};
use crate::msgs::{AssemblyState, JointCommand};
use crate::robot::{Event, Limb};
use cabwipe_ros1::msgs::{Bool, Empty, Float64, Header, JointState, Time, UInt16};
use cabwipe_ros1::{Node, NodeError, Publisher, Subscriber};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// `/robot/state`'s rate (Hz), besides each change.
pub const STATE_RATE_HZ: f64 = 10.0;

/// What the emulator counted (`cabwipe emulate baxter --json`, the plant's stats).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counters {
    pub joint_states: u64,
    pub states: u64,
    pub commands: u64,
    pub ignored: u64,
    pub timeouts: u64,
    pub position_commands: u64,
}

/// What the plant's cycle and the supervisory thread share.
struct Core {
    limb: Limb,
    names: Vec<String>,
    /// Where the side's seven joints sit in `names`.
    side_at: Vec<usize>,
    js: Publisher<JointState>,
    state: Publisher<AssemblyState>,
    joint_state_rate_hz: f64,
    last_js_s: f64,
    last_state: Option<AssemblyState>,
    last_state_at: Option<Instant>,
    seq: u32,
    /// The joints before the plant's first cycle.
    q0: Vec<f64>,
    driven: bool,
    events: Vec<Event>,
    counters: Counters,
}

impl Core {
    fn publish_joints(&mut self, q: &[f64], qd: &[f64], stamp_ns: u64) {
        let n = self.names.len();
        let (mut position, mut velocity) = (vec![0.0; n], vec![0.0; n]);
        for (k, &i) in self.side_at.iter().enumerate() {
            position[i] = q.get(k).copied().unwrap_or(0.0);
            velocity[i] = qd.get(k).copied().unwrap_or(0.0);
        }
        let m = JointState {
            header: Header { seq: self.seq, stamp: Time::from_ns(stamp_ns), frame_id: String::new() },
            name: self.names.clone(),
            position,
            velocity,
            effort: vec![0.0; n],
        };
        self.seq = self.seq.wrapping_add(1);
        self.js.publish(&m);
        self.counters.joint_states += 1;
    }

    /// `/robot/state` when it changed or [`STATE_RATE_HZ`] says so.
    fn publish_state(&mut self) {
        let s = self.limb.state();
        let due = self.last_state_at.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0 / STATE_RATE_HZ);
        if self.last_state != Some(s) || due {
            self.last_state = Some(s);
            self.last_state_at = Some(Instant::now());
            self.state.publish(&s);
            self.counters.states += 1;
        }
    }

    fn take_limb_events(&mut self) {
        let e = std::mem::take(&mut self.limb.events);
        self.counters.ignored += e.iter().filter(|e| matches!(e, Event::Ignored(_))).count() as u64;
        self.events.extend(e);
    }
}

/// The supervisory topics, read on the emulator's own thread.
struct Supervisory {
    timeout: Subscriber<Float64>,
    enable: Subscriber<Bool>,
    stop: Subscriber<Empty>,
    reset: Subscriber<Empty>,
    rate: Subscriber<UInt16>,
}

impl Supervisory {
    fn serve(&self, c: &mut Core) {
        for Bool(on) in self.enable.drain().into_iter().flatten() {
            c.limb.enable(on);
        }
        for _ in self.stop.drain().into_iter().flatten() {
            c.limb.stop();
        }
        for _ in self.reset.drain().into_iter().flatten() {
            c.limb.reset();
        }
        for Float64(t) in self.timeout.drain().into_iter().flatten() {
            if t.is_finite() && t > 0.0 {
                c.limb.timeout_s = t;
            }
        }
        for UInt16(hz) in self.rate.drain().into_iter().flatten() {
            if hz > 0 {
                c.joint_state_rate_hz = hz as f64;
            }
        }
        c.take_limb_events();
        c.publish_state();
    }
}

pub struct Emulated {
    node: Node,
    core: Arc<Mutex<Core>>,
    cmd: Subscriber<JointCommand>,
    done: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Emulated {
    /// A Baxter whose `side` limb starts at `q0` and has these velocity limits (rad/s), on the
    /// master at `master`.
    pub fn start(master: &str, side: &str, q0: &[f64], vmax: Vec<f64>) -> Result<Emulated, NodeError> {
        if !limb::SIDES.contains(&side) {
            return Err(NodeError::Setup(format!("side `{side}`: a Baxter has `right` and `left`")));
        }
        let node = Node::new(master, "cabwipe_emulated_baxter", Duration::from_secs(2))?;
        let topics = Topics::of(side);
        let names = limb::all_joint_names();
        let own = limb::joint_names(side);
        let side_at = own.iter().map(|n| names.iter().position(|m| m == n).expect("listed")).collect();
        let core = Core {
            js: node.advertise(limb::JOINT_STATES, false)?,
            state: node.advertise(limb::STATE, true)?,
            limb: Limb::new(own, vmax),
            names,
            side_at,
            joint_state_rate_hz: limb::DEFAULT_JOINT_STATE_RATE_HZ,
            last_js_s: f64::NEG_INFINITY,
            last_state: None,
            last_state_at: None,
            seq: 0,
            q0: q0.to_vec(),
            driven: false,
            events: Vec::new(),
            counters: Counters::default(),
        };
        let sup = Supervisory {
            timeout: node.subscribe(&topics.joint_command_timeout, 4)?,
            enable: node.subscribe(limb::SET_SUPER_ENABLE, 4)?,
            stop: node.subscribe(limb::SET_SUPER_STOP, 4)?,
            reset: node.subscribe(limb::SET_SUPER_RESET, 4)?,
            rate: node.subscribe(limb::JOINT_STATE_PUBLISH_RATE, 4)?,
        };
        let cmd = node.subscribe(&topics.joint_command, 64)?;
        let core = Arc::new(Mutex::new(core));
        let done = Arc::new(AtomicBool::new(false));
        let (c, d) = (core.clone(), done.clone());
        let thread = std::thread::Builder::new()
            .name("baxter-supervisor".into())
            .spawn(move || supervise(&c, &sup, &d))
            .map_err(|e| NodeError::Setup(e.to_string()))?;
        Ok(Emulated { node, core, cmd, done, thread: Some(thread) })
    }

    fn core(&self) -> MutexGuard<'_, Core> {
        self.core.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn node(&self) -> &Node {
        &self.node
    }

    /// One cycle of the limb at time `now` (s), the joints at `q`, `qd`: the commands that have
    /// arrived, in order, then the joint velocities it runs now, and whether it took a command
    /// this cycle; the joint states go out when due (stamped `stamp_ns`).
    pub fn cycle(&mut self, q: &[f64], qd: &[f64], now: f64, stamp_ns: u64) -> (Vec<f64>, bool) {
        let cmds = self.cmd.drain();
        let took = !cmds.is_empty();
        let mut c = self.core();
        c.driven = true;
        for m in cmds {
            match m {
                Ok(m) => c.limb.command(&m, q, now),
                Err(e) => c.limb.events.push(Event::Ignored(e.to_string())),
            }
        }
        let v = c.limb.velocities(q, now);
        if now - c.last_js_s >= 1.0 / c.joint_state_rate_hz - 1e-9 {
            c.last_js_s = now;
            c.publish_joints(q, qd, stamp_ns);
        }
        c.take_limb_events();
        (v, took)
    }

    /// Commands received so far (each counted as it arrives, taken or not).
    pub fn commands_received(&self) -> u64 {
        self.cmd.counts().0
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

    /// The descriptor that becomes readable when a command arrives (to wake a plant on).
    pub fn command_wake(&self) -> &std::os::unix::net::UnixStream {
        self.cmd.wake()
    }

    /// What the robot did since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.core().events)
    }

    /// The emulator's own counts, with the limb's (commands taken, timeouts, position commands).
    pub fn counters(&self) -> Counters {
        let c = self.core();
        let l = &c.limb;
        Counters { commands: l.commands, timeouts: l.timeouts, position_commands: l.position_commands, ..c.counters }
    }

    /// The limb's mode now.
    pub fn mode(&self) -> crate::robot::Mode {
        self.core().limb.mode().clone()
    }

    /// Unregisters from the master and ends the supervisory thread.
    pub fn shutdown(&mut self) {
        self.done.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.node.shutdown();
    }
}

impl Drop for Emulated {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The supervisory thread: every 2 ms the topics, `/robot/state`, and — until the plant's first
/// cycle — the joint states where they started.
fn supervise(core: &Mutex<Core>, sup: &Supervisory, done: &AtomicBool) {
    let t0 = Instant::now();
    let mut next_js = 0.0;
    while !done.load(Ordering::SeqCst) {
        {
            let mut c = core.lock().unwrap_or_else(|e| e.into_inner());
            sup.serve(&mut c);
            let now = t0.elapsed().as_secs_f64();
            if !c.driven && now >= next_js {
                next_js = now + 1.0 / c.joint_state_rate_hz;
                let q0 = c.q0.clone();
                c.publish_joints(&q0, &[], 0);
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
