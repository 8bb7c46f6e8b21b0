//! The emulated Baxter beside the sim plant (`[actuator_bridge.baxter] emulate = true`): a
//! Baxter on a ROS master (the manifest's `master_uri`, else a master of cabwipe's own on a free
//! loopback port), whose limb is the plant's arm. The plant's joints go out as
//! `/robot/joint_states` (stamped with the plant's time) and follow the limb controller's
//! velocities ([`cabwipe_baxter::robot`]: the command timeout, the velocity limits, position
//! hold).
//!
//! The limb's cycle is the plant's sample, and a command that arrives between samples acts at
//! once (in real time its arrival wakes the plant; in lockstep the bridge's notice on
//! `sim/joint_command` says how many commands to wait for) — so a command acts over the rest of
//! the period, as on the sim backend. The bridge finds the master through the graph's
//! rendezvous file ([`RENDEZVOUS`]).

use crate::PlantConfig;
use anyhow::{anyhow, Context, Result};
use cabwipe_baxter::emulator::Emulated;
use cabwipe_baxter::robot::Event;
use cabwipe_ros1::master::Master;
use cabwipe_runtime::Graph;
use cabwipe_sim::Plant;
use std::path::PathBuf;
use std::time::Duration;

/// The rendezvous of an emulated Baxter: the master's URI.
pub const RENDEZVOUS: &str = cabwipe_node::rendezvous::BAXTER_MASTER;

pub struct BaxterHost {
    emu: Emulated,
    /// The master cabwipe started, if the manifest named none (it lives as long as the host).
    _master: Option<Master>,
    pub master_uri: String,
    link: PathBuf,
    lockstep: bool,
    dof: usize,
    lost_told: bool,
    /// The velocities last set on the plant.
    last_set: Vec<f64>,
    /// The joints the plant last read.
    last_js: cabwipe_interfaces::JointState,
}

impl BaxterHost {
    /// `None` unless the manifest asks for an emulated Baxter.
    pub fn start(c: &PlantConfig, graph: Option<&Graph>, lockstep: bool) -> Result<Option<BaxterHost>> {
        let Some(p) = c.bridge.baxter.as_ref().filter(|p| p.emulate && c.bridge.backend == "baxter") else {
            return Ok(None);
        };
        let host = BaxterHost::on_master(c, &p.master_uri, &p.side, lockstep)?;
        let Some(graph) = graph else { return Ok(Some(host)) };
        let link = cabwipe_node::rendezvous::write_text(graph, RENDEZVOUS, "Baxter emulator", &host.master_uri)?;
        Ok(Some(BaxterHost { link, ..host }))
    }

    /// An emulated Baxter of the manifest's arm on `master_uri` (empty: a master of its own on
    /// 127.0.0.1).
    pub fn on_master(c: &PlantConfig, master_uri: &str, side: &str, lockstep: bool) -> Result<BaxterHost> {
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
        Ok(BaxterHost {
            emu,
            _master: master,
            master_uri: uri,
            link: PathBuf::new(),
            lockstep,
            dof: c.chain.dof(),
            lost_told: false,
            last_set: vec![0.0; c.chain.dof()],
            last_js: cabwipe_interfaces::JointState::default(),
        })
    }

    /// The limb's cycle with the joints as last sampled (a new reading would draw the realistic
    /// plant's encoder noise again, and the run would differ from `cabwipe sim`): the commands
    /// that arrived, then its velocities to the plant; the joint states go out when due.
    fn cycle(&mut self, plant: &mut Plant) {
        let js = self.last_js;
        let (q, qd) = (&js.position[..self.dof], &js.velocity[..self.dof]);
        let t = plant.time_ns();
        let (v, took) = self.emu.cycle(q, qd, t as f64 * 1e-9, js.header.source_stamp_ns);
        // A set-point reaches the servos when the limb's controller changes it (a command taken,
        // the timeout's hold, the position servo), once — as the sim backend sets one per
        // command: the realistic plant's command path counts each as a packet.
        if took || v != self.last_set {
            plant.set_command(&v);
            self.last_set = v;
        }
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

    /// The plant's own command timeout (the sim backend's stand-in for a robot controller's
    /// watchdog) is off: the emulated limb controller is the robot's, with its own timeout.
    pub fn take_over(plant: &mut Plant) {
        plant.set_command_timeout(None);
    }

    /// Each plant sample, with the joints it read: the limb's cycle, and their joint states.
    pub fn on_sample(&mut self, plant: &mut Plant, js: &cabwipe_interfaces::JointState) {
        self.last_js = *js;
        self.cycle(plant);
    }

    /// Lockstep: waits (up to 1 s) until the bridge's `k`-th command has arrived, then the
    /// limb's cycle runs with it. One that never arrives (the bridge is gone) is said once and
    /// the plant goes on: the robot's command timeout holds the arm.
    pub fn settle(&mut self, plant: &mut Plant, k: u64) {
        if !self.emu.wait_for_commands(k, Duration::from_secs(1)) && !self.lost_told {
            eprintln!("sim: emulated Baxter: the bridge's command {k} never arrived over TCPROS");
            self.lost_told = true;
        }
        self.cycle(plant);
    }

    /// Real time: a command arrived; the limb's cycle runs now.
    pub fn on_inputs(&mut self, plant: &mut Plant) {
        self.cycle(plant);
    }

    /// The descriptor readable when a command has arrived (real time).
    pub fn command_wake(&self) -> &std::os::unix::net::UnixStream {
        self.emu.command_wake()
    }

    /// On the plant's way out: the robot keeps running after the graph ends, so its command
    /// timeout still brings the arm to a hold — the plant runs the limb on (up to 1 s) until
    /// it is no longer in velocity mode.
    pub fn wind_down(&mut self, plant: &mut Plant, period_ns: u64) {
        let t0 = std::time::Instant::now();
        while matches!(self.emu.mode(), cabwipe_baxter::robot::Mode::Velocity(_))
            && t0.elapsed() < Duration::from_secs(1)
        {
            plant.advance_to(plant.time_ns() + period_ns);
            let js = plant.joint_state();
            self.on_sample(plant, &js);
            if !self.lockstep {
                std::thread::sleep(Duration::from_nanos(period_ns));
            }
        }
    }

    /// The counters ([`cabwipe_interfaces::BAXTER_EMULATOR_COUNTERS`]), and the rendezvous gone.
    pub fn finish(mut self) -> [u64; cabwipe_interfaces::DEVICE_COUNTERS] {
        if !self.link.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.link);
        }
        let c = self.emu.counters();
        let moving = matches!(self.emu.mode(), cabwipe_baxter::robot::Mode::Velocity(v) if v.iter().any(|x| *x != 0.0));
        self.emu.shutdown();
        let mut out = [0; cabwipe_interfaces::DEVICE_COUNTERS];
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
}
