//! The emulated Universal Robots controller beside the sim plant (`[actuator_bridge.ur_rtde]` or
//! `[sensor.ur_rtde]` with `emulate = true`): RTDE, the secondary interface and the dashboard on
//! loopback ports of its own (written to a rendezvous file the bridge and the sensor read), the
//! plant's joints as `actual_q`/`actual_qd`, the plant's wrench at F as the wrist sensor's
//! `ft_raw_wrench` (in N, with the `[sensor]` bias and noise), and — when the bridge drives it —
//! the plant's joints following the program's `speedj`.
//!
//! The controller's cycle is the plant's sample (run.rate_hz; a real e-Series cycles at 500 Hz,
//! a CB3 at 125 Hz). Each period has one cycle: when the bridge's command arrives (in real time
//! the RTDE port wakes the plant; in lockstep the bridge's notice on `sim/joint_command` says
//! which command counter to wait for), or at the sample if none came — so a command acts over the
//! next period as on the sim backend, and the program's watchdog counts the periods without one.

use crate::PlantConfig;
use anyhow::{Context, Result};
use cabwipe_kinematics::tool::wrench_in;
use cabwipe_kinematics::{Chain, ChainWorkspace};
use cabwipe_runtime::Graph;
use cabwipe_sensor::SimSensor;
use cabwipe_sim::Plant;
use cabwipe_ur_rtde::robot::{Addresses, Emulated, Faults, Limits};
use nalgebra::{Isometry3, Vector3};
use std::path::PathBuf;
use std::time::{Duration, Instant};

pub struct UrHost {
    emu: Emulated,
    /// The bridge drives the arm through the emulator (else only the sensor reads it).
    drives: bool,
    lockstep: bool,
    link: PathBuf,
    chain: Chain,
    ws: ChainWorkspace,
    /// F in N, S in F, the tool's mass and centre of mass (in F).
    n_t_f: Isometry3<f64>,
    f_t_s: Isometry3<f64>,
    mass: f64,
    com: Vector3<f64>,
    sensor: SimSensor,
    /// The wrench at F last sampled (the plant's truth).
    wrench_f: [f64; 6],
    program_seen: bool,
    lost_told: bool,
}

impl UrHost {
    /// `None` unless the manifest asks for an emulated controller; its ports are free ones on
    /// 127.0.0.1, written to the graph's rendezvous file.
    pub fn start(c: &PlantConfig, graph: &Graph, drives: bool, lockstep: bool) -> Result<UrHost> {
        let any = "127.0.0.1:0".to_string();
        let at = Addresses { rtde: any.clone(), script: any.clone(), dashboard: any };
        let mut host = UrHost::new(c, &at, lockstep, drives)?;
        let e = &host.emu;
        let text = Addresses {
            rtde: e.rtde.address.to_string(),
            script: e.script.address.to_string(),
            dashboard: e.dashboard.address.to_string(),
        }
        .to_text();
        host.link =
            cabwipe_node::rendezvous::write_text(graph, cabwipe_node::rendezvous::UR_CONTROLLER, "UR emulator", &text)?;
        Ok(host)
    }

    /// An emulated controller of the manifest's robot on `at` (the emulator's settings and
    /// faults from `[actuator_bridge.ur_rtde]`, or the defaults).
    pub fn new(c: &PlantConfig, at: &Addresses, lockstep: bool, drives: bool) -> Result<UrHost> {
        let seed = c.seed;
        let p = c.bridge.ur_rtde.clone().unwrap_or_else(|| toml::from_str("emulate = true").expect("defaults"));
        let limits =
            Limits { q: c.chain.limits().map(|l| (l.lower, l.upper)).collect(), force_n: p.emulator.force_limit_n };
        let f = &p.faults;
        let faults = Faults {
            protective_stop_at_s: f.protective_stop_at_s,
            drop_connections_at_s: f.drop_connections_at_s,
            stall_at_s: f.stall_at_s,
            stall_for_s: f.stall_for_s,
        };
        let emu = Emulated::start(at, p.emulator.version, p.emulator.remote_control, c.rate_hz, limits, faults)
            .with_context(|| {
                format!("UR emulator: cannot open its ports ({}, {}, {})", at.rtde, at.script, at.dashboard)
            })?;
        eprintln!(
            "sim: emulated UR controller {:?} — RTDE {}, secondary {}, dashboard {}",
            p.emulator.version, emu.rtde.address, emu.script.address, emu.dashboard.address
        );
        let tool = c.tool;
        let n_t_f = tool.n_t_f();
        Ok(UrHost {
            emu,
            drives,
            lockstep,
            link: PathBuf::new(),
            chain: c.chain.clone(),
            ws: c.chain.workspace(),
            n_t_f,
            f_t_s: n_t_f.inverse() * tool.n_t_s(),
            mass: tool.mass,
            com: Vector3::from(tool.com),
            sensor: SimSensor::new(c.sensor, seed ^ 0x5552_5254_4445, 0, c.rate_hz),
            wrench_f: [0.0; 6],
            program_seen: false,
            lost_told: false,
        })
    }

    /// Whether the joints follow the emulated controller (not the graph's commands).
    pub fn drives(&self) -> bool {
        self.drives
    }

