//! The sensor stage's `ros2_wrench` backend: `geometry_msgs/msg/WrenchStamped` over DDS (a
//! force_torque_sensor_broadcaster's `/<name>/wrench` by default), in the sensor frame F, read
//! by the loop of [`crate::wrench_topic`]. At start: the first message within the timeout (none:
//! what to check, and a publisher of another type named), its `frame_id` checked against the
//! manifest's; from the plant's emulated broadcaster, the writer matched before this stage says
//! it is ready (the plant publishes from its first sample, and DDS keeps no history for a late
//! reader).

use crate::wrench_topic::{Sample, Settings, Source};
use crate::SensorConfig;
use anyhow::{anyhow, bail, Result};
use cabwipe_node::kit::Ctx;
use cabwipe_ros2::dds::Stream;
use cabwipe_ros2::msgs::{RosMessage, WrenchStamped};
use cabwipe_ros2::{Participant, Qos, Range};
use cabwipe_sensor::Ros2WrenchParams;
use std::time::{Duration, Instant};

fn sample(m: WrenchStamped) -> Sample {
    let (f, t) = (m.wrench.force, m.wrench.torque);
    Sample { frame_id: m.header.frame_id, stamp_ns: m.header.stamp.ns(), wrench: [f.x, f.y, f.z, t.x, t.y, t.z] }
}

struct Topic(Stream<WrenchStamped>);

impl Source for Topic {
    fn drain(&mut self) -> Vec<Result<Sample, String>> {
        self.wait(Duration::ZERO)
    }
    fn wait(&mut self, wait: Duration) -> Vec<Result<Sample, String>> {
        match self.0.take(wait) {
            Ok(ms) => ms.into_iter().map(|m| Ok(sample(m))).collect(),
            Err(e) => vec![Err(e)],
        }
    }
    fn wake(&self) -> Result<cabwipe_runtime::FdWake> {
        Ok(cabwipe_runtime::FdWake::of(self.0.fd())?)
    }
}

fn open(p: &Ros2WrenchParams) -> Result<(Participant, Topic)> {
    let range = Range::parse(&p.discovery).ok_or_else(|| anyhow!("ros2_wrench.discovery `{}`", p.discovery))?;
    let qos = Qos::parse(&p.qos).ok_or_else(|| anyhow!("ros2_wrench.qos `{}`", p.qos))?;
    let mut part = Participant::new("cabwipe_sensor", p.domain_id, range)?;
    let topic = Topic(Stream::open(&mut part, &p.topic, qos)?);
    Ok((part, topic))
}

/// The first message (a real broadcaster), with its frame checked.
fn first(part: &Participant, topic: &mut Topic, p: &Ros2WrenchParams) -> Result<Sample> {
    let t0 = Instant::now();
    loop {
        if let Some(m) = topic.wait(Duration::from_millis(50)).pop() {
            let m = m.map_err(|e| anyhow!("a wrench on {} that does not decode: {e}", p.topic))?;
            if !p.frame_id.is_empty() && m.frame_id != p.frame_id {
                bail!(
                    "the wrenches on {} are in frame `{}`, not `{}` ([sensor.ros2_wrench] frame_id): is the broadcaster's \
                     `frame_id` the sensor's frame F?",
                    p.topic,
                    m.frame_id,
                    p.frame_id
                );
            }
            return Ok(m);
        }
        if t0.elapsed().as_secs_f64() > p.timeout_s {
            let other: Vec<String> =
                part.writers_of(&p.topic).into_iter().filter(|t| *t != WrenchStamped::dds_type()).collect();
            if !other.is_empty() {
                bail!("{} is published as {}, not geometry_msgs/msg/WrenchStamped", p.topic, other.join(", "));
            }
            bail!(
                "no wrench on {} (DDS domain {}, discovery {}) after {:.1} s: is the force_torque_sensor_broadcaster \
                 active (`ros2 topic hz {}`), on ROS_DOMAIN_ID={}?",
                p.topic,
                p.domain_id,
                p.discovery,
                p.timeout_s,
                p.topic,
                p.domain_id
            );
        }
    }
}

/// Before a launch: the topic carries WrenchStamped messages of the manifest's frame.
pub fn preflight(p: &Ros2WrenchParams) -> Result<()> {
    let (part, mut topic) = open(p)?;
    first(&part, &mut topic, p).map(|_| ())
}

pub fn run(k: &mut Ctx, c: &SensorConfig) -> Result<()> {
    let p = c.sensor.ros2_wrench.clone().unwrap_or_default();
    let (part, mut topic) = open(&p)?;
    let got = if p.emulate {
        let t0 = Instant::now();
        while !part.writers_of(&p.topic).contains(&WrenchStamped::dds_type()) {
            if t0.elapsed().as_secs_f64() > p.timeout_s {
                bail!("the plant's emulated {} was not discovered in {:.1} s", p.topic, p.timeout_s);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    } else {
        Some(first(&part, &mut topic, &p)?)
    };
    let s = Settings { frame_id: &p.frame_id, device_paced: p.pace == "device", emulate: p.emulate };
    crate::wrench_topic::serve(k, c, &mut topic, s, got)
}
