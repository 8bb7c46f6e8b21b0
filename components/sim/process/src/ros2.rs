//! The emulated ros2_control arm beside the sim plant (`[actuator_bridge.ros2] emulate = true`):
//! [`cabwipe_ros2::emulator`] on the manifest's domain, with the discovery range and QoS the
//! bridge uses, whose joints are the plant's ([`crate::topic_arm`]). Its forward controller
//! holds the last command for ever (ros2_controllers' rule), so nothing winds the arm down
//! after the graph: the bridge's zero, or its guard's, is what stops it.

use crate::topic_arm::{ArmHost, EmulatedArm};
use crate::PlantConfig;
use anyhow::{anyhow, Result};
use cabwipe_actuator_bridge::Ros2Params;
use cabwipe_interfaces::DEVICE_COUNTERS;
use cabwipe_ros2::emulator::{ArmConfig, Emulated};
use cabwipe_ros2::{Qos, Range};
use std::time::Duration;

struct Ros2Arm {
    emu: Emulated,
}

/// `None` unless the manifest asks for an emulated ros2_control arm.
pub fn start(c: &PlantConfig, lockstep: bool) -> Result<Option<ArmHost>> {
    let Some(p) = c.bridge.ros2.as_ref().filter(|p| p.emulate && c.bridge.backend == "ros2") else {
        return Ok(None);
    };
    Ok(Some(host(c, p, p.domain_id, lockstep)?))
}

/// An emulated arm of the manifest on `domain_id` (`cabwipe emulate ros2 --domain`).
pub fn host(c: &PlantConfig, p: &Ros2Params, domain_id: u16, lockstep: bool) -> Result<ArmHost> {
    let chain: Vec<String> = c.chain.joint_names().map(String::from).collect();
    let range = Range::parse(&p.discovery).ok_or_else(|| anyhow!("ros2.discovery `{}`", p.discovery))?;
    let cfg = ArmConfig {
        domain_id,
        range,
        qos: Qos::parse(&p.qos).ok_or_else(|| anyhow!("ros2.qos `{}`", p.qos))?,
        joint_states_topic: p.joint_states_topic.clone(),
        command_topic: p.command_topic.clone(),
        controller_joints: p.controller_joints(&chain),
        chain,
        rate_hz: c.rate_hz,
        q0: c.q0.to_vec(),
    };
    let emu = Emulated::start(&cfg).map_err(|e| anyhow!("ros2_control emulator: {e}"))?;
    eprintln!(
        "sim: emulated ros2_control arm on DDS domain {domain_id} (discovery {}): {} ← {}",
        p.discovery, cfg.joint_states_topic, cfg.command_topic
    );
    Ok(ArmHost::new(Box::new(Ros2Arm { emu }), c.chain.dof(), lockstep))
}

impl EmulatedArm for Ros2Arm {
    fn label(&self) -> &'static str {
        "emulated ros2_control arm"
    }
    fn wire(&self) -> &'static str {
        "DDS"
    }
    fn cycle(&mut self, q: &[f64], qd: &[f64], now_s: f64, stamp_ns: u64) -> (Vec<f64>, bool) {
        self.emu.cycle(q, qd, now_s, stamp_ns)
    }
    fn say_events(&mut self) {
        for e in self.emu.take_events() {
            eprintln!("sim: emulated ros2_control arm: {e}");
        }
    }
    fn wait_for_commands(&self, k: u64, timeout: Duration) -> bool {
        self.emu.wait_for_commands(k, timeout)
    }
    fn command_wake(&self) -> &std::os::unix::net::UnixStream {
        self.emu.command_wake()
    }
    /// A forward controller has no timeout: the arm moves until a zero command arrives.
    fn still_moving(&self) -> bool {
        self.emu.moving()
    }
    /// [`cabwipe_interfaces::ROS2_EMULATOR_COUNTERS`].
    fn finish(&mut self) -> [u64; DEVICE_COUNTERS] {
        let c = self.emu.counters();
        let moving = self.emu.moving();
        self.emu.shutdown();
        let mut out = [0; DEVICE_COUNTERS];
        out[..4].copy_from_slice(&[c.joint_states, c.commands, c.refused, moving as u64]);
        out
    }
}
