//! `cabwipe component sim`: the sim plant as a process — the robot and the sensor's physics of a
//! graph with no hardware. In real time it samples on an absolute schedule of the wall clock, as
//! a real sensor does; with `--lockstep` it advances one control period per answered sample, as
//! fast as the graph computes, and reproduces `cabwipe sim` on any load (see `cabwipe_node::skips`).

pub mod baxter;
pub mod dynamixel;
pub mod netft;
pub mod netft_box;
pub mod ros1_wrench;
pub mod ros2;
pub mod ros2_wrench;
pub mod topic_arm;
pub mod ur;

use anyhow::{bail, Result};
use cabwipe_actuator_bridge::ActuatorParams;
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_kinematics::tool::ToolParams;
use cabwipe_kinematics::Chain;
use cabwipe_node::kit::{serve, ComponentArgs, Ctx};
use cabwipe_node::transport::{In, Out, Ports};
use cabwipe_runtime::Wake;
use cabwipe_runtime::{monotonic_ns, Graph, RuntimeError};
use cabwipe_sensor::SensorParams;
use cabwipe_sim::Plant;
use cabwipe_sim::SimParams;
use dynamixel::DxlHost;
use netft::NetFtHost;
use std::cell::RefCell;
use std::collections::BTreeSet;
use std::time::Duration;
use topic_arm::ArmHost;
use ur::UrHost;

/// The plant's outputs, and what one sample publishes.
struct Outputs {
    /// The chain's joints.
    dof: usize,
    /// The Net F/T emulator, when the sensor reads an emulated box.
    netft: RefCell<Option<NetFtHost>>,
    /// The Dynamixel bus emulator, when the bridge drives an emulated bus: the joints then
    /// follow its servos, not the bridge's commands over the graph.
    dxl: RefCell<Option<DxlHost>>,
    /// The emulated UR controller, when the bridge or the sensor talks to one: the joints
    /// follow its program when the bridge drives it.
    ur: RefCell<Option<UrHost>>,
    /// The emulated arm on a topic graph (a Baxter, a ros2_control arm), when the bridge drives
    /// one: the joints follow its controller.
    arm: RefCell<Option<ArmHost>>,
    /// The emulated ROS 1 wrench topic, when the sensor reads one.
    wrench_topic: RefCell<Option<ros1_wrench::WrenchHost>>,
    /// The emulated ROS 2 force_torque_sensor_broadcaster, when the sensor reads one.
    broadcaster: RefCell<Option<ros2_wrench::WrenchHost>>,
    js: Out<JointState>,
    wrench: Out<RawWrench>,
    truth: Out<SimTruth>,
}

impl Outputs {
    /// Publishes the plant's current sample; returns its number (answers are matched against it).
    fn publish(&self, plant: &mut Plant, missed: u64) -> Result<u64> {
        if let Some(d) = self.dxl.borrow_mut().as_mut() {
            d.on_sample(plant);
        }
        let mut js = plant.joint_state();
        if let Some(b) = self.arm.borrow_mut().as_mut() {
            // Its joint states go out before the graph's tick that the bridge reads them at.
            b.on_sample(plant, &js);
        }
        let w = plant.true_wrench();
        js.header = Header {
            seq: w.header.seq,
            source_seq: w.header.seq,
            source_stamp_ns: w.header.source_stamp_ns,
            ..Default::default()
        };
        let t = plant.truth();
        let mut truth = SimTruth {
            header: js.header,
            normal_force: t.normal_force,
            surface_normal: t.surface_normal.into(),
            tool_axis: t.tool_axis.into(),
            limit_hits: t.limit_hits,
            max_velocity_ratio: t.max_velocity_ratio,
            missed_cycles: missed,
            ..Default::default()
        };
        if let Some(h) = self.netft.borrow_mut().as_mut() {
            h.on_sample(&w.wrench, w.header.source_stamp_ns as f64 * 1e-9);
        }
        if let Some(h) = self.wrench_topic.borrow_mut().as_mut() {
            h.on_sample(&w.wrench, w.header.source_stamp_ns);
        }
        if let Some(h) = self.broadcaster.borrow_mut().as_mut() {
            h.on_sample(&w.wrench, w.header.source_stamp_ns);
        }
        if let Some(u) = self.ur.borrow_mut().as_mut() {
            // Its RTDE samples go out before the graph's tick that the bridge reads them at.
            u.on_sample(plant, &w.wrench);
        }
        let pts = plant.contact_points();
        truth.contact_count = pts.len().min(MAX_CONTACT_POINTS) as u32;
        for (dst, p) in truth.contact_points.iter_mut().zip(pts.iter()) {
            *dst = [p.x, p.y, p.z];
        }
        self.js.send(js)?;
        self.wrench.send(w)?;
        self.truth.send(truth)?;
        Ok(w.header.seq)
    }
}

