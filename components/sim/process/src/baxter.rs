//! The emulated Baxter beside the sim plant (`[actuator_bridge.baxter] emulate = true`): a
//! Baxter on a ROS master (the manifest's `master_uri`, else a master of cabwipe's own on a free
//! loopback port), whose limb is the plant's arm ([`crate::topic_arm`]). The plant's joints go
//! out as `/robot/joint_states` (stamped with the plant's time) and follow the limb
//! controller's velocities ([`cabwipe_baxter::robot`]: the command timeout, the velocity
//! limits, position hold). The bridge finds the master through the graph's rendezvous file
//! ([`RENDEZVOUS`]).

use crate::topic_arm::{ArmHost, EmulatedArm};
use crate::PlantConfig;
use anyhow::{anyhow, Context, Result};
use cabwipe_baxter::emulator::Emulated;
use cabwipe_baxter::robot::{Event, Mode};
use cabwipe_interfaces::DEVICE_COUNTERS;
use cabwipe_ros1::master::Master;
use cabwipe_runtime::Graph;
use std::path::PathBuf;
use std::time::Duration;

/// The rendezvous of an emulated Baxter: the master's URI.
pub const RENDEZVOUS: &str = cabwipe_node::rendezvous::BAXTER_MASTER;

struct Baxter {
    emu: Emulated,
    /// The master cabwipe started, if the manifest named none (it lives as long as the host).
    _master: Option<Master>,
    master_uri: String,
    link: PathBuf,
}

/// `None` unless the manifest asks for an emulated Baxter.
pub fn start(c: &PlantConfig, graph: Option<&Graph>, lockstep: bool) -> Result<Option<ArmHost>> {
    let Some(p) = c.bridge.baxter.as_ref().filter(|p| p.emulate && c.bridge.backend == "baxter") else {
        return Ok(None);
    };
    let mut b = on_master(c, &p.master_uri, &p.side)?;
    if let Some(graph) = graph {
        b.link = cabwipe_node::rendezvous::write_text(graph, RENDEZVOUS, "Baxter emulator", &b.master_uri)?;
    }
    Ok(Some(ArmHost::new(Box::new(b), c.chain.dof(), lockstep)))
}

/// An emulated Baxter of the manifest's arm on `master_uri` (empty: a master of its own on
/// 127.0.0.1), for `cabwipe emulate baxter`.
pub fn host_on_master(c: &PlantConfig, master_uri: &str, side: &str) -> Result<ArmHost> {
    Ok(ArmHost::new(Box::new(on_master(c, master_uri, side)?), c.chain.dof(), false))
}

fn on_master(c: &PlantConfig, master_uri: &str, side: &str) -> Result<Baxter> {
    let (master, uri) = if master_uri.is_empty() {
        let m = Master::start("127.0.0.1:0").context("Baxter emulator: cannot start a ROS master on loopback")?;
        let uri = m.uri.clone();
        (Some(m), uri)
    } else {
        (None, master_uri.to_string())
    };
    let vmax = c.chain.limits().map(|l| l.velocity).collect();
    let emu = Emulated::start(&uri, side, c.q0, vmax).map_err(|e| anyhow!("Baxter emulator: {e}"))?;
    eprintln!("sim: emulated Baxter ({side} limb) on the ROS master {uri}");
    Ok(Baxter { emu, _master: master, master_uri: uri, link: PathBuf::new() })
}

impl EmulatedArm for Baxter {
    fn label(&self) -> &'static str {
        "emulated Baxter"
    }
    fn wire(&self) -> &'static str {
        "TCPROS"
    }
    fn cycle(&mut self, q: &[f64], qd: &[f64], now_s: f64, stamp_ns: u64) -> (Vec<f64>, bool) {
        self.emu.cycle(q, qd, now_s, stamp_ns)
    }
    fn say_events(&mut self) {
        for e in self.emu.take_events() {
            match e {
                Event::Ignored(why) => eprintln!("sim: emulated Baxter: a command ignored: {why}"),
                Event::Timeout { after_s } => {
                    eprintln!(
                        "sim: emulated Baxter: no command for {:.0} ms: velocity mode left, position held",
                        after_s * 1e3
                    )
                }
                e => eprintln!("sim: emulated Baxter: {e:?}"),
            }
        }
    }
    fn wait_for_commands(&self, k: u64, timeout: Duration) -> bool {
        self.emu.wait_for_commands(k, timeout)
    }
    fn command_wake(&self) -> &std::os::unix::net::UnixStream {
        self.emu.command_wake()
    }
    /// The robot keeps running after the graph ends: its command timeout leaves velocity mode.
    fn still_moving(&self) -> bool {
        matches!(self.emu.mode(), Mode::Velocity(_))
    }
    /// [`cabwipe_interfaces::BAXTER_EMULATOR_COUNTERS`], and the rendezvous gone.
    fn finish(&mut self) -> [u64; DEVICE_COUNTERS] {
        if !self.link.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.link);
        }
        let c = self.emu.counters();
        let moving = matches!(self.emu.mode(), Mode::Velocity(v) if v.iter().any(|x| *x != 0.0));
        self.emu.shutdown();
        let mut out = [0; DEVICE_COUNTERS];
        out[..7].copy_from_slice(&[
            c.joint_states,
            c.states,
            c.commands,
            c.ignored,
            c.timeouts,
            c.position_commands,
            moving as u64,
        ]);
        out
    }
    fn ros_master(&self) -> Option<&str> {
        Some(&self.master_uri)
    }
}

/// The joint velocities a Baxter reports: the mean over the last 10 cycles of its joint angles
/// (a 1 ms difference of 14-bit encoder counts would be ±0.38 rad/s of noise).
#[derive(Debug, Default)]
pub struct VelocityWindow {
    window: std::collections::VecDeque<Vec<f64>>,
}

impl VelocityWindow {
    /// Sets `js`'s first `n` velocities from its positions and the window's, `cycle_ns` apart.
    pub fn apply(&mut self, js: &mut cabwipe_interfaces::JointState, n: usize, cycle_ns: u64) {
        self.window.push_back(js.position[..n].to_vec());
        if self.window.len() > 11 {
            self.window.pop_front();
        }
        let span_s = (self.window.len() - 1) as f64 * cycle_ns as f64 * 1e-9;
        match (self.window.front(), span_s > 0.0) {
            (Some(old), true) => {
                for (v, (q, o)) in js.velocity[..n].iter_mut().zip(js.position[..n].iter().zip(old)) {
                    *v = (q - o) / span_s;
                }
            }
            _ => js.velocity[..n].fill(0.0),
        }
    }
}
