//! An emulated UR controller as a whole, for a host that owns the arm's physics (the sim plant,
//! or `cabwipe emulate ur`): the RTDE port, the secondary interface and the dashboard server on
//! their sockets, the program they run, and the controller's own safety. Each cycle the host
//! says where the arm is ([`Emulated::sense`]) and gets the joint velocities to drive
//! ([`Emulated::cycle`]), then the cycle's samples go out ([`Emulated::publish`]).
//!
//! Safety, as a controller's safety system does it (UR e-Series User Manual, "Safety
//! configuration"): a joint outside its position range or a TCP force above the force limit is a
//! **protective stop** — the arm stops, the program ends, `safety_mode` reads 3 until the
//! dashboard's `unlock protective stop`; no program runs meanwhile. The emulator stops the arm
//! within one cycle (a real one decelerates within its stopping time). Faults for tests: a
//! protective stop at a given time, all connections dropped, the output stream stalled.

use crate::emulator::{Controller, Request};
use crate::ports::TextPort;
use crate::program::Running;
use crate::server::{lock, Server};
use crate::state;

/// Where the three ports listen (`host:port`; port 0 picks a free one).
#[derive(Debug, Clone)]
pub struct Addresses {
    pub rtde: String,
    pub script: String,
    pub dashboard: String,
}

impl Addresses {
    /// The standard ports on `host`.
    pub fn standard(host: &str) -> Addresses {
        Addresses {
            rtde: format!("{host}:{}", crate::PORT),
            script: format!("{host}:{}", crate::ports::SCRIPT_PORT),
            dashboard: format!("{host}:{}", crate::ports::DASHBOARD_PORT),
        }
    }

    /// As an emulator writes its ports for its clients to find: `rtde=…`, `script=…`,
    /// `dashboard=…`, one a line.
    pub fn to_text(&self) -> String {
        format!("rtde={}\nscript={}\ndashboard={}\n", self.rtde, self.script, self.dashboard)
    }

    /// [`Addresses::to_text`] read back; `None` if a port is missing.
    pub fn from_text(text: &str) -> Option<Addresses> {
        let get = |k: &str| text.lines().find_map(|l| l.strip_prefix(k)?.strip_prefix('=')).map(str::to_string);
        Some(Addresses { rtde: get("rtde")?, script: get("script")?, dashboard: get("dashboard")? })
    }
}

/// The controller's safety limits.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Joint position ranges (rad).
    pub q: Vec<(f64, f64)>,
    /// TCP force limit (N).
    pub force_n: f64,
}

/// Faults (times in the host's seconds since the start).
#[derive(Debug, Clone, Default)]
pub struct Faults {
    pub protective_stop_at_s: Option<f64>,
    pub drop_connections_at_s: Option<f64>,
    pub stall_at_s: Option<f64>,
    pub stall_for_s: f64,
}

/// What the controller did, for the host's account.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RobotCounters {
    pub programs: u64,
    pub refused_scripts: u64,
    pub watchdog_stops: u64,
    pub protective_stops: u64,
    /// The last watchdog stop: from the last new command to the arm at rest (ms).
    pub watchdog_stop_ms: u64,
}

pub struct Emulated {
    pub rtde: Server,
    pub script: TextPort,
    pub dashboard: TextPort,
    running: Option<Running>,
    period_s: f64,
    limits: Limits,
    faults: Faults,
    dropped: bool,
    pub counters: RobotCounters,
    /// What happened, in words, for the host's log (taken with [`Emulated::take_events`]).
    events: Vec<String>,
    /// A command arrived since the last cycle (the host runs the cycle then).
    pub cycled: bool,
    /// The command counter at the last cycle, and when it last changed (host s).
    counter: i32,
    counter_changed_s: f64,
}

impl Emulated {
    /// Opens the ports of a controller of software `version`, its pendant's Remote Control switch
    /// as given, cycling at `rate_hz`.
    pub fn start(
        at: &Addresses,
        version: [u32; 4],
        remote_control: bool,
        rate_hz: f64,
        limits: Limits,
        faults: Faults,
    ) -> std::io::Result<Emulated> {
        let mut ctl = Controller::default();
        ctl.version = version;
        ctl.remote_control = remote_control;
        let rtde = Server::bind(&at.rtde, ctl, rate_hz)?;
        let script = TextPort::script(&at.script, rtde.controller.clone())?;
        let dashboard = TextPort::dashboard(&at.dashboard, rtde.controller.clone())?;
        Ok(Emulated {
            rtde,
            script,
            dashboard,
            running: None,
            period_s: 1.0 / rate_hz,
            limits,
            faults,
            dropped: false,
            counters: RobotCounters::default(),
            events: Vec::new(),
            cycled: false,
            counter: 0,
            counter_changed_s: 0.0,
        })
    }