/// Whether a command answers the sample `sample` (a watchdog stop is applied, but answers nothing).
fn answers(c: &JointVelocityCommand, sample: u64) -> bool {
    c.limited & COMMAND_WATCHDOG_STOP == 0 && c.header.source_seq >= sample
}

/// What the plant needs of the configuration: the arm, its tool, the surface and the plant's
/// settings, and the sections of the devices it emulates.
pub struct PlantConfig<'a> {
    pub chain: &'a Chain,
    pub tool: &'a ToolParams,
    /// `[sim]`.
    pub sim: &'a SimParams,
    /// The joints at the start.
    pub q0: &'a [f64],
    /// `[sensor]` (an emulated Net F/T box or UR wrist sensor measures with its bias and noise).
    pub sensor: &'a SensorParams,
    /// `[actuator_bridge]` (an emulated Dynamixel bus or UR controller).
    pub bridge: &'a ActuatorParams,
    pub rate_hz: f64,
    /// The seed of the plant's randomness (the run's, or `--seed`).
    pub seed: u64,
    /// The plant serves a UR controller: `Some(true)` when the bridge drives it, `Some(false)`
    /// when only the sensor reads it.
    pub ur: Option<bool>,
}

pub fn run(k: &mut Ctx, c: &PlantConfig) -> Result<()> {
    let (graph, ports, a) = (k.ports.graph, &k.ports, k.args);
    if a.generation > 0 {
        bail!("the sim plant is the robot: it cannot be restarted in the middle of a run");
    }
    let cmd_in = In::<JointVelocityCommand>::open(ports, SIM_JOINT_COMMAND)?;
    let seed = c.seed;
    let ur = match c.ur {
        Some(drives) => Some(UrHost::start(c, graph, drives, a.lockstep)?),
        None => None,
    };
    let arm = match baxter::start(c, Some(graph), a.lockstep)? {
        Some(b) => Some(b),
        None => ros2::start(c, a.lockstep)?,
    };
    let wrench_topic = ros1_wrench::WrenchHost::start(c, graph, arm.as_ref().and_then(ArmHost::ros_master))?;
    let out = Outputs {
        dof: c.chain.dof(),
        netft: RefCell::new(NetFtHost::start(c.sensor, c.rate_hz, seed, a.lockstep)?),
        dxl: RefCell::new(DxlHost::start(c.bridge, c.chain.dof(), graph, a.lockstep)?),
        ur: RefCell::new(ur),
        arm: RefCell::new(arm),
        wrench_topic: RefCell::new(wrench_topic),
        broadcaster: RefCell::new(ros2_wrench::WrenchHost::start(c)?),
        js: Out::open(ports, SIM_JOINT_STATE)?,
        wrench: Out::open(ports, SIM_TRUE_WRENCH)?,
        truth: Out::open(ports, SIM_TRUTH)?,
    };
    let mut plant = Plant::new(c.chain.clone(), c.tool, c.sim, c.q0).map_err(anyhow::Error::msg)?.seeded(seed);
    if out.arm.borrow().is_some() {
        ArmHost::take_over(&mut plant);
    }
    let period_ns = (1e9 / c.rate_hz).round() as u64;
    // Sample 0 at t = one period (then the lockstep loop and the real-time loop agree).
    plant.advance_to(period_ns);
    let result = if a.lockstep {
        lockstep(graph, ports, a, &cmd_in, &out, &mut plant, period_ns)
    } else {
        realtime(graph, &cmd_in, &out, &mut plant, period_ns)
    };
    if let Some(h) = out.dxl.take() {
        let slowest = h.watchdog_stop_after_s();
        k.stats.device_counters().set(dynamixel::counters(&h.finish(), slowest));
    }
    if let Some(h) = out.netft.take() {
        k.stats.device_counters().set(netft::counters(&h.finish()));
    }
    if let Some(mut h) = out.ur.take() {
        h.wind_down(&mut plant, period_ns);
        k.stats.device_counters().set(h.finish());
    }
    if let Some(h) = out.wrench_topic.take() {
        h.finish();
    }
    if let Some(mut h) = out.arm.take() {
        h.wind_down(&mut plant, period_ns);
        let counters = h.finish();
        // One account per process: an emulated Net F/T box beside it keeps its own.
        if !c.sensor.netft.as_ref().is_some_and(|n| n.emulate) {
            k.stats.device_counters().set(counters);
        }
    }
    result
}

