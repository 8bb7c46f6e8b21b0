//! The whole loop in one process, in lockstep at the control rate: the plant, then every stage's
//! step function in the order the process graph runs them. Deterministic: same manifest and seed,
//! same result, bit for bit.

pub mod report;

use cabwipe_actuator_bridge::ActuatorBridge;
use cabwipe_admittance::Admittance;
use cabwipe_config::manifest::Manifest;
use cabwipe_frame_transform::FrameTransform;
use cabwipe_ik_solver::IkSolver;
use cabwipe_interfaces::{ContactState, TrackingStatus, PHASE_ABORTED, PHASE_DONE};
use cabwipe_metrics::{alignment_deg, pattern_completed, Accumulator, Coverage, Metrics};
use cabwipe_path_tracker::PathTracker;
use cabwipe_sensor::SimSensor;
use cabwipe_sim::Plant;

/// One control cycle's record, for traces and plots.
#[derive(Debug, Clone, Copy)]
pub struct CycleRecord {
    pub t: f64,
    pub phase: u32,
    pub status: TrackingStatus,
    pub contact: ContactState,
    pub true_normal_force: f64,
    pub alignment_error_deg: f64,
}

/// `manifest` with `sets` (`key=value`) run to its end on `seed`: the summary, or why it could
/// not start (the manifest's checks refused it, or the chain).
pub fn run_with_sets(manifest: &std::path::Path, sets: &[String], seed: u64) -> anyhow::Result<Metrics> {
    let (m, _derived) = cabwipe_config::derived::load_with_sets(manifest, sets)?;
    Ok(Lockstep::new(&m, seed).map_err(anyhow::Error::msg)?.run_to_end())
}

/// All stages and the plant, wired as the process graph wires them.
pub struct Lockstep {
    pub plant: Plant,
    sensor: SimSensor,
    ft: FrameTransform,
    adm: Admittance,
    pub tracker: PathTracker,
    ik: IkSolver,
    bridge: ActuatorBridge,
    period_ns: u64,
    cycle: u64,
    max_cycles: u64,
    phase: u32,
    last_status: Option<TrackingStatus>,
    pub metrics: RunningMetrics,
    /// With a `probe`, its reading at each hand-over of the last cycle, in `hops`: the sample
    /// taken, then after sensor, frame_transform, admittance, path_tracker, ik_solver and
    /// actuator_bridge — CLOCK_MONOTONIC for `cabwipe bench`, an allocation count for the test
    /// that every stage's step allocates nothing.
    pub probe: Option<fn() -> u64>,
    pub hops: [u64; 7],
}

/// What the run gathers besides the Table I statistics.
pub struct RunningMetrics {
    pub table: Accumulator,
    pub rejected_inputs: u64,
    pub limited_commands: u64,
}

impl Lockstep {
    pub fn new(m: &Manifest, seed: u64) -> Result<Lockstep, String> {
        let r = &m.raw;
        let chain = m.chain.clone();
        let plant = Plant::new(chain.clone(), &r.tool, &r.sim, &r.robot.q0)?.seeded(seed);
        let tracker = PathTracker::new(&r.path_tracker, 0)?;
        let ik = IkSolver::new(chain.clone(), &r.tool, &m.posture, &r.ik_solver, 0)?;
        let period_ns = (1e9 / r.run.rate_hz).round() as u64;
        let coverage = Coverage::new(tracker.pattern(), plant.sample_spacing(), r.sim.pad.radius);
        Ok(Lockstep {
            sensor: SimSensor::new(&r.sensor, seed, 0, r.run.rate_hz),
            ft: FrameTransform::new(chain.clone(), &r.tool, &r.frame_transform, 0),
            adm: Admittance::new(&r.admittance, 0),
            bridge: ActuatorBridge::new(chain.limits().copied().collect(), &r.actuator_bridge, 0),
            plant,
            tracker,
            ik,
            period_ns,
            cycle: 0,
            max_cycles: (r.run.max_duration_s * r.run.rate_hz).ceil() as u64,
            phase: cabwipe_interfaces::PHASE_APPROACH,
            last_status: None,
            metrics: RunningMetrics { table: Accumulator::new(coverage), rejected_inputs: 0, limited_commands: 0 },
            probe: None,
            hops: [0; 7],
        })
    }

