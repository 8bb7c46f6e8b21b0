//! The calibration run: the manifest's sensor, actuator bridge and (when the graph has one) sim
//! plant started as in a launch — their real processes, so every backend and its emulator is
//! driven unchanged — and the arm moved through the planned stops by velocity commands to the
//! bridge (a proportional move in joint space under a speed cap, one command per joint state, as
//! the IK solver sends them), the wrench averaged at each sampled pose once the arm has settled.

use crate::ident::Sample;
use crate::poses::Plan;
use anyhow::{bail, Context, Result};
use cabwipe_config::manifest::{Manifest, Restart};
use cabwipe_graph::topology::Component;
use cabwipe_interfaces::services::{JOINT_COMMAND, JOINT_STATE, RAW_WRENCH};
use cabwipe_interfaces::{Header, JointState, JointVelocityCommand, RawWrench};
use cabwipe_launcher::process::{signal, spawn, Planned, SpawnOptions};
use cabwipe_runtime::{Graph, Input, Output};
use std::time::{Duration, Instant};

/// How the arm is moved and sampled.
#[derive(Debug, Clone, Copy)]
pub struct MoveParams {
    /// Joint speed cap (rad/s; also at most half of each joint's URDF limit).
    pub speed: f64,
    /// Proportional gain of the joint-space move (1/s).
    pub gain: f64,
    /// A pose is reached when every joint is within this (rad).
    pub tolerance: f64,
    /// Time held still before sampling (s): the servo and the sponge settle.
    pub settle_s: f64,
    /// Wrench samples averaged per pose.
    pub samples: usize,
}

impl Default for MoveParams {
    fn default() -> Self {
        MoveParams { speed: 0.3, gain: 4.0, tolerance: 0.002, settle_s: 0.5, samples: 100 }
    }
}

/// What was measured at one sampled pose.
#[derive(Debug, Clone)]
pub struct PoseMeasured {
    pub pose: usize,
    /// Mean joint positions while sampling.
    pub q: Vec<f64>,
    pub sample: Sample,
}

type Running = cabwipe_launcher::process::Started;

/// The graph's share that calibration needs: sim (if the manifest runs one), sensor, actuator
/// bridge — never restarted (a component that dies ends the calibration, the arm stopped by the
/// bridge's exit or its watchdog).
fn components(m: &Manifest) -> Result<Vec<Planned>> {
    if !m.raw.hosts.is_empty() {
        bail!("{}: calibration drives one host's arm: run it on a manifest without [hosts]", m.path.display());
    }
    let planned = cabwipe_config::plan::plan(m)?;
    let wanted = [Component::Sim, Component::Sensor, Component::ActuatorBridge];
    Ok(planned
        .into_iter()
        .filter(|p| wanted.iter().any(|c| p.is(*c)))
        .map(|p| Planned { restart: Restart::Never, max_restarts: 0, ..p })
        .collect())
}

/// Moves through `plan`'s stops and samples the wrench at each pose. `progress(done, total)` is
/// called at each stop.
pub fn measure(
    m: &Manifest,
    plan: &Plan,
    mv: &MoveParams,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<PoseMeasured>> {
    let graph = Graph::unique();
    let _release = cabwipe_runtime::ReleaseOnDrop(graph.clone());
    let node = graph.node("calibrate")?;
    let commands = Output::<JointVelocityCommand>::open(&node, &graph, JOINT_COMMAND)?;
    let joints = Input::<JointState>::open_polled(&node, &graph, JOINT_STATE)?;
    let wrenches = Input::<RawWrench>::open_polled(&node, &graph, RAW_WRENCH)?;
    let opts = SpawnOptions::alone(&m.path, &graph, m.raw.run.seed);
    let mut running = Vec::new();
    for p in components(m)? {
        let (child, last_error) = spawn(&p, &opts, 0, None)?;
        running.push(Running { name: p.name().to_string(), child, last_error });
    }
    let mut arm = Arm { m, commands, joints, wrenches, running, latest: None, seq: 0, mv: *mv, t0: Instant::now() };
    let result = arm.run(plan, &mut progress);
    // The arm held still, then each component stopped (the bridge's exit stops the arm too).
    let _ = arm.hold(Duration::from_millis(100));
    for r in &mut arm.running {
        signal(r.child.id(), libc::SIGTERM);
    }
    for r in &mut arm.running {
        let _ = r.child.wait();
    }
    result
}

struct Arm<'a> {
    m: &'a Manifest,
    commands: Output<JointVelocityCommand>,
    joints: Input<JointState>,
    wrenches: Input<RawWrench>,
    running: Vec<Running>,
    latest: Option<JointState>,
    seq: u64,
    mv: MoveParams,
    t0: Instant,
}

