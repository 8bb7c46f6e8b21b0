//! `cabwipe component actuator_bridge`: the bridge's process, one loop for every robot backend.
//! Each robot cycle (a tick) the robot's joints are read and published; each command is checked
//! by the stage ([`ActuatorBridge`]) and sent to the robot; whatever ends the loop, the robot is
//! commanded to stop. What a tick is depends on the backend: the sim plant's sample
//! (`sim/joint_state`), or — a real bus with no plant (`pace = "device"`) — the bridge's own timer.

pub mod baxter;
pub mod dynamixel;
pub mod ros2;
pub mod topic;
pub mod ur;

use anyhow::Result;
use cabwipe_actuator_bridge::{ActuatorBridge, ActuatorParams};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_kinematics::Chain;
use cabwipe_node::kit::{drain_fresh, serve, Ctx};
use cabwipe_node::stats::InputTally;
use cabwipe_node::transport::{In, Out};
use cabwipe_runtime::Wake;
use cabwipe_runtime::{monotonic_ns, periods};
use dynamixel::Arm;

/// What the bridge drives.
pub trait Robot {
    /// The joints now, for the tick `tick` (its lineage is kept).
    fn read(&mut self, tick: &JointState) -> Result<JointState>;
    /// A checked command (or the stage's watchdog stop), to the robot.
    fn send(&mut self, c: &JointVelocityCommand) -> Result<()>;
    /// Zero velocity, whatever state the loop is in (a wall-clock stop, or the way out).
    fn stop(&mut self, zero: &JointVelocityCommand) -> Result<()>;
    /// The last word to the robot on the way out, after the stop (a real device's clean-up).
    fn close(&mut self) {}
    /// The device's counters for the stats, if it has any.
    fn counters(&self) -> Option<[u64; DEVICE_COUNTERS]> {
        None
    }
}

/// The sim plant over the graph: the tick is the plant's joint state, the command goes back on
/// `sim/joint_command`.
struct SimRobot {
    out: Out<JointVelocityCommand>,
}

impl Robot for SimRobot {
    fn read(&mut self, tick: &JointState) -> Result<JointState> {
        Ok(*tick)
    }
    fn send(&mut self, c: &JointVelocityCommand) -> Result<()> {
        self.out.send(*c)
    }
    fn stop(&mut self, zero: &JointVelocityCommand) -> Result<()> {
        self.out.send(*zero)
    }
}

/// `[actuator_bridge]` and the arm's chain drive the bridge of any backend.
pub fn run(k: &mut Ctx, ab: &ActuatorParams, chain: &Chain) -> Result<()> {
    let notice = Out::<JointVelocityCommand>::open(&k.ports, SIM_JOINT_COMMAND)?;
    let graph = k.ports.graph;
    if let Some(p) = ab.dynamixel.as_ref().filter(|_| ab.backend == "dynamixel") {
        let mut arm = Arm::open(p, chain, graph, notice, k.rate)?;
        return drive(k, ab, chain, &mut arm, p.pace == "device");
    }
    if let Some(p) = ab.ur_rtde.as_ref().filter(|_| ab.backend == "ur_rtde") {
        let mut arm = ur::UrArm::open(p, chain.dof(), k.rate, graph, notice)?;
        return drive(k, ab, chain, &mut arm, p.pace == "device");
    }
    if let Some(p) = ab.baxter.as_ref().filter(|_| ab.backend == "baxter") {
        let names = chain.joint_names().map(String::from).collect();
        let mut arm = baxter::BaxterArm::open(p, names, k.rate, graph, notice)?;
        return drive(k, ab, chain, &mut arm, p.pace == "device");
    }
    if let Some(p) = ab.ros2.as_ref().filter(|_| ab.backend == "ros2") {
        let names = chain.joint_names().map(String::from).collect();
        let mut arm = ros2::Ros2Arm::open(p, names, k.rate, graph, notice)?;
        return drive(k, ab, chain, &mut arm, p.pace == "device");
    }
    drive(k, ab, chain, &mut SimRobot { out: notice }, false)
}