impl Outputs {
    /// A command over the graph moves the joints — unless they follow an emulated bus (the
    /// command then only says that the sample was answered).
    fn apply(&self, plant: &mut Plant, c: &JointVelocityCommand) {
        let follows = self.dxl.borrow().is_some()
            || self.ur.borrow().as_ref().is_some_and(UrHost::drives)
            || self.arm.borrow().is_some();
        if !follows {
            plant.set_command(&c.velocity[..(c.count as usize).min(self.dof)]);
        }
    }

    /// The emulated bus's line, to wake on (a descriptor the wait set can sleep on).
    fn bus_wake(&self) -> Result<Option<cabwipe_runtime::FdWake>> {
        Ok(match self.dxl.borrow().as_ref() {
            Some(d) => Some(cabwipe_runtime::FdWake::of(d.pty())?),
            None => None,
        })
    }

    /// The emulated UR controller's word that inputs arrived (real time).
    fn ur_wake(&self) -> Result<Option<cabwipe_runtime::FdWake>> {
        Ok(match self.ur.borrow().as_ref().filter(|u| u.drives()) {
            Some(u) => Some(cabwipe_runtime::FdWake::of(u.input_wake())?),
            None => None,
        })
    }

    /// Lockstep: a notice of the UR bridge — its command reached the controller's registers,
    /// whose cycle then runs (the command acts over the next period).
    fn settle_ur(&self, plant: &mut Plant, c: &JointVelocityCommand) {
        if let Some(u) = self.ur.borrow_mut().as_mut().filter(|u| u.drives()) {
            u.settle(c.header.seq as i32);
            u.on_inputs(plant);
        }
    }

    /// The emulated arm's word that a command arrived (real time).
    fn arm_wake(&self) -> Result<Option<cabwipe_runtime::FdWake>> {
        Ok(match self.arm.borrow().as_ref() {
            Some(b) => Some(cabwipe_runtime::FdWake::of(b.command_wake())?),
            None => None,
        })
    }

    /// Lockstep: a notice of the bridge of an emulated arm — its `seq`-th command is on its
    /// way; the controller's cycle runs once it has arrived.
    fn settle_arm(&self, plant: &mut Plant, c: &JointVelocityCommand) {
        if let Some(b) = self.arm.borrow_mut().as_mut() {
            b.settle(plant, c.header.seq);
        }
    }

    /// Real time: a command arrived at the emulated arm; its controller's cycle runs now.
    fn serve_arm(&self, plant: &mut Plant) {
        if let Some(b) = self.arm.borrow_mut().as_mut() {
            b.on_inputs(plant);
        }
    }

