//! The actuator bridge's `ur_rtde` backend: a Universal Robots arm (CB3 or e-Series) driven
//! with `speedj`.
//!
//! At start (any failure is one `error:` line and exit 2, before anything moves): connect to
//! RTDE (protocol version 2), check the controller's version (3.x CB3 at ≤ 125 Hz, 5.x e-Series
//! at ≤ 500 Hz) and, on an e-Series, that the dashboard says it is in remote control; set up the
//! outputs (timestamp, actual_q, actual_qd, robot_mode, safety_mode, runtime_state) at the
//! control rate and the inputs (input_double_register_0..5: joint velocities,
//! input_int_register_0: the command counter); start; check from the first sample that the arm
//! is powered, running and in a normal safety mode; then send cabwipe's URScript program
//! ([`cabwipe_ur_rtde::program`]) to the secondary interface. Each tick: the newest sample —
//! the joints stamped when received — and the controller's state: a protective or emergency
//! stop, or the program no longer running, ends the run with it named; the bridge never starts
//! motion again after a stop. No sample for `stall_ms`, or the connection lost, ends the run
//! too. Each command: the velocities and the next counter value, in one data package. On every
//! exit: zero velocity, then `stopj` as a script (the program replaced, the arm decelerated);
//! should the bridge die instead, the program's own watchdog stops the arm when the counter
//! stops advancing.

use crate::Robot;
use anyhow::{anyhow, bail, Result};
use cabwipe_actuator_bridge::ur::max_rate_hz;
use cabwipe_actuator_bridge::UrParams;
use cabwipe_interfaces::{JointState, JointVelocityCommand, DEVICE_COUNTERS, MAX_JOINTS};
use cabwipe_node::transport::Out;
use cabwipe_runtime::{monotonic_ns, Graph};
use cabwipe_ur_rtde::client::{Client, ClientError};
use cabwipe_ur_rtde::codec::Value;
use cabwipe_ur_rtde::ports::{send_script, Dashboard};
use cabwipe_ur_rtde::program::Program;
use cabwipe_ur_rtde::robot::Addresses;
use cabwipe_ur_rtde::state;
use std::time::{Duration, Instant};

const OUTPUTS: [&str; 6] = ["timestamp", "actual_q", "actual_qd", "robot_mode", "safety_mode", "runtime_state"];

/// What one RTDE sample says.
#[derive(Debug, Clone, Copy)]
struct Sample {
    timestamp: f64,
    q: [f64; 6],
    qd: [f64; 6],
    robot_mode: i32,
    safety_mode: i32,
    runtime_state: u32,
}

impl Sample {
    fn of(v: &[Value]) -> Result<Sample> {
        match v {
            [Value::Double(t), Value::Vector6d(q), Value::Vector6d(qd), Value::Int32(rm), Value::Int32(sm), Value::Uint32(rs)] => {
                Ok(Sample { timestamp: *t, q: *q, qd: *qd, robot_mode: *rm, safety_mode: *sm, runtime_state: *rs })
            }
            other => bail!("the controller's sample does not match the output recipe: {other:?}"),
        }
    }
}

/// The controller's ports: the emulator's (from the plant) or the manifest's host.
fn addresses(p: &UrParams, graph: Option<&Graph>) -> Result<Addresses> {
    match graph.filter(|_| p.emulate) {
        Some(g) => cabwipe_node::rendezvous::wait_for_text(
            g,
            cabwipe_node::rendezvous::UR_CONTROLLER,
            "UR controller",
            Addresses::from_text,
        ),
        None => Ok(Addresses::standard(&p.address)),
    }
}

/// A connection error in words a user can act on.
fn connect_error(at: &str, e: ClientError) -> anyhow::Error {
    match e {
        ClientError::Connect { .. } => anyhow!(
            "{e}: is the controller on, at this address, and reachable (docs/hardware.md: \"Connecting a Universal Robots arm\")?"
        ),
        ClientError::Field { name, why } if why == "IN_USE" => anyhow!(
            "RTDE input `{name}` is written by another client of {at} (an external-control URCap, or another \
             cabwipe?): stop it first"
        ),
        e => anyhow!("{at}: {e}"),
    }
}