fn drive(k: &mut Ctx, ab: &ActuatorParams, chain: &Chain, robot: &mut dyn Robot, self_paced: bool) -> Result<()> {
    let (rate, generation) = (k.rate, k.generation);
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    let robot_in = (!self_paced).then(|| In::<JointState>::open(ports, SIM_JOINT_STATE)).transpose()?;
    let cmd_in = In::<JointVelocityCommand>::open(ports, JOINT_COMMAND)?;
    let js_out = Out::<JointState>::open(ports, JOINT_STATE)?;
    let status_out = Out::<ActuatorStatus>::open(ports, ACTUATOR_STATUS)?;
    let mut b = ActuatorBridge::new(chain.limits().copied().collect(), ab, generation);
    let n = chain.dof();
    let mut robot_q = vec![0.0; n];
    let (mut seq, mut ticks) = (0u64, 0u64);
    // The stops this wrapper sends (deadline, exit) depend on the wall clock, not on the data.
    let zero = JointVelocityCommand {
        count: n as u32,
        limited: COMMAND_WATCHDOG_STOP | COMMAND_DEADLINE_STOP,
        ..Default::default()
    };
    // The command input's deadline is the watchdog: silent for `watchdog_cycles` periods → stop.
    // Not in a lockstep graph: there the plant's time stands still while it waits for the
    // command, and the bridge's own per-cycle watchdog (`tick`) counts in plant samples.
    let watchdog = (!graph.lossless()).then(|| periods(rate, ab.watchdog_cycles as f64));
    let mut stopped_by_deadline = false;
    let mut fresh_cmd = InputTally::default();
    let counters = stats.device_counters();
    let mut inputs = vec![(cmd_in.wakeup(), watchdog)];
    if let Some(i) = &robot_in {
        inputs.insert(0, (i.wakeup(), Some(periods(rate, 5.0))));
    }
    let (tick_input, cmd_input) = if self_paced { (usize::MAX, 0) } else { (0, 1) };
    let interval = self_paced.then(|| periods(rate, 1.0));
    skips.ready()?;
    let on_tick = |robot: &mut dyn Robot, b: &mut ActuatorBridge, q: &mut [f64], tick: JointState| -> Result<()> {
        let s = robot.read(&tick)?;
        q.copy_from_slice(&s.position[..n]);
        let t = b.tick(&s);
        if let Some(mut stop) = t.stop {
            stop.header = Header::descend(stop.header.seq, generation, &s.header);
            robot.send(&stop)?;
        }
        js_out.send(t.joint_state)
    };
    // Kept across wake-ups: the loop allocates nothing in steady state.
    let (mut states, mut cmds) = (Vec::new(), Vec::new());
    let result = serve(graph, &inputs, interval, |w| {
        match w {
            Wake::Missed(i) if i == cmd_input && !stopped_by_deadline => {
                robot.stop(&zero)?;
                stopped_by_deadline = true;
            }
            Wake::Data(i) if i == tick_input => {
                robot_in.as_ref().expect("paced by the plant").drain(|s| states.push(s))?;
                for s in states.drain(..) {
                    on_tick(robot, &mut b, &mut robot_q, s)?;
                }
            }
            Wake::Tick if self_paced => {
                let tick = own_tick(ticks, n);
                ticks += 1;
                on_tick(robot, &mut b, &mut robot_q, tick)?;
            }
            Wake::Data(i) if i == cmd_input => {
                stopped_by_deadline = false;
                drain_fresh(&cmd_in, &mut fresh_cmd, |c| cmds.push(c))?;
                for c in cmds.drain(..) {
                    let latency_ns = cabwipe_runtime::latency_ns(&c.header);
                    match b.on_command(&c, &robot_q) {
                        Some(sent) => robot.send(&sent)?,
                        None => skips.skip(&c.header)?,
                    }
                    status_out.send(status_of(&b, &c, Header::descend(seq, generation, &c.header), latency_ns))?;
                    seq += 1;
                }
            }
            _ => {}
        }
        if let Some(c) = robot.counters() {
            counters.set(c);
        }
        stats.tick(&[&fresh_cmd], b.rejected)?;
        Ok(true)
    });
    // Whatever ended the loop — a signal, an error — the robot is commanded to stop.
    let _ = robot.stop(&zero);
    robot.close();
    if let Some(c) = robot.counters() {
        counters.set(c);
    }
    stats.finish(&[&fresh_cmd], b.rejected);
    result
}

/// A tick of the bridge's own clock (`pace = "device"`): each read is a sample of its own.
fn own_tick(tick: u64, n: usize) -> JointState {
    let now = monotonic_ns();
    let header =
        Header { seq: tick, source_seq: tick, source_stamp_ns: now, origin_wall_ns: now, ..Default::default() };
    JointState { header, count: n as u32, ..Default::default() }
}

/// The bridge's account of one command: its latency and the stage's counts so far.
fn status_of(b: &ActuatorBridge, c: &JointVelocityCommand, header: Header, latency_ns: u64) -> ActuatorStatus {
    ActuatorStatus {
        header,
        command_seq: c.header.seq,
        latency_ns,
        rejected: b.rejected,
        clamped: b.clamped,
        watchdog_cycles: b.watchdog_cycles_stopped,
    }
}