    /// Real time: inputs arrived at the emulated UR controller; its cycle runs now.
    fn serve_ur(&self, plant: &mut Plant) {
        if let Some(u) = self.ur.borrow_mut().as_mut() {
            u.on_inputs(plant);
        }
    }

    /// Bytes on the emulated bus: answered with the plant as it is now.
    fn serve_bus(&self, plant: &mut Plant) -> Result<()> {
        match self.dxl.borrow_mut().as_mut() {
            Some(d) => d.serve(plant),
            None => Ok(()),
        }
    }
}

/// One period per answered or skipped sample. No wall clock anywhere: the first sample waits
/// until every peer has opened its ports; a sample then waits for its command, or for a stage's
/// word that it will get none ([`SKIP_NO_OUTPUT`], as `cabwipe sim` goes on with the old
/// command), or for a component's [`SKIP_READY`] that comes after the first sample — restarted,
/// swapped in, or a user component the plant did not wait for (the sample it may have missed is
/// counted as a missed cycle).
fn lockstep(
    graph: &Graph,
    ports: &Ports,
    a: &ComponentArgs,
    cmd_in: &In<JointVelocityCommand>,
    out: &Outputs,
    plant: &mut Plant,
    period_ns: u64,
) -> Result<()> {
    let skip_in = In::<SampleSkipped>::open(ports, LOCKSTEP_SKIP)?;
    let mut waiting: BTreeSet<String> = a.lockstep_peers.iter().filter(|p| !p.is_empty()).cloned().collect();
    let mut k: u64 = 1;
    let mut missed: u64 = 0;
    // Misses count from the first answered sample on (before it, the graph is starting up).
    let mut warm = false;
    let mut sample: Option<u64> = None;
    if waiting.is_empty() {
        sample = Some(out.publish(plant, 0)?);
    }
    let bus = out.bus_wake()?;
    let mut inputs = vec![(cmd_in.wakeup(), None), (skip_in.wakeup(), None)];
    inputs.extend(bus.as_ref().map(|b| (cabwipe_runtime::Wakeup::Fd(b), None)));
    serve(graph, &inputs, None, |w| {
        let mut advance = false;
        match w {
            Wake::Data(2) => out.serve_bus(plant)?,
            Wake::Data(0) => {
                cmd_in.drain(|c| {
                    out.apply(plant, &c);
                    out.settle_ur(plant, &c);
                    out.settle_arm(plant, &c);
                    let got = sample.is_some_and(|s| answers(&c, s));
                    warm |= got;
                    advance |= got;
                })?;
            }
            Wake::Data(1) => {
                skip_in.drain(|s| match s.reason {
                    SKIP_READY => {
                        // Ready after the first sample: a restarted, swapped-in, or late user
                        // component, which may have missed the outstanding sample.
                        let peer = waiting.remove(&field_text(&s.component));
                        if sample.is_some() && !peer {
                            missed += warm as u64;
                            advance = true;
                        }
                    }
                    _ => advance |= sample.is_some_and(|k| s.header.source_seq >= k),
                })?;
                if sample.is_none() && waiting.is_empty() {
                    sample = Some(out.publish(plant, 0)?);
                }
            }
            _ => {}
        }
        if advance {
            k += 1;
            plant.advance_to(k * period_ns);
            sample = Some(out.publish(plant, missed)?);
        }
        Ok(true)
    })
}

