//! The sensor stage's `ros1_wrench` backend: `geometry_msgs/WrenchStamped` from a ROS 1 topic
//! (netft_rdt_driver's `/netft_data` by default), in the sensor frame F, read by the loop of
//! [`crate::wrench_topic`].

use crate::wrench_topic::{Sample, Settings, Source};
use crate::SensorConfig;
use anyhow::{anyhow, bail, Result};
use cabwipe_node::kit::Ctx;
use cabwipe_ros1::msgs::WrenchStamped;
use cabwipe_ros1::{Node, Subscriber};
use cabwipe_runtime::Graph;
use cabwipe_sensor::Ros1WrenchParams;
use std::time::Duration;

/// The graph's rendezvous of the plant's emulated wrench topic: its master's URI.
pub const RENDEZVOUS: &str = cabwipe_node::rendezvous::ROS1_WRENCH_MASTER;

fn master_uri(p: &Ros1WrenchParams, graph: Option<&Graph>) -> Result<String> {
    if let Some(g) = graph.filter(|_| p.emulate) {
        return cabwipe_node::rendezvous::wait_for_uri(g, RENDEZVOUS, "wrench topic");
    }
    cabwipe_ros1::master_uri_or_env(&p.master_uri)
        .ok_or_else(|| anyhow!("no ROS master: set [sensor.ros1_wrench] master_uri or ROS_MASTER_URI"))
}

/// The topic's first message within the timeout (its publisher is up and of the right type).
fn first(s: &Subscriber<WrenchStamped>, p: &Ros1WrenchParams) -> Result<WrenchStamped> {
    let hint = format!("is the F/T driver running (`rostopic hz {}`)?", p.topic);
    s.first(Duration::from_secs_f64(p.timeout_s), &hint).map_err(anyhow::Error::msg)
}

/// Before a launch: the master answers and the topic carries WrenchStamped messages.
pub fn preflight(p: &Ros1WrenchParams) -> Result<()> {
    let node = Node::new(&master_uri(p, None)?, "cabwipe_sensor", Duration::from_secs_f64(p.timeout_s))?;
    let s = node.subscribe::<WrenchStamped>(&p.topic, 4)?;
    let r = first(&s, p).map(|_| ());
    node.shutdown();
    r
}

fn sample(m: Result<WrenchStamped, cabwipe_ros1::wire::WireError>) -> Result<Sample, String> {
    m.map(|m| Sample { frame_id: m.header.frame_id, stamp_ns: m.header.stamp.ns(), wrench: m.wrench })
        .map_err(|e| e.to_string())
}

struct Topic(Subscriber<WrenchStamped>);

impl Source for Topic {
    fn drain(&mut self) -> Vec<Result<Sample, String>> {
        self.0.drain().into_iter().map(sample).collect()
    }
    fn wait(&mut self, wait: Duration) -> Vec<Result<Sample, String>> {
        self.0.recv_timeout(wait).into_iter().map(sample).collect()
    }
    fn wake(&self) -> Result<cabwipe_runtime::FdWake> {
        Ok(cabwipe_runtime::FdWake::of(self.0.wake())?)
    }
}

pub fn run(k: &mut Ctx, c: &SensorConfig) -> Result<()> {
    let p = c.sensor.ros1_wrench.clone().unwrap_or_default();
    let node =
        Node::new(&master_uri(&p, Some(k.ports.graph))?, "cabwipe_sensor", Duration::from_secs_f64(p.timeout_s))?;
    let mut topic = Topic(node.subscribe::<WrenchStamped>(&p.topic, 64)?);
    let mut got = None;
    if p.emulate {
        // The plant publishes from its first sample on (after the graph is ready, in lockstep):
        // the connection must be up before this stage says it is ready.
        if !topic.0.wait_connected(Duration::from_secs_f64(p.timeout_s)) {
            bail!(
                "the plant's emulated {} did not connect in {:.1} s: {:?}",
                p.topic,
                p.timeout_s,
                topic.0.take_errors()
            );
        }
    } else {
        got = Some(sample(Ok(first(&topic.0, &p)?)).map_err(anyhow::Error::msg)?);
    }
    let s = Settings { frame_id: &p.frame_id, device_paced: p.pace == "device", emulate: p.emulate };
    let result = crate::wrench_topic::serve(k, c, &mut topic, s, got);
    node.shutdown();
    result
}