    /// The arm as it is at `t_s`: what the outputs will say. The wrench is the wrist sensor's
    /// raw reading (`ft_raw_wrench`) and the force at the TCP (`actual_TCP_force`).
    pub fn sense(&mut self, t_s: f64, q: &[f64], qd: &[f64], ft_raw_wrench: [f64; 6], tcp_force: [f64; 6]) {
        let mut c = lock(&self.rtde.controller);
        c.timestamp = t_s;
        for i in 0..6 {
            c.q[i] = q.get(i).copied().unwrap_or(0.0);
            c.qd[i] = qd.get(i).copied().unwrap_or(0.0);
        }
        c.ft_raw_wrench = ft_raw_wrench;
        c.tcp_force = tcp_force;
    }

    fn protective_stop(&mut self, c: &mut Controller, why: String) {
        if c.safety_mode == state::SAFETY_PROTECTIVE_STOP {
            return;
        }
        c.safety_mode = state::SAFETY_PROTECTIVE_STOP;
        c.runtime_state = 1;
        self.running = None;
        self.counters.protective_stops += 1;
        self.events.push(format!("protective stop: {why}"));
    }

    /// The requests of the other ports, in order.
    fn take_requests(&mut self, c: &mut Controller) {
        for r in std::mem::take(&mut c.requests) {
            match r {
                Request::Run(mut p) if state::may_move(c.safety_mode) => {
                    // The controller's cycle, not the script's idea of it.
                    p.period_s = self.period_s;
                    self.running = Some(Running::start(p, c));
                    self.counters.programs += 1;
                    self.events.push("program started: cabwipe speedj loop".into());
                }
                Request::Run(_) => {
                    self.counters.refused_scripts += 1;
                    self.events
                        .push(format!("program not started: the robot is in {}", state::safety_mode(c.safety_mode)));
                }
                Request::Stopj(a) => {
                    if let Some(r) = self.running.as_mut() {
                        r.stopj(a);
                    }
                }
                Request::StopProgram => {
                    self.running = None;
                    c.runtime_state = 1;
                    self.events.push("program stopped (dashboard)".into());
                }
                Request::UnlockProtectiveStop => {
                    c.safety_mode = state::SAFETY_NORMAL;
                    self.events.push("protective stop unlocked (dashboard)".into());
                }
                Request::Refused(why) => {
                    self.counters.refused_scripts += 1;
                    self.events.push(format!("script refused: {why}"));
                }
            }
        }
    }

    /// One controller cycle at `t_s`: the requests, the safety checks, the program's loop body.
    /// The joint velocities to drive (zero with no program or in a stop).
    pub fn cycle(&mut self, t_s: f64) -> [f64; 6] {
        self.cycled = true;
        let rtde = self.rtde.controller.clone();
        let mut c = lock(&rtde);
        self.take_requests(&mut c);
        if c.int_register(0) != self.counter {
            self.counter = c.int_register(0);
            self.counter_changed_s = t_s;
        }
        if self.faults.protective_stop_at_s.is_some_and(|at| t_s >= at) {
            self.faults.protective_stop_at_s = None;
            self.protective_stop(&mut c, "injected (fault)".into());
        }
        for (i, (lo, hi)) in self.limits.q.clone().into_iter().enumerate().take(6) {
            let q = c.q[i];
            if q < lo || q > hi {
                self.protective_stop(&mut c, format!("joint {} at {q:.4} rad, outside [{lo:.4}, {hi:.4}]", i + 1));
            }
        }
        let f = (c.tcp_force[0].powi(2) + c.tcp_force[1].powi(2) + c.tcp_force[2].powi(2)).sqrt();
        if f > self.limits.force_n {
            self.protective_stop(&mut c, format!("TCP force {f:.1} N above the limit {:.1} N", self.limits.force_n));
        }
        let Some(r) = self.running.as_mut() else { return [0.0; 6] };
        let qd = r.cycle(&mut c);
        if r.done {
            if r.watchdog_fired {
                self.counters.watchdog_stops += 1;
                self.counters.watchdog_stop_ms = ((t_s - self.counter_changed_s) * 1e3).round().max(0.0) as u64;
                self.events
                    .push(format!("no command for {} s: stopped (the program's watchdog)", r.program.watchdog_s));
            }
            self.running = None;
        }
        qd
    }

