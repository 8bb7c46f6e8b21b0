//! `cabwipe component sensor`: the sensor stage as a process, with its backends — the simulated
//! sensor (`sim`: the plant's true wrench with bias and noise), a recorded stream (`replay`), a
//! Net F/T box over RDT ([`netft`]), the UR e-Series wrist sensor over RTDE ([`ur`]) and a
//! WrenchStamped topic on ROS 1 ([`ros1_wrench`]) or ROS 2 over DDS ([`ros2_wrench`]), those two
//! through one loop ([`wrench_topic`]). Every
//! backend's samples go through the stage's `SampleFilter` (NaN, range and staleness checks,
//! numbering, low-pass).

pub mod netft;
pub mod ros1_wrench;
pub mod ros2_wrench;
pub mod ur;
pub mod wrench_topic;

use anyhow::{bail, Result};
use cabwipe_interfaces::services::{RAW_WRENCH, SIM_TRUE_WRENCH};
use cabwipe_interfaces::RawWrench;
use cabwipe_node::kit::{one_input, Ctx, Outcome};
use cabwipe_node::resume::Resume;
use cabwipe_node::transport::{In, Out};
use cabwipe_runtime::monotonic_ns;
use cabwipe_sensor::{SensorParams, SimSensor};
use nalgebra::Isometry3;
use std::path::Path;

/// What the sensor process needs of the configuration.
pub struct SensorConfig<'a> {
    /// `[sensor]`.
    pub sensor: &'a SensorParams,
    /// The seed of the simulated noise (the run's, or `--seed`).
    pub seed: u64,
    /// The manifest's folder (a replayed file is named relative to it).
    pub dir: &'a Path,
    /// F's pose in N (the UR wrist sensor measures in N).
    pub n_t_f: Isometry3<f64>,
    /// The UR wrist sensor reads the plant's emulated controller.
    pub ur_emulated: bool,
    /// The UR controller's address when the sensor names none of its own (the bridge's).
    pub ur_bridge_address: Option<String>,
}

pub fn run(k: &mut Ctx, c: &SensorConfig) -> Result<()> {
    match c.sensor.backend.as_str() {
        "netft" => netft::run(k, c.sensor),
        "ur_rtde" => ur::run(k, c),
        "ros1_wrench" => ros1_wrench::run(k, c),
        "ros2_wrench" => ros2_wrench::run(k, c),
        "replay" => replay(k, c),
        _ => sim(k, c),
    }
}

/// What the stage's filter said of a device's sample: accepted, it is published; rejected, it is
/// counted (by the filter) and never published.
fn publish(out: &Out<RawWrench>, sample: Result<RawWrench, cabwipe_sensor::Rejection>) -> Result<Outcome> {
    match sample {
        Ok(w) => {
            out.send(w)?;
            Ok(Outcome::Published)
        }
        Err(_) => Ok(Outcome::Rejected),
    }
}

/// The graph's sample clock (sim/wrench) paces the recorded stream.
fn replay(k: &mut Ctx, c: &SensorConfig) -> Result<()> {
    let input = In::<RawWrench>::open(&k.ports, SIM_TRUE_WRENCH)?;
    let out = Out::<RawWrench>::open(&k.ports, RAW_WRENCH)?;
    let file = c.dir.join(c.sensor.replay_file.as_deref().unwrap_or(Path::new("")));
    let rec = cabwipe_recording::Recording::open(&file)?;
    let topic = cabwipe_recording::topic_of(RAW_WRENCH);
    let samples: Vec<[f64; 6]> = rec.topic::<RawWrench>(&topic)?.iter().map(|s| s.msg.wrench).collect();
    if samples.is_empty() {
        bail!("{}: the recording has no {topic} messages to replay", file.display());
    }
    let mut s = cabwipe_sensor::ReplaySensor::new(c.sensor, samples, k.generation, k.rate);
    if let Some(Resume::Sensor(r)) = k.resume.take() {
        s.resume(&r);
    }
    let mut told = false;
    let Ctx { ports, stats, skips, rate, .. } = k;
    one_input(ports.graph, &input, *rate, stats, skips, |t| {
        Ok(match s.step(&t, monotonic_ns()) {
            Some(Ok(w)) => {
                out.send(w)?;
                Outcome::Published
            }
            Some(Err(_)) => Outcome::Rejected,
            None => {
                if !told {
                    eprintln!("sensor: {} exhausted; no more samples", file.display());
                    told = true;
                }
                Outcome::Nothing
            }
        })
    })
}

/// The plant's true wrench with the sensor's bias and seeded noise.
fn sim(k: &mut Ctx, c: &SensorConfig) -> Result<()> {
    let input = In::<RawWrench>::open(&k.ports, SIM_TRUE_WRENCH)?;
    let out = Out::<RawWrench>::open(&k.ports, RAW_WRENCH)?;
    // A restarted sensor draws fresh noise rather than replaying its predecessor's.
    let seed = c.seed.wrapping_add(k.generation as u64 * 0x9e37_79b9);
    let mut s = SimSensor::new(c.sensor, seed, k.generation, k.rate);
    // `cabwipe bench --payload-bytes`: a large frame beside each sample.
    let mut payload = cabwipe_node::payload::PayloadOut::open(k.ports.node, k.ports.graph, k.args.uds_dir.as_deref())?;
    let Ctx { ports, stats, skips, rate, .. } = k;
    one_input(ports.graph, &input, *rate, stats, skips, |t| {
        // Rejected samples are counted and never published.
        Ok(match s.step(&t, monotonic_ns()) {
            Ok(w) => {
                out.send(w)?;
                if let Some(p) = payload.as_mut() {
                    p.send(w.header.seq)?;
                }
                Outcome::Published
            }
            Err(_) => Outcome::Rejected,
        })
    })
}
