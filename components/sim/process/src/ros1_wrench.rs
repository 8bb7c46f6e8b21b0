//! The plant's emulated wrench topic (`[sensor.ros1_wrench] emulate = true`): the plant's wrench
//! at F, with the `[sensor]` bias and noise, published as `geometry_msgs/WrenchStamped` on the
//! manifest's topic at each plant sample, stamped with the plant's time — as netft_rdt_driver
//! publishes an ATI sensor's (its own 1 kHz decimated to the control rate is not emulated). On
//! the emulated Baxter's master when there is one (the paper's lab: one ROS graph), else on the
//! manifest's `master_uri`, else on a master of cabwipe's own on loopback.

use crate::PlantConfig;
use anyhow::{anyhow, Context, Result};
use cabwipe_ros1::master::Master;
use cabwipe_ros1::msgs::{Header, Time, WrenchStamped};
use cabwipe_ros1::{Node, Publisher};
use cabwipe_runtime::Graph;
use cabwipe_sensor::SimSensor;
use std::path::PathBuf;
use std::time::Duration;

pub struct WrenchHost {
    node: Node,
    publisher: Publisher<WrenchStamped>,
    sensor: SimSensor,
    frame_id: String,
    _master: Option<Master>,
    link: PathBuf,
    seq: u32,
    pub published: u64,
}

impl WrenchHost {
    /// `None` unless the manifest asks for the emulated topic; `baxter_master` is the emulated
    /// Baxter's master, if the plant serves one.
    pub fn start(c: &PlantConfig, graph: &Graph, baxter_master: Option<&str>) -> Result<Option<WrenchHost>> {
        let Some(p) = c.sensor.ros1_wrench.as_ref().filter(|p| p.emulate && c.sensor.backend == "ros1_wrench") else {
            return Ok(None);
        };
        let (master, uri) = match (baxter_master, p.master_uri.as_str()) {
            (Some(b), _) => (None, b.to_string()),
            (None, "") => {
                let m = Master::start("127.0.0.1:0").context("wrench topic: cannot start a ROS master on loopback")?;
                let uri = m.uri.clone();
                (Some(m), uri)
            }
            (None, given) => (None, given.to_string()),
        };
        let node = Node::new(&uri, "cabwipe_emulated_ft", Duration::from_secs(2))
            .map_err(|e| anyhow!("the emulated wrench topic: {e}"))?;
        let publisher = node.advertise::<WrenchStamped>(&p.topic, false)?;
        let link = cabwipe_node::rendezvous::write_text(
            graph,
            cabwipe_node::rendezvous::ROS1_WRENCH_MASTER,
            "wrench topic",
            &uri,
        )?;
        eprintln!("sim: emulated F/T topic {} on the ROS master {uri}", p.topic);
        Ok(Some(WrenchHost {
            node,
            publisher,
            // The simulated sensor's own noise stream (the run's seed): one measurement per plant
            // sample, as the `sim` backend takes, so a lockstep run over the topic is `cabwipe sim`.
            sensor: SimSensor::new(c.sensor, c.seed, 0, c.rate_hz),
            frame_id: p.frame_id.clone(),
            _master: master,
            link,
            seq: 0,
            published: 0,
        }))
    }

    /// Each plant sample: the wrench at F (the plant's truth) as the sensor measures it.
    pub fn on_sample(&mut self, wrench_f: &[f64; 6], t_ns: u64) {
        let m = WrenchStamped {
            header: Header { seq: self.seq, stamp: Time::from_ns(t_ns), frame_id: self.frame_id.clone() },
            wrench: self.sensor.measure(wrench_f),
        };
        self.seq = self.seq.wrapping_add(1);
        self.publisher.publish(&m);
        self.published += 1;
    }

    pub fn finish(self) {
        let _ = std::fs::remove_file(&self.link);
        self.node.shutdown();
    }
}