    /// The cycle's samples to the RTDE clients (none while the stream is stalled); the
    /// connections dropped when that fault is due.
    pub fn publish(&mut self, t_s: f64) {
        if !self.dropped && self.faults.drop_connections_at_s.is_some_and(|at| t_s >= at) {
            self.dropped = true;
            self.rtde.drop_connections();
            self.events.push("all RTDE connections dropped (fault)".into());
        }
        if let Some(at) = self.faults.stall_at_s {
            if t_s >= at && t_s < at + self.faults.stall_for_s {
                return;
            }
        }
        self.rtde.cycle();
    }

    /// The input register `n` (integer) as written last.
    pub fn int_register(&self, n: u32) -> i32 {
        lock(&self.rtde.controller).int_register(n)
    }

    pub fn program_running(&self) -> bool {
        self.running.is_some()
    }

    pub fn take_events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::client::Client;
    use crate::codec::Value;
    use crate::program::Program;
    use std::time::{Duration, Instant};

    fn local() -> Addresses {
        Addresses { rtde: "127.0.0.1:0".into(), script: "127.0.0.1:0".into(), dashboard: "127.0.0.1:0".into() }
    }

    fn limits() -> Limits {
        Limits { q: vec![(-1.0, 1.0); 6], force_n: 100.0 }
    }

    /// Cycles until `f` holds (each cycle senses the arm at rest at `q`).
    fn until(e: &mut Emulated, q: [f64; 6], f: impl Fn(&Emulated) -> bool) -> usize {
        let t0 = Instant::now();
        let mut k = 0;
        while !f(e) {
            e.sense(k as f64 * 0.002, &q, &[0.0; 6], [0.0; 6], [0.0; 6]);
            e.cycle(k as f64 * 0.002);
            e.publish(k as f64 * 0.002);
            k += 1;
            assert!(t0.elapsed() < Duration::from_secs(3), "never");
            std::thread::sleep(Duration::from_millis(1));
        }
        k
    }

    #[test]
    fn a_program_sent_drives_the_arm_and_a_limit_stops_it_for_good() {
        let mut e = Emulated::start(&local(), [5, 11, 0, 0], true, 500.0, limits(), Faults::default()).unwrap();
        let p = Program { accel: 200.0, watchdog_s: 0.05, period_s: 0.002 };
        let t = Duration::from_secs(2);
        crate::ports::send_script(&e.script.address.to_string(), &p.script(), t).unwrap();
        until(&mut e, [0.0; 6], |e| e.program_running());
        let mut c = Client::connect(&e.rtde.address.to_string(), t).unwrap();
        let names: Vec<String> = (0..6).map(|i| format!("input_double_register_{i}")).collect();
        let mut names: Vec<&str> = names.iter().map(String::as_str).collect();
        names.push("input_int_register_0");
        c.setup_inputs(&names).unwrap();
        let mut v: Vec<Value> = (0..6).map(|i| Value::Double(0.05 * i as f64)).collect();
        v.push(Value::Int32(1));
        c.write(&v).unwrap();
        until(&mut e, [0.0; 6], |e| e.int_register(0) == 1);
        // 200 rad/s² × 2 ms = 0.4 rad/s per cycle: the targets (≤ 0.25) are reached in one.
        let qd = e.cycle(1.0);
        assert_eq!(qd, std::array::from_fn(|i| 0.05 * i as f64));
        // Joint 2 past its range: a protective stop, the program gone, nothing moves.
        e.sense(1.002, &[0.0, 1.2, 0.0, 0.0, 0.0, 0.0], &[0.0; 6], [0.0; 6], [0.0; 6]);
        assert_eq!(e.cycle(1.002), [0.0; 6]);
        assert!(!e.program_running());
        assert_eq!(e.counters.protective_stops, 1);
        assert!(e.take_events().iter().any(|m| m.contains("protective stop: joint 2")), "named");
        // A new program is not started in a protective stop.
        crate::ports::send_script(&e.script.address.to_string(), &p.script(), t).unwrap();
        until(&mut e, [0.0; 6], |e| e.counters.refused_scripts == 1);
        assert!(!e.program_running());
    }

    #[test]
    fn a_force_above_the_limit_is_a_protective_stop() {
        let mut e = Emulated::start(&local(), [5, 11, 0, 0], true, 500.0, limits(), Faults::default()).unwrap();
        e.sense(0.0, &[0.0; 6], &[0.0; 6], [0.0; 6], [0.0, 0.0, -99.0, 0.0, 0.0, 0.0]);
        e.cycle(0.0);
        assert_eq!(e.counters.protective_stops, 0);
        e.sense(0.002, &[0.0; 6], &[0.0; 6], [0.0; 6], [60.0, 0.0, -90.0, 0.0, 0.0, 0.0]);
        e.cycle(0.002);
        assert_eq!(e.counters.protective_stops, 1, "|F| = 108 N > 100 N");
    }
}