/// Connects, checks the version (and the remote control of an e-Series), sets up the recipes
/// and starts the stream; the first sample, if `wait_first` (a lockstep plant sends none before
/// the graph is ready: its state is checked at the first tick instead).
fn open(
    p: &UrParams,
    at: &Addresses,
    rate_hz: f64,
    inputs: bool,
    wait_first: bool,
) -> Result<(Client, Option<Sample>)> {
    let timeout = Duration::from_secs_f64(p.timeout_s);
    let mut c = Client::connect(&at.rtde, timeout).map_err(|e| connect_error(&at.rtde, e))?;
    let v = c.version;
    if !matches!(v[0], 3 | 5) {
        bail!(
            "the controller at {} runs software {}.{}.{}: cabwipe drives CB3 (3.x) and e-Series (5.x) arms",
            at.rtde,
            v[0],
            v[1],
            v[2]
        );
    }
    if rate_hz > max_rate_hz(v[0]) {
        bail!(
            "run.rate_hz {rate_hz} is above what this controller streams ({} Hz, software {}.{})",
            max_rate_hz(v[0]),
            v[0],
            v[1]
        );
    }
    if v[0] >= 5 {
        let mut d = Dashboard::connect(&at.dashboard, timeout)
            .map_err(|e| anyhow!("cannot reach the dashboard server at {}: {e}", at.dashboard))?;
        let remote =
            d.ask("is in remote control").map_err(|e| anyhow!("the dashboard server at {}: {e}", at.dashboard))?;
        if remote.trim() != "true" {
            bail!("the robot is in local control (the dashboard says `{remote}`): switch it to Remote Control on the teach pendant");
        }
    }
    c.setup_outputs(rate_hz, &OUTPUTS).map_err(|e| connect_error(&at.rtde, e))?;
    if inputs {
        let names: Vec<String> =
            (0..6).map(|i| format!("input_double_register_{i}")).chain(["input_int_register_0".into()]).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        c.setup_inputs(&names).map_err(|e| connect_error(&at.rtde, e))?;
    }
    c.start().map_err(|e| connect_error(&at.rtde, e))?;
    if !wait_first {
        return Ok((c, None));
    }
    let first = c
        .sample(Instant::now() + timeout)
        .map_err(|e| connect_error(&at.rtde, e))?
        .ok_or_else(|| anyhow!("the controller at {} sent no sample in {} s", at.rtde, p.timeout_s))?;
    let s = Sample::of(&first)?;
    if s.robot_mode != state::ROBOT_MODE_RUNNING {
        bail!(
            "the robot is in mode `{}`: power it on and release the brakes (teach pendant, or the dashboard's \
             `power on` / `brake release`)",
            state::robot_mode(s.robot_mode)
        );
    }
    if !state::may_move(s.safety_mode) {
        bail!(
            "the robot is in a {}: inspect the cause and clear it on the teach pendant",
            state::safety_mode(s.safety_mode)
        );
    }
    Ok((c, Some(s)))
}

/// Before a launch on a real robot: the controller answers, the version, the remote control,
/// the recipes (no input is written, nothing moves) and the robot's state.
pub fn preflight(p: &UrParams, rate_hz: f64) -> Result<()> {
    let at = addresses(p, None)?;
    let (mut c, _) = open(p, &at, rate_hz, false, true)?;
    let _ = c.pause();
    Ok(())
}

pub struct UrArm {
    client: Client,
    script: String,
    n: usize,
    accel: f64,
    timeout: Duration,
    stall: Duration,
    period_s: f64,
    lockstep: bool,
    counter: i32,
    notice: Out<JointVelocityCommand>,
    last: Sample,
    last_at: Instant,
    opened_at: Instant,
    program_seen: bool,
    samples: u64,
    commands: u64,
    stale_ticks: u64,
}

impl UrArm {
    pub fn open(
        p: &UrParams,
        dof: usize,
        rate: f64,
        graph: &Graph,
        notice: Out<JointVelocityCommand>,
    ) -> Result<UrArm> {
        let at = addresses(p, Some(graph))?;
        let (client, first) = open(p, &at, rate, true, !(p.emulate && graph.lossless()))?;
        let mut arm = UrArm {
            client,
            script: at.script.clone(),
            n: dof.min(6),
            accel: p.accel,
            timeout: Duration::from_secs_f64(p.timeout_s),
            stall: Duration::from_secs_f64(p.stall_ms * 1e-3),
            period_s: 1.0 / rate,
            lockstep: graph.lossless(),
            counter: 0,
            notice,
            samples: first.is_some() as u64,
            last: first.unwrap_or(Sample {
                timestamp: f64::NEG_INFINITY,
                q: [0.0; 6],
                qd: [0.0; 6],
                robot_mode: state::ROBOT_MODE_RUNNING,
                safety_mode: state::SAFETY_NORMAL,
                runtime_state: 1,
            }),
            last_at: Instant::now(),
            opened_at: Instant::now(),
            program_seen: false,
            commands: 0,
            stale_ticks: 0,
        };
        // Zero velocity in the registers before the program reads them.
        arm.write(&[0.0; 6])?;
        let program = Program { accel: p.accel, watchdog_s: p.watchdog_ms * 1e-3, period_s: 1.0 / rate };
        send_script(&at.script, &program.script(), arm.timeout)
            .map_err(|e| anyhow!("cannot send the program to the secondary interface at {}: {e}", at.script))?;
        Ok(arm)
    }