impl Arm<'_> {
    fn run(&mut self, plan: &Plan, progress: &mut dyn FnMut(usize, usize)) -> Result<Vec<PoseMeasured>> {
        self.wait_for_data()?;
        let mut out = Vec::new();
        for (i, stop) in plan.stops.iter().enumerate() {
            progress(i, plan.stops.len());
            self.move_to(&stop.q, i)?;
            if let Some(pose) = stop.pose {
                self.hold(Duration::from_secs_f64(self.mv.settle_s))?;
                out.push(self.sample(pose, &stop.q)?);
            }
        }
        progress(plan.stops.len(), plan.stops.len());
        Ok(out)
    }

    fn check_alive(&mut self) -> Result<()> {
        for r in &mut self.running {
            if let Some(why) = r.died() {
                bail!("{why}");
            }
        }
        Ok(())
    }

    /// The first joint state and wrench, within 20 s (a device's first connection included).
    fn wait_for_data(&mut self) -> Result<()> {
        let t0 = Instant::now();
        let mut wrench = false;
        let zero = vec![0.0; self.m.chain.dof()];
        while self.latest.is_none() || !wrench {
            self.check_alive()?;
            self.step(&|_| zero.clone())?;
            wrench |= self.wrenches.drain(|_| {})? > 0;
            if t0.elapsed() > Duration::from_secs(20) {
                bail!(
                    "no {} within 20 s of starting the sensor and the actuator bridge",
                    if self.latest.is_none() {
                        "joint state from the actuator bridge"
                    } else {
                        "wrench from the sensor"
                    }
                );
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    }

    /// Takes the new joint states and answers each with the command `law(q)` gives (one command
    /// per joint state, descending from it, as the IK solver's do).
    fn step(&mut self, law: &dyn Fn(&[f64]) -> Vec<f64>) -> Result<Vec<JointState>> {
        let mut states = Vec::new();
        self.joints.drain(|js| states.push(js))?;
        let n = self.m.chain.dof();
        for js in &states {
            let v = law(&js.position[..n]);
            let mut c = JointVelocityCommand {
                header: Header::descend(self.seq, 0, &js.header),
                joint_state_seq: js.header.seq,
                count: n as u32,
                ..Default::default()
            };
            c.velocity[..n].copy_from_slice(&v);
            self.commands.send(c)?;
            self.seq += 1;
            self.latest = Some(*js);
        }
        Ok(states)
    }

    /// The capped proportional move towards `goal`: the velocity for joint positions `q`, one
    /// scale for all joints (the arm moves along the straight joint-space path).
    fn law(&self, goal: &[f64]) -> impl Fn(&[f64]) -> Vec<f64> {
        let (goal, gain) = (goal.to_vec(), self.mv.gain);
        let caps: Vec<f64> = self.m.chain.limits().map(|l| self.mv.speed.min(0.5 * l.velocity)).collect();
        move |q: &[f64]| {
            let mut v: Vec<f64> = q.iter().zip(&goal).map(|(q, g)| gain * (g - q)).collect();
            let scale = v.iter().zip(&caps).map(|(v, c)| c / v.abs().max(1e-12)).fold(1.0f64, f64::min);
            v.iter_mut().for_each(|x| *x *= scale);
            v
        }
    }

    fn move_to(&mut self, goal: &[f64], stop: usize) -> Result<()> {
        let n = self.m.chain.dof();
        let off = |js: &JointState| js.position[..n].iter().zip(goal).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let far = off(&self.latest.expect("joint state taken"));
        let allowed = Duration::from_secs_f64(10.0 + 3.0 * far / self.mv.speed);
        let t0 = Instant::now();
        loop {
            self.check_alive()?;
            let law = self.law(goal);
            let states = self.step(&law)?;
            if states.last().is_some_and(|js| off(js) < self.mv.tolerance) {
                return Ok(());
            }
            if t0.elapsed() > allowed {
                let js = self.latest.expect("joint state taken");
                let (j, e) = (0..n)
                    .map(|i| (i, (js.position[i] - goal[i]).abs()))
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap_or((0, 0.0));
                bail!(
                    "the arm did not reach stop {stop} within {:.0} s: joint {} is {e:.4} rad from it",
                    allowed.as_secs_f64(),
                    self.m.chain.joint_names().nth(j).unwrap_or("?")
                );
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// Zero velocity for `d` (the bridge's watchdog sees commands all along).
    fn hold(&mut self, d: Duration) -> Result<()> {
        let t0 = Instant::now();
        let zero = vec![0.0; self.m.chain.dof()];
        while t0.elapsed() < d {
            self.check_alive()?;
            self.step(&|_| zero.clone())?;
            std::thread::sleep(Duration::from_micros(500));
        }
        Ok(())
    }

    /// The mean wrench and joint positions over `samples` wrench samples, holding still.
    fn sample(&mut self, pose: usize, goal: &[f64]) -> Result<PoseMeasured> {
        let n = self.m.chain.dof();
        let (mut sum_w, mut sum_q, mut count_w, mut count_q) = ([0.0; 6], vec![0.0; n], 0usize, 0usize);
        let _ = self.wrenches.drain(|_| {})?; // from the settled arm only
        let t0 = Instant::now();
        let law = self.law(goal);
        let allowed = Duration::from_secs_f64(10.0 + 3.0 * self.mv.samples as f64 / self.m.raw.run.rate_hz);
        while count_w < self.mv.samples {
            self.check_alive()?;
            for js in self.step(&law)? {
                sum_q.iter_mut().zip(&js.position[..n]).for_each(|(s, q)| *s += q);
                count_q += 1;
            }
            self.wrenches.drain(|w| {
                sum_w.iter_mut().zip(w.wrench).for_each(|(s, x)| *s += x);
                count_w += 1;
            })?;
            if t0.elapsed() > allowed {
                bail!("pose {pose}: {count_w} of {} wrench samples in {:.0} s", self.mv.samples, allowed.as_secs_f64());
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        let q: Vec<f64> = sum_q.iter().map(|s| s / count_q.max(1) as f64).collect();
        let t = self.m.chain.tip_pose(&q).context("joint positions do not match the chain")?;
        let r_gf = (t * self.m.raw.tool.n_t_f()).rotation;
        let wrench = sum_w.map(|s| s / count_w as f64);
        Ok(PoseMeasured { pose, q, sample: Sample { r_gf, wrench, t: self.t0.elapsed().as_secs_f64() } })
    }
}