    /// True once the tracker is done, aborted, or the time limit is reached.
    pub fn finished(&self) -> bool {
        self.phase == PHASE_DONE || self.phase == PHASE_ABORTED || self.cycle >= self.max_cycles
    }

    pub fn cycle(&self) -> u64 {
        self.cycle
    }

    /// One control cycle.
    pub fn step(&mut self) -> Option<CycleRecord> {
        self.cycle += 1;
        let t_ns = self.cycle * self.period_ns;
        self.plant.advance_to(t_ns);
        // actuator_bridge reads the robot and publishes the joint state (and stops the arm if the
        // watchdog has fired).
        let tick = self.bridge.tick(&self.plant.joint_state());
        if let Some(stop) = tick.stop {
            self.plant.set_command(&stop.velocity[..stop.count as usize]);
        }
        let js = tick.joint_state;
        let probe = self.probe;
        let stamp = |hops: &mut [u64; 7], i: usize| {
            if let Some(p) = probe {
                hops[i] = p();
            }
        };
        // sensor → frame_transform → admittance, path_tracker → ik_solver → actuator_bridge.
        let truth_w = self.plant.true_wrench();
        stamp(&mut self.hops, 0);
        let Ok(w) = self.sensor.step(&truth_w, 0) else {
            self.metrics.rejected_inputs += 1;
            return None;
        };
        stamp(&mut self.hops, 1);
        self.ft.on_joint_state(&js);
        let contact = self.ft.step(&w)?;
        stamp(&mut self.hops, 2);
        let force = self.adm.step(&contact)?;
        stamp(&mut self.hops, 3);
        let (motion, status) = self.tracker.step(&contact)?;
        stamp(&mut self.hops, 4);
        let cmd = self.ik.step(&js, &force, &motion)?;
        stamp(&mut self.hops, 5);
        if cmd.limited != 0 {
            self.metrics.limited_commands += 1;
        }
        let n = js.count as usize;
        if let Some(sent) = self.bridge.on_command(&cmd, &js.position[..n]) {
            self.plant.set_command(&sent.velocity[..n]);
        }
        stamp(&mut self.hops, 6);
        self.phase = status.phase;
        self.last_status = Some(status);
        let truth = *self.plant.truth();
        let align_deg = alignment_deg(&truth.tool_axis.into(), &truth.surface_normal.into());
        self.metrics.table.push(
            self.tracker.plane(),
            &status,
            contact.wrench_s[2],
            align_deg,
            truth.normal_force,
            self.plant.contact_points(),
        );
        Some(CycleRecord {
            t: t_ns as f64 * 1e-9,
            phase: status.phase,
            status,
            contact,
            true_normal_force: truth.normal_force,
            alignment_error_deg: align_deg,
        })
    }

    /// Steps to the end of the run; its summary.
    pub fn run_to_end(mut self) -> Metrics {
        while !self.finished() {
            self.step();
        }
        self.summary()
    }

    /// The run's summary.
    pub fn summary(&self) -> Metrics {
        let m = &self.metrics;
        let truth = self.plant.truth();
        Metrics {
            completed: self.last_status.as_ref().is_some_and(pattern_completed),
            final_phase: cabwipe_interfaces::phase_name(self.phase).to_string(),
            fault: cabwipe_interfaces::fault_name(self.tracker.fault()).to_string(),
            tracking_error_mm: m.table.tracking_error.summary(),
            force_z_n: m.table.force_z.summary(),
            alignment_error_deg: m.table.alignment.summary(),
            true_normal_force_n: m.table.true_normal.summary(),
            coverage_pct: m.table.coverage.percent(),
            duration_s: self.cycle as f64 * self.period_ns as f64 * 1e-9,
            contact_duration_s: m.table.force_z.count() as f64 * self.period_ns as f64 * 1e-9,
            steps: self.cycle,
            joint_limit_hits: truth.limit_hits,
            max_joint_velocity_ratio: truth.max_velocity_ratio,
            rejected_inputs: m.rejected_inputs
                + self.ft.rejected
                + self.tracker.rejected
                + self.ik.rejected
                + self.bridge.rejected,
            limited_commands: m.limited_commands,
            force_limit_pauses: self.tracker.pauses,
        }
    }
}
