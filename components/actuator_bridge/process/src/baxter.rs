//! The actuator bridge's `baxter` backend: a Rethink Baxter over ROS 1, driven in velocity mode
//! as baxter_interface drives it.
//!
//! At start (any failure is one `error:` line and exit 2, before anything moves): reach the
//! master; read `/robot/joint_states` and check that every joint of the manifest's chain is in
//! it, by name; read `/robot/state` (a stopped or faulted robot is refused, with how to reset
//! it); enable the robot (`/robot/set_super_enable` until the state says enabled); set the
//! command timeout and the joint-state rate; advertise the limb's `joint_command` and wait
//! for the robot's subscriber — one of another message type or MD5 is refused by name. Each
//! tick: the newest joint state (matched by name), the robot's state (disabled or stopped ends
//! the run), the master's health (watched on a thread: a master that stops answering ends the
//! run). Each command: a `JointCommand` in VELOCITY_MODE with the chain's joint names, in
//! order. On every exit: zero velocity, then position mode at the current angles (the hold of
//! baxter_interface's `exit_control_mode`); should the bridge die instead, the robot's own
//! command timeout leaves velocity mode and holds the arm.

use crate::topic::{notice, tick_state, TickWait};
use crate::Robot;
use anyhow::{anyhow, bail, Result};
use cabwipe_actuator_bridge::BaxterParams;
use cabwipe_baxter::limb::{self, Topics};
use cabwipe_baxter::msgs::{AssemblyState, JointCommand};
use cabwipe_interfaces::{JointState, JointVelocityCommand, DEVICE_COUNTERS};
use cabwipe_node::transport::Out;
use cabwipe_ros1::msgs::{Bool, Float64, JointState as RosJointState, UInt16};
use cabwipe_ros1::{Node, Publisher, Subscriber};
use cabwipe_runtime::Graph;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The graph's rendezvous of an emulated Baxter (the plant writes the master's URI there).
const RENDEZVOUS: &str = cabwipe_node::rendezvous::BAXTER_MASTER;

/// The master the manifest names, or `ROS_MASTER_URI`, or the emulator's.
fn master_uri(p: &BaxterParams, graph: Option<&Graph>) -> Result<String> {
    if let Some(g) = graph.filter(|_| p.emulate) {
        return cabwipe_node::rendezvous::wait_for_uri(g, RENDEZVOUS, "Baxter");
    }
    cabwipe_ros1::master_uri_or_env(&p.master_uri).ok_or_else(|| {
        anyhow!("no ROS master: set [actuator_bridge.baxter] master_uri or ROS_MASTER_URI (docs/hardware.md: \"Connecting a Baxter\")")
    })
}

/// What one joint-state message says of the chain's joints.
fn joints_of(m: &RosJointState, names: &[String]) -> Result<(Vec<f64>, Vec<f64>), Vec<String>> {
    let mut q = Vec::with_capacity(names.len());
    let mut qd = Vec::with_capacity(names.len());
    let mut missing = Vec::new();
    for n in names {
        match m.name.iter().position(|x| x == n) {
            Some(i) => {
                q.push(m.position.get(i).copied().unwrap_or(f64::NAN));
                qd.push(m.velocity.get(i).copied().unwrap_or(0.0));
            }
            None => missing.push(n.clone()),
        }
    }
    if missing.is_empty() {
        Ok((q, qd))
    } else {
        Err(missing)
    }
}

/// The robot state as a refusal, if it is one.
fn refuse(s: &AssemblyState) -> Result<()> {
    if s.stopped {
        bail!(
            "the robot is stopped ({}): release the e-stop, then reset it (`rostopic pub -1 {} std_msgs/Empty`)",
            s.estop(),
            limb::SET_SUPER_RESET
        );
    }
    if s.error {
        bail!("the robot reports an error: reset it (`rostopic pub -1 {} std_msgs/Empty`)", limb::SET_SUPER_RESET);
    }
    Ok(())
}

pub struct BaxterArm {
    node: Node,
    names: Vec<String>,
    cmd: Publisher<JointCommand>,
    js: Subscriber<RosJointState>,
    state: Subscriber<AssemblyState>,
    master_lost: Arc<AtomicBool>,
    watch_done: Arc<AtomicBool>,
    notice: Out<JointVelocityCommand>,
    tick: TickWait,
    period_s: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    stamp_s: f64,
    /// [`cabwipe_interfaces::BAXTER_CLIENT_COUNTERS`]: joint states, commands published (the
    /// lockstep notice's number), stale ticks (kept by `tick`), robot states.
    counters: [u64; 4],
}

/// What the start finds: the node, its streams, and the first joint state of the chain.
struct Connected {
    node: Node,
    js: Subscriber<RosJointState>,
    state: Subscriber<AssemblyState>,
    first: RosJointState,
    q: Vec<f64>,
    qd: Vec<f64>,
    timeout: Duration,
}