    /// The force on the tool from outside at the TCP (S), payload compensated, in G's
    /// orientation — what the controller reports as `actual_TCP_force`.
    fn tcp_force(&self, g_t_f: &Isometry3<f64>) -> [f64; 6] {
        let w = self.wrench_f;
        let gravity_f = g_t_f.rotation.inverse() * Vector3::new(0.0, 0.0, -9.81 * self.mass);
        let f = Vector3::new(w[0], w[1], w[2]) - gravity_f;
        let t = Vector3::new(w[3], w[4], w[5]) - self.com.cross(&gravity_f);
        let at_s = wrench_in(&self.f_t_s, [f.x, f.y, f.z, t.x, t.y, t.z]);
        let r = g_t_f.rotation * self.f_t_s.rotation;
        let (fg, tg) = (r * Vector3::new(at_s[0], at_s[1], at_s[2]), r * Vector3::new(at_s[3], at_s[4], at_s[5]));
        [fg.x, fg.y, fg.z, tg.x, tg.y, tg.z]
    }

    /// The controller senses the plant now.
    fn sense(&mut self, plant: &mut Plant) {
        let js = plant.joint_state();
        let n = self.chain.dof();
        let q = &js.position[..n];
        let g_t_f = self.chain.forward(q, &mut self.ws).map(|g_t_n| g_t_n * self.n_t_f).unwrap_or_default();
        let raw_f = self.sensor.measure(&self.wrench_f);
        let raw_n = wrench_in(&self.n_t_f.inverse(), raw_f);
        let tcp = self.tcp_force(&g_t_f);
        self.emu.sense(plant.time_ns() as f64 * 1e-9, q, &js.velocity[..n], raw_n, tcp);
    }

    fn cycle(&mut self, plant: &mut Plant) {
        let qd = self.emu.cycle(plant.time_ns() as f64 * 1e-9);
        if self.drives {
            plant.set_command(&qd[..self.chain.dof()]);
        }
        for e in self.emu.take_events() {
            eprintln!("sim: emulated UR controller: {e}");
        }
    }

    /// Each plant sample (with the plant's wrench at F): the controller senses; its cycle runs
    /// if no command ran it this period; the samples go out.
    pub fn on_sample(&mut self, plant: &mut Plant, wrench_f: &[f64; 6]) {
        self.wrench_f = *wrench_f;
        self.sense(plant);
        if self.lockstep && self.drives && !self.program_seen {
            self.wait_for_program(plant);
        }
        if !self.emu.cycled {
            self.cycle(plant);
        }
        self.emu.cycled = false;
        self.emu.publish(plant.time_ns() as f64 * 1e-9);
    }

    /// Lockstep: the bridge sent its program before it said it was ready; the first cycle waits
    /// for it (up to 5 s), so that the run does not depend on when the script port read it.
    fn wait_for_program(&mut self, plant: &mut Plant) {
        let t0 = Instant::now();
        while !self.emu.program_running() && t0.elapsed() < Duration::from_secs(5) {
            self.cycle(plant);
            std::thread::sleep(Duration::from_millis(1));
        }
        self.program_seen = self.emu.program_running();
    }

    /// A command arrived: the cycle runs now, with the plant as it is.
    pub fn on_inputs(&mut self, plant: &mut Plant) {
        self.emu.rtde.take_wake();
        self.sense(plant);
        self.cycle(plant);
    }

    /// Lockstep: waits (up to 1 s) until the command counter `k` of the bridge's notice has
    /// reached the controller's register. A command that never arrives (the bridge's connection
    /// is gone) is said once and the plant goes on: the controller keeps its registers, and the
    /// program's watchdog stops the arm.
    pub fn settle(&mut self, k: i32) {
        let t0 = Instant::now();
        while self.emu.int_register(0) < k {
            if t0.elapsed() > Duration::from_secs(1) {
                if !self.lost_told {
                    eprintln!("sim: emulated UR controller: the bridge's command {k} never arrived over RTDE");
                    self.lost_told = true;
                }
                return;
            }
            std::thread::sleep(Duration::from_micros(20));
        }
    }

    /// On the plant's way out: a real controller keeps running after the graph ends, so the
    /// program's watchdog (or the bridge's stopj) still brings the arm to rest — the plant runs
    /// the controller's cycles on (in real time, up to 2 s) until no program runs.
    pub fn wind_down(&mut self, plant: &mut Plant, period_ns: u64) {
        let t0 = Instant::now();
        while self.drives && self.emu.program_running() && t0.elapsed() < Duration::from_secs(2) {
            plant.advance_to(plant.time_ns() + period_ns);
            self.sense(plant);
            self.cycle(plant);
            if !self.lockstep {
                std::thread::sleep(Duration::from_nanos(period_ns));
            }
        }
    }

    /// The descriptor the RTDE port makes readable when inputs arrive (real time).
    pub fn input_wake(&self) -> &std::os::unix::net::UnixStream {
        self.emu.rtde.input_wake()
    }

    /// The counters ([`cabwipe_interfaces::UR_EMULATOR_COUNTERS`]).
    pub fn finish(self) -> [u64; cabwipe_interfaces::DEVICE_COUNTERS] {
        if !self.link.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.link);
        }
        let c = self.emu.counters;
        let s = self.emu.rtde.counters();
        let get = |a: &std::sync::atomic::AtomicU64| a.load(std::sync::atomic::Ordering::Relaxed);
        [
            get(&s.samples),
            get(&s.skipped),
            get(&s.input_packages),
            c.programs,
            c.watchdog_stops,
            c.protective_stops,
            c.watchdog_stop_ms,
            get(&s.dropped),
        ]
    }
}
