//! The plant's emulated force_torque_sensor_broadcaster (`[sensor.ros2_wrench] emulate = true`):
//! the plant's wrench at F, with the `[sensor]` bias and noise, published as
//! `geometry_msgs/msg/WrenchStamped` on the manifest's topic and domain at each plant sample,
//! stamped with the plant's time and named with the manifest's `frame_id` (`tool0` if empty) —
//! as the broadcaster publishes a hardware interface's force and torque state interfaces.
//! Before its first message it waits (up to the table's timeout) until the sensor stage's
//! reader is discovered: DDS keeps no history for a reader that comes late.

use crate::PlantConfig;
use anyhow::{anyhow, Result};
use cabwipe_ros2::dds::Publisher;
use cabwipe_ros2::msgs::{Header, RosMessage, Time, Vector3, Wrench, WrenchStamped};
use cabwipe_ros2::{Participant, Qos, Range};
use cabwipe_sensor::SimSensor;
use std::time::{Duration, Instant};

pub struct WrenchHost {
    part: Participant,
    publisher: Publisher<WrenchStamped>,
    sensor: SimSensor,
    topic: String,
    frame_id: String,
    timeout: Duration,
    matched: bool,
    pub published: u64,
}

impl WrenchHost {
    /// `None` unless the manifest asks for the emulated broadcaster.
    pub fn start(c: &PlantConfig) -> Result<Option<WrenchHost>> {
        let Some(p) = c.sensor.ros2_wrench.as_ref().filter(|p| p.emulate && c.sensor.backend == "ros2_wrench") else {
            return Ok(None);
        };
        let range = Range::parse(&p.discovery).ok_or_else(|| anyhow!("ros2_wrench.discovery `{}`", p.discovery))?;
        let qos = Qos::parse(&p.qos).ok_or_else(|| anyhow!("ros2_wrench.qos `{}`", p.qos))?;
        let mut part = Participant::new("cabwipe_emulated_ft_broadcaster", p.domain_id, range)?;
        let publisher = part.publisher::<WrenchStamped>(&p.topic, qos)?;
        eprintln!("sim: emulated force_torque_sensor_broadcaster on DDS domain {}: {}", p.domain_id, p.topic);
        Ok(Some(WrenchHost {
            part,
            publisher,
            // The simulated sensor's own noise stream (the run's seed): one measurement per plant
            // sample, as the `sim` backend takes, so a lockstep run over the topic is `cabwipe sim`.
            sensor: SimSensor::new(c.sensor, c.seed, 0, c.rate_hz),
            topic: p.topic.clone(),
            frame_id: if p.frame_id.is_empty() { "tool0".into() } else { p.frame_id.clone() },
            timeout: Duration::from_secs_f64(p.timeout_s),
            matched: false,
            published: 0,
        }))
    }

    /// Publishes from the first sample on without waiting for a reader (a broadcaster of its
    /// own, `cabwipe emulate ros2`: whoever comes late misses what went before, as on a robot).
    pub fn without_waiting(mut self) -> WrenchHost {
        self.matched = true;
        self
    }

    /// Each plant sample: the wrench at F (the plant's truth) as the sensor measures it.
    pub fn on_sample(&mut self, wrench_f: &[f64; 6], t_ns: u64) {
        if !self.matched {
            let t0 = Instant::now();
            while !self.part.readers_of(&self.topic).contains(&WrenchStamped::dds_type()) && t0.elapsed() < self.timeout
            {
                std::thread::sleep(Duration::from_millis(5));
            }
            self.matched = true;
        }
        let w = self.sensor.measure(wrench_f);
        let m = WrenchStamped {
            header: Header { stamp: Time::from_ns(t_ns), frame_id: self.frame_id.clone() },
            wrench: Wrench {
                force: Vector3 { x: w[0], y: w[1], z: w[2] },
                torque: Vector3 { x: w[3], y: w[4], z: w[5] },
            },
        };
        if self.publisher.publish(m).is_ok() {
            self.published += 1;
        }
    }
}