/// Samples on an absolute schedule of the wall clock, as a real sensor samples: the wait set
/// sleeps until the next sample is due (a timerfd) or a command arrives. `k - 1` periods is the
/// time of the sample published last (sample 0 is at one period, as in lockstep), so the next
/// tick publishes sample 1 at two periods. A sample slot that passed while the machine was busy
/// is skipped and counts as a missed cycle.
fn realtime(
    graph: &Graph,
    cmd_in: &In<JointVelocityCommand>,
    out: &Outputs,
    plant: &mut Plant,
    period_ns: u64,
) -> Result<()> {
    let mut sample = out.publish(plant, 0)?;
    let (mut k, mut missed, mut answered, mut warm) = (2u64, 0u64, false, false);
    let mut tick_wall = monotonic_ns();
    let ws = graph.waitset()?;
    let attach = |e| RuntimeError::wait_set("attach the sample timer", e);
    let cmd_guard = cabwipe_runtime::attach(&ws, &cmd_in.wakeup(), None)?;
    let timer = cabwipe_runtime::PeriodicTimer::new(monotonic_ns() + period_ns, Duration::from_nanos(period_ns))?;
    let timer_guard = ws.attach_notification(&timer).map_err(attach)?;
    let bus = out.bus_wake()?;
    let bus_guard = match &bus {
        Some(b) => Some(cabwipe_runtime::attach(&ws, &cabwipe_runtime::Wakeup::Fd(b), None)?),
        None => None,
    };
    let ur = out.ur_wake()?;
    let ur_guard = match &ur {
        Some(u) => Some(cabwipe_runtime::attach(&ws, &cabwipe_runtime::Wakeup::Fd(u), None)?),
        None => None,
    };
    let arm = out.arm_wake()?;
    let arm_guard = match &arm {
        Some(b) => Some(cabwipe_runtime::attach(&ws, &cabwipe_runtime::Wakeup::Fd(b), None)?),
        None => None,
    };
    let mut failure: Option<anyhow::Error> = None;
    // Integrates up to now (within the period that began at `tick_wall`) with the set-points so far.
    let catch_up = |plant: &mut Plant, k: u64, tick_wall: u64| {
        let elapsed = monotonic_ns().saturating_sub(tick_wall).min(period_ns - 1);
        plant.advance_to((k - 1) * period_ns + elapsed);
    };
    let on_command =
        |plant: &mut Plant, answered: &mut bool, warm: &mut bool, k: u64, sample: u64, tick_wall: u64| -> Result<()> {
            // Up to now with the old set-points, then switch.
            catch_up(plant, k, tick_wall);
            cmd_in.drain(|c| {
                out.apply(plant, &c);
                if answers(&c, sample) {
                    *answered = true;
                    *warm = true;
                }
            })?;
            Ok(())
        };
    cabwipe_runtime::run_waitset(&ws, |id| {
        let mut step = || -> Result<()> {
            if bus_guard.as_ref().is_some_and(|g| id.has_event_from(g)) {
                // Up to now, then answer with the arm where it is.
                catch_up(plant, k, tick_wall);
                out.serve_bus(plant)?;
            }
            if ur_guard.as_ref().is_some_and(|g| id.has_event_from(g)) {
                // Up to now with the old velocities, then the controller's cycle with the new.
                catch_up(plant, k, tick_wall);
                out.serve_ur(plant);
            }
            if arm_guard.as_ref().is_some_and(|g| id.has_event_from(g)) {
                // Up to now with the old velocities, then the controller's cycle with the new command.
                catch_up(plant, k, tick_wall);
                out.serve_arm(plant);
            }
            if id.has_event_from(&cmd_guard) {
                on_command(plant, &mut answered, &mut warm, k, sample, tick_wall)?;
            }
            if id.has_event_from(&timer_guard) {
                let expired = timer.expirations();
                if expired == 0 {
                    return Ok(());
                }
                // A command already waiting counts for the period that is ending.
                on_command(plant, &mut answered, &mut warm, k, sample, tick_wall)?;
                if warm {
                    missed += (!answered) as u64 + (expired - 1);
                }
                answered = false;
                tick_wall = monotonic_ns();
                k += expired;
                plant.advance_to((k - 1) * period_ns);
                sample = out.publish(plant, missed)?;
            }
            Ok(())
        };
        cabwipe_runtime::keep_going(step(), &mut failure)
    })?;
    match failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