/// The master, the joint states (every chain joint in them), the robot's state (not stopped).
fn connect(p: &BaxterParams, uri: &str, names: &[String]) -> Result<Connected> {
    let timeout = Duration::from_secs_f64(p.timeout_s);
    let node = Node::new(uri, "cabwipe_actuator_bridge", timeout)?;
    let js = node.subscribe::<RosJointState>(limb::JOINT_STATES, 8)?;
    let state = node.subscribe::<AssemblyState>(limb::STATE, 8)?;
    let first = js
        .first(timeout, "is the robot on, and its SDK running (`rostopic hz /robot/joint_states`)?")
        .map_err(anyhow::Error::msg)?;
    let (q, qd) = joints_of(&first, names).map_err(|missing| {
        anyhow!(
            "the robot's joint states have no joint {} of the manifest's chain (it has {}): is [actuator_bridge.baxter] \
             side `{}` the limb the URDF's chain is?",
            missing.join(", "),
            first.name.join(", "),
            p.side
        )
    })?;
    let s = state.first(timeout, "the robot publishes no state").map_err(anyhow::Error::msg)?;
    refuse(&s)?;
    if let Some(Ok(newer)) = state.drain().pop() {
        refuse(&newer)?;
    }
    Ok(Connected { node, js, state, first, q, qd, timeout })
}

/// The limb's command topic, with the robot's subscriber on it (one of another type refused).
fn command_topic(node: &Node, topic: &str, timeout: Duration) -> Result<Publisher<JointCommand>> {
    let cmd = node.advertise::<JointCommand>(topic, false)?;
    if !cmd.wait_for_subscriber(timeout) {
        let refused = cmd.refused();
        if !refused.is_empty() {
            bail!("the robot's subscriber of {topic} is of another type: {}", refused.join("; "));
        }
        bail!(
            "nothing subscribes {topic} after {:.1} s: is the robot's limb controller running?",
            timeout.as_secs_f64()
        );
    }
    Ok(cmd)
}

/// Enables the robot: `set_super_enable` until `/robot/state` says enabled.
fn enable(node: &Node, state: &Subscriber<AssemblyState>, already: bool, timeout: Duration) -> Result<()> {
    let enable = node.advertise::<Bool>(limb::SET_SUPER_ENABLE, false)?;
    let t0 = Instant::now();
    let mut enabled = already;
    while !enabled {
        enable.publish(&Bool(true));
        if t0.elapsed() > timeout {
            bail!(
                "the robot did not enable in {:.1} s (is it e-stopped, or another node disabling it?)",
                timeout.as_secs_f64()
            );
        }
        if let Some(Ok(s)) = state.recv_timeout(Duration::from_millis(50)) {
            refuse(&s)?;
            enabled = s.enabled;
        }
    }
    Ok(())
}

/// Before a launch on a real Baxter: the master, the joint states and their names, the robot's
/// state and the command topic's subscriber — nothing is enabled, nothing moves.
pub fn preflight(p: &BaxterParams, chain_names: &[String]) -> Result<()> {
    let uri = master_uri(p, None)?;
    let c = connect(p, &uri, chain_names)?;
    let cmd = command_topic(&c.node, &Topics::of(&p.side).joint_command, c.timeout);
    c.node.shutdown();
    cmd.map(|_| ())
}

impl BaxterArm {
    pub fn open(
        p: &BaxterParams,
        chain_names: Vec<String>,
        rate: f64,
        graph: &Graph,
        notice: Out<JointVelocityCommand>,
    ) -> Result<BaxterArm> {
        let uri = master_uri(p, Some(graph))?;
        let Connected { node, js, state, first, q, qd, timeout } = connect(p, &uri, &chain_names)?;
        let topics = Topics::of(&p.side);
        let cmd = command_topic(&node, &topics.joint_command, timeout)?;
        let enabled = state.drain().into_iter().flatten().last().map(|s| s.enabled).unwrap_or(false);
        enable(&node, &state, enabled, timeout)?;
        let ct = node.advertise::<Float64>(&topics.joint_command_timeout, true)?;
        ct.publish(&Float64(p.command_timeout_s));
        let rate_pub = node.advertise::<UInt16>(limb::JOINT_STATE_PUBLISH_RATE, true)?;
        rate_pub.publish(&UInt16(p.joint_state_rate_hz as u16));
        // The latched settings reach the robot's subscribers before the first command.
        let t0 = Instant::now();
        while (ct.subscribers().is_empty() || rate_pub.subscribers().is_empty()) && t0.elapsed() < timeout {
            std::thread::sleep(Duration::from_millis(5));
        }
        let (master_lost, watch_done) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        watch_master(node.clone(), master_lost.clone(), watch_done.clone());
        Ok(BaxterArm {
            node,
            names: chain_names,
            cmd,
            js,
            state,
            master_lost,
            watch_done,
            notice,
            tick: TickWait::new(p.emulate, graph.lossless(), p.stall_ms, rate),
            period_s: 1.0 / rate,
            q,
            qd,
            stamp_s: first.header.stamp.ns() as f64 * 1e-9,
            counters: [1, 0, 0, 0],
        })
    }

