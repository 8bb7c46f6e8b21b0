//! The actuator bridge's `ros2` backend: any ros2_control arm over DDS, driven through a
//! forward_command_controller of the `velocity` interface (`std_msgs/Float64MultiArray`, one
//! value per joint in the controller's `joints` order) and read from its joint_state_broadcaster
//! (`sensor_msgs/JointState`, matched by name).
//!
//! At start (any failure is one `error:` line and exit 2, before anything moves): the first
//! joint state (every joint of the manifest's chain in it, by name), then a subscriber of the
//! command topic of the right type (none: which controller to switch to), then the zero-velocity
//! guard ([`cabwipe_ros2::guard`]) matched with it. Each tick: the newest joint state (from an
//! emulated arm, the one stamped with the tick's plant time). Each command: the velocities in
//! the controller's order. On every exit: zero velocity — a forward_command_controller has no
//! timeout and would hold the last command for ever — and, should the bridge die instead, the
//! guard commands zero when the bridge's end of its pipe closes.

use crate::topic::{notice, tick_state, TickWait};
use crate::Robot;
use anyhow::{anyhow, bail, Result};
use cabwipe_actuator_bridge::Ros2Params;
use cabwipe_interfaces::{JointState, JointVelocityCommand, DEVICE_COUNTERS};
use cabwipe_node::transport::Out;
use cabwipe_ros2::arm::{joints_of, positions};
use cabwipe_ros2::dds::{Publisher, Stream};
use cabwipe_ros2::guard::{Guard, GuardConfig};
use cabwipe_ros2::msgs::{Float64MultiArray, JointState as RosJointState, RosMessage};
use cabwipe_ros2::{Participant, Qos, Range};
use cabwipe_runtime::Graph;
use std::time::{Duration, Instant};

/// The DDS settings of the manifest's table.
fn link(p: &Ros2Params) -> Result<(Range, Qos)> {
    let range = Range::parse(&p.discovery).ok_or_else(|| anyhow!("ros2.discovery `{}`", p.discovery))?;
    let qos = Qos::parse(&p.qos).ok_or_else(|| anyhow!("ros2.qos `{}`", p.qos))?;
    Ok((range, qos))
}

fn undecodable(e: String) -> anyhow::Error {
    anyhow!("a joint state that does not decode: {e}")
}

/// What the start finds: the participant, the joint states, the first of them read.
struct Connected {
    p: Participant,
    js: Stream<RosJointState>,
    first: RosJointState,
    q: Vec<f64>,
    qd: Vec<f64>,
    timeout: Duration,
}

fn connect(p: &Ros2Params, names: &[String]) -> Result<Connected> {
    let (range, qos) = link(p)?;
    let timeout = Duration::from_secs_f64(p.timeout_s);
    let mut part = Participant::new("cabwipe_actuator_bridge", p.domain_id, range)?;
    let mut js = Stream::open(&mut part, &p.joint_states_topic, qos)?;
    let t0 = Instant::now();
    let first = loop {
        if let Some(m) = js.take(Duration::from_millis(50)).map_err(undecodable)?.pop() {
            break m;
        }
        if t0.elapsed() > timeout {
            let other: Vec<String> = part
                .writers_of(&p.joint_states_topic)
                .into_iter()
                .filter(|t| *t != RosJointState::dds_type())
                .collect();
            if !other.is_empty() {
                bail!("{} is published as {}, not sensor_msgs/msg/JointState", p.joint_states_topic, other.join(", "));
            }
            bail!(
                "no joint states on {} (DDS domain {}, discovery {}) after {:.1} s: is the arm's driver running with its \
                 joint_state_broadcaster active (`ros2 topic hz {}`), on ROS_DOMAIN_ID={}?",
                p.joint_states_topic,
                p.domain_id,
                p.discovery,
                timeout.as_secs_f64(),
                p.joint_states_topic,
                p.domain_id
            );
        }
    };
    let (q, qd) = joints_of(&first, names).map_err(|missing| {
        anyhow!(
            "the arm's joint states ({}) have no joint {} of the manifest's chain (it has {}): is [robot] the arm's URDF, \
             with its joint names?",
            p.joint_states_topic,
            missing.join(", "),
            first.name.join(", ")
        )
    })?;
    Ok(Connected { p: part, js, first, q, qd, timeout })
}