    fn write(&mut self, qd: &[f64]) -> Result<()> {
        self.counter = self.counter.wrapping_add(1);
        let mut v: Vec<Value> = (0..6).map(|i| Value::Double(if i < self.n { qd[i] } else { 0.0 })).collect();
        v.push(Value::Int32(self.counter));
        self.client.write(&v).map_err(|e| anyhow!("the RTDE connection to the robot was lost: {e}"))?;
        self.commands += 1;
        Ok(())
    }

    /// The controller's state in the sample: a stop or a program that ended is the end of the run.
    fn check(&mut self, s: &Sample) -> Result<()> {
        if !state::may_move(s.safety_mode) {
            bail!(
                "the robot is in a {} (safety_mode {}): the run ends; inspect the cause and clear it on the teach \
                 pendant — cabwipe does not restart motion by itself",
                state::safety_mode(s.safety_mode),
                s.safety_mode
            );
        }
        if s.robot_mode != state::ROBOT_MODE_RUNNING {
            bail!("the robot left running mode: it is `{}`", state::robot_mode(s.robot_mode));
        }
        let playing = s.runtime_state == state::RUNTIME_PLAYING;
        if playing {
            self.program_seen = true;
        } else if self.program_seen {
            bail!(
                "cabwipe's program stopped on the controller (runtime_state `{}`): stopped from the pendant or \
                 the dashboard, or by its watchdog",
                state::runtime_state(s.runtime_state)
            );
        } else if self.opened_at.elapsed() > self.timeout.max(Duration::from_secs(2)) {
            bail!("the controller did not start cabwipe's program (is the robot in Remote Control?)");
        }
        Ok(())
    }

    /// The sample for the tick at `t_s` (lockstep: the one of that time, which the plant sent
    /// before the tick), else the newest that has arrived.
    fn newest(&mut self, t_s: f64) -> Result<()> {
        let lost = |e: ClientError| anyhow!("the RTDE connection to the robot was lost: {e}");
        let mut got = false;
        for v in self.client.drain().map_err(lost)? {
            self.last = Sample::of(&v)?;
            got = true;
            self.samples += 1;
        }
        if self.lockstep {
            let deadline = Instant::now() + self.stall;
            while self.last.timestamp < t_s - 0.5 * self.period_s {
                match self.client.sample(deadline).map_err(lost)? {
                    Some(v) => {
                        self.last = Sample::of(&v)?;
                        self.samples += 1;
                        got = true;
                    }
                    None => break,
                }
            }
            got &= self.last.timestamp >= t_s - 0.5 * self.period_s;
        }
        if got {
            self.last_at = Instant::now();
        } else {
            self.stale_ticks += 1;
            if self.last_at.elapsed() > self.stall {
                bail!(
                    "the controller's RTDE stream stalled: no sample for {:.0} ms (stall_ms = {:.0})",
                    self.last_at.elapsed().as_secs_f64() * 1e3,
                    self.stall.as_secs_f64() * 1e3
                );
            }
        }
        Ok(())
    }
}

impl Robot for UrArm {
    fn read(&mut self, tick: &JointState) -> Result<JointState> {
        self.newest(tick.header.source_stamp_ns as f64 * 1e-9)?;
        let s = self.last;
        self.check(&s)?;
        let mut js = JointState {
            header: tick.header,
            stamp_ns: monotonic_ns(),
            count: self.n.min(MAX_JOINTS) as u32,
            ..Default::default()
        };
        js.position[..self.n].copy_from_slice(&s.q[..self.n]);
        js.velocity[..self.n].copy_from_slice(&s.qd[..self.n]);
        Ok(js)
    }

    fn send(&mut self, c: &JointVelocityCommand) -> Result<()> {
        let n = self.n;
        self.write(&c.velocity[..n])?;
        // The counter is the notice's number: in lockstep the plant waits for it to arrive.
        let mut notice = *c;
        notice.header.seq = self.counter as u64;
        self.notice.send(notice)
    }

    fn stop(&mut self, zero: &JointVelocityCommand) -> Result<()> {
        self.send(zero)
    }

    /// On any exit: `stopj` replaces the program (after the zero-velocity stop).
    fn close(&mut self) {
        if let Err(e) = send_script(&self.script, &format!("stopj({})\n", self.accel), self.timeout) {
            eprintln!("actuator_bridge: stopj on exit ({}): {e}; the program's watchdog stops the arm", self.script);
        }
        let _ = self.client.pause();
    }

    fn counters(&self) -> Option<[u64; DEVICE_COUNTERS]> {
        let mut c = [0; DEVICE_COUNTERS];
        c[..3].copy_from_slice(&[self.samples, self.commands, self.stale_ticks]);
        Some(c)
    }
}