    /// Takes the joint states that arrived; from an emulated Baxter, waits for the one of the
    /// tick at `t_s` (the plant stamps them with its time).
    fn newest(&mut self, t_s: f64) -> Result<()> {
        let mut got = false;
        for m in self.js.drain() {
            self.take(m)?;
            got = true;
        }
        if let Some(deadline) = self.tick.deadline() {
            while !self.tick.current(self.stamp_s, t_s) {
                match self.js.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                    Some(m) => {
                        self.take(m)?;
                        got = true;
                    }
                    None => break,
                }
            }
            got &= self.tick.current(self.stamp_s, t_s);
        }
        self.tick.settle(got, "the robot's joint states")
    }

    fn take(&mut self, m: Result<RosJointState, cabwipe_ros1::wire::WireError>) -> Result<()> {
        let m = m.map_err(|e| anyhow!("a joint state that does not read: {e}"))?;
        let (q, qd) = joints_of(&m, &self.names)
            .map_err(|missing| anyhow!("the robot's joint states lost joint {}", missing.join(", ")))?;
        self.q = q;
        self.qd = qd;
        self.stamp_s = m.header.stamp.ns() as f64 * 1e-9;
        self.counters[0] += 1;
        Ok(())
    }

    /// The robot's state since the last tick: disabled or stopped ends the run.
    fn check(&mut self) -> Result<()> {
        for s in self.state.drain() {
            let s = s.map_err(|e| anyhow!("a robot state that does not read: {e}"))?;
            self.counters[3] += 1;
            refuse(&s).map_err(|e| anyhow!("during the run: {e}"))?;
            if !s.enabled {
                bail!("the robot was disabled during the run (by the e-stop, the robot, or another node)");
            }
        }
        if let Some(why) = self.node.told_to_stop() {
            bail!(
                "the ROS master told {} to stop ({why}): another node registered under its name — a second cabwipe \
                 driving this robot?",
                self.node.name()
            );
        }
        if self.master_lost.load(Ordering::SeqCst) {
            bail!(
                "the ROS master at {} stopped answering: the run ends with the arm held (restart roscore, then \
                 cabwipe)",
                self.node.master()
            );
        }
        Ok(())
    }

    fn publish(&mut self, mode: i32, values: &[f64]) {
        self.cmd.publish(&JointCommand { mode, command: values.to_vec(), names: self.names.clone() });
        self.counters[1] += 1;
    }
}

/// Asks the master `getUri` every 0.5 s; one that has not answered for 1 s is lost.
fn watch_master(node: Node, lost: Arc<AtomicBool>, done: Arc<AtomicBool>) {
    let _ = std::thread::Builder::new().name("baxter-master-watch".into()).spawn(move || {
        let mut last_ok = Instant::now();
        while !done.load(Ordering::SeqCst) {
            if node.master_uri_check().is_ok() {
                last_ok = Instant::now();
            } else if last_ok.elapsed() > Duration::from_secs(1) {
                lost.store(true, Ordering::SeqCst);
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    });
}

impl Robot for BaxterArm {
    fn read(&mut self, tick: &JointState) -> Result<JointState> {
        self.newest(tick.header.source_stamp_ns as f64 * 1e-9)?;
        self.check()?;
        Ok(tick_state(tick, &self.q, &self.qd))
    }

    fn send(&mut self, c: &JointVelocityCommand) -> Result<()> {
        let n = self.names.len();
        self.publish(JointCommand::VELOCITY_MODE, &c.velocity[..n]);
        self.notice.send(notice(c, self.counters[1]))
    }

    fn stop(&mut self, zero: &JointVelocityCommand) -> Result<()> {
        self.send(zero)
    }

    /// On any exit, a period after the zero velocity: position mode at the current angles, then
    /// the node unregisters.
    fn close(&mut self) {
        // A control period between the zero velocity and the hold: a robot that takes the newest
        // command at its own rate (a subscriber queue of one) sees the zero first.
        std::thread::sleep(Duration::from_secs_f64(self.period_s));
        let _ =
            self.js.drain().into_iter().flatten().last().and_then(|m| joints_of(&m, &self.names).ok()).map(|(q, _)| {
                self.q = q;
            });
        let q = self.q.clone();
        self.publish(JointCommand::POSITION_MODE, &q);
        self.watch_done.store(true, Ordering::SeqCst);
        // Let the last command leave before the connections close.
        std::thread::sleep(Duration::from_millis(20));
        self.node.shutdown();
    }

    fn counters(&self) -> Option<[u64; DEVICE_COUNTERS]> {
        let mut c = [0; DEVICE_COUNTERS];
        c[..4].copy_from_slice(&self.counters);
        c[2] = self.tick.stale;
        Some(c)
    }
}