/// The command topic, with the controller's subscriber on it (one of another type refused).
fn command_topic(c: &mut Connected, p: &Ros2Params, qos: Qos) -> Result<Publisher<Float64MultiArray>> {
    let topic = &p.command_topic;
    let cmd = c.p.publisher::<Float64MultiArray>(topic, qos)?;
    let t0 = Instant::now();
    loop {
        let readers = c.p.readers_of(topic);
        if readers.contains(&Float64MultiArray::dds_type()) {
            return Ok(cmd);
        }
        if t0.elapsed() > c.timeout {
            if !readers.is_empty() {
                bail!("the subscriber of {topic} takes {}, not std_msgs/msg/Float64MultiArray", readers.join(", "));
            }
            let controller = topic.trim_start_matches('/').split('/').next().unwrap_or("forward_velocity_controller");
            bail!(
                "nothing subscribes {topic} after {:.1} s: activate the velocity controller, e.g. `ros2 control \
                 switch_controllers --activate {controller} --deactivate scaled_joint_trajectory_controller` (docs/hardware.md: \
                 \"Connecting a ROS 2 arm\")",
                c.timeout.as_secs_f64()
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Before a launch on a real arm: the joint states and their names, and the controller's
/// subscriber — nothing is commanded.
pub fn preflight(p: &Ros2Params, chain_names: &[String]) -> Result<()> {
    let (_, qos) = link(p)?;
    let mut c = connect(p, chain_names)?;
    command_topic(&mut c, p, qos).map(|_| ())
}

pub struct Ros2Arm {
    _p: Participant,
    names: Vec<String>,
    /// For each of the controller's joints, its index in the chain.
    ctl_from: Vec<usize>,
    cmd: Publisher<Float64MultiArray>,
    js: Stream<RosJointState>,
    guard: Option<Guard>,
    notice: Out<JointVelocityCommand>,
    tick: TickWait,
    period_s: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    stamp_s: f64,
    /// [`cabwipe_interfaces::ROS2_CLIENT_COUNTERS`] but the stale ticks (`tick`'s): joint
    /// states, commands published (the lockstep notice's number).
    counters: [u64; 2],
}

impl Ros2Arm {
    pub fn open(
        p: &Ros2Params,
        chain_names: Vec<String>,
        rate: f64,
        graph: &Graph,
        notice: Out<JointVelocityCommand>,
    ) -> Result<Ros2Arm> {
        let (range, qos) = link(p)?;
        let mut c = connect(p, &chain_names)?;
        let cmd = command_topic(&mut c, p, qos)?;
        let ctl = p.controller_joints(&chain_names);
        let ctl_from = positions(&ctl, &chain_names).into_iter().map(|i| i.expect("validated")).collect();
        let exe = std::env::current_exe().map_err(|e| anyhow!("the bridge's own program: {e}"))?;
        let guard = Guard::spawn(
            &exe,
            &GuardConfig {
                domain_id: p.domain_id,
                range,
                qos,
                topic: p.command_topic.clone(),
                joints: ctl.len(),
                timeout: c.timeout,
            },
        )?;
        Ok(Ros2Arm {
            names: chain_names,
            ctl_from,
            cmd,
            guard: Some(guard),
            notice,
            tick: TickWait::new(p.emulate, graph.lossless(), p.stall_ms, rate),
            period_s: 1.0 / rate,
            stamp_s: c.first.header.stamp.ns() as f64 * 1e-9,
            q: c.q,
            qd: c.qd,
            js: c.js,
            _p: c.p,
            counters: [1, 0],
        })
    }

    /// Takes the joint states that arrived; from an emulated arm, waits for the one of the
    /// tick at `t_s` (the plant stamps them with its time).
    fn newest(&mut self, t_s: f64) -> Result<()> {
        let mut got = false;
        for m in self.js.take(Duration::ZERO).map_err(undecodable)? {
            self.take(&m)?;
            got = true;
        }
        if let Some(deadline) = self.tick.deadline() {
            while !self.tick.current(self.stamp_s, t_s) {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                for m in self.js.take(left).map_err(undecodable)? {
                    self.take(&m)?;
                    got = true;
                }
            }
            got &= self.tick.current(self.stamp_s, t_s);
        }
        self.tick.settle(got, "the arm's joint states")
    }

    fn take(&mut self, m: &RosJointState) -> Result<()> {
        let (q, qd) = joints_of(m, &self.names)
            .map_err(|missing| anyhow!("the arm's joint states lost joint {}", missing.join(", ")))?;
        self.q = q;
        self.qd = qd;
        self.stamp_s = m.header.stamp.ns() as f64 * 1e-9;
        self.counters[0] += 1;
        Ok(())
    }

    /// The velocities (chain order) to the controller, in its joint order.
    fn publish(&mut self, v: &[f64]) -> Result<()> {
        let data = self.ctl_from.iter().map(|&i| v[i]).collect();
        self.cmd.publish(Float64MultiArray::of(data)).map_err(|e| anyhow!("a command not sent: {e:?}"))?;
        self.counters[1] += 1;
        Ok(())
    }
}

impl Robot for Ros2Arm {
    fn read(&mut self, tick: &JointState) -> Result<JointState> {
        self.newest(tick.header.source_stamp_ns as f64 * 1e-9)?;
        Ok(tick_state(tick, &self.q, &self.qd))
    }

    fn send(&mut self, c: &JointVelocityCommand) -> Result<()> {
        let n = self.names.len();
        self.publish(&c.velocity[..n])?;
        self.notice.send(notice(c, self.counters[1]))
    }

    fn stop(&mut self, zero: &JointVelocityCommand) -> Result<()> {
        self.send(zero)
    }

    /// On any exit, a period after the stop: zero once more (a controller that takes the newest
    /// command sees it last), then the guard is released — it commands zero too, and goes.
    fn close(&mut self) {
        std::thread::sleep(Duration::from_secs_f64(self.period_s));
        let _ = self.publish(&vec![0.0; self.names.len()]);
        if let Some(g) = self.guard.take() {
            g.release();
        }
    }

    fn counters(&self) -> Option<[u64; DEVICE_COUNTERS]> {
        let mut c = [0; DEVICE_COUNTERS];
        c[..3].copy_from_slice(&[self.counters[0], self.counters[1], self.tick.stale]);
        Some(c)
    }
}
