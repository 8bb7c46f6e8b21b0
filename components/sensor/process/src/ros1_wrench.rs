//! The sensor stage's `ros1_wrench` backend: `geometry_msgs/WrenchStamped` from a ROS 1 topic
//! (netft_rdt_driver's `/netft_data` by default), in the sensor frame F. Paced by the graph's
//! sample clock (`sim/wrench`): at each tick the newest message (from the emulator, stamped with
//! the plant's time: the one of the tick), validated and low-passed like every backend's
//! samples; a tick with no new message publishes nothing (the graph holds the arm as for a dead
//! sensor). `pace = "device"`: every message is a sample, published as it arrives. A message of
//! another `frame_id` than the manifest's is rejected and counted.

use crate::SensorConfig;
use anyhow::{anyhow, bail, Result};
use cabwipe_interfaces::services::{RAW_WRENCH, SIM_TRUE_WRENCH};
use cabwipe_interfaces::{RawWrench, DEVICE_COUNTERS};
use cabwipe_node::kit::{one_input, serve, Ctx, Outcome};
use cabwipe_node::transport::{In, Out};
use cabwipe_ros1::msgs::WrenchStamped;
use cabwipe_ros1::{Node, Subscriber};
use cabwipe_runtime::{monotonic_ns, periods, Graph, Wake};
use cabwipe_sensor::{Ros1WrenchParams, SampleFilter};
use std::time::{Duration, Instant};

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

struct Topic {
    node: Node,
    sub: Subscriber<WrenchStamped>,
    frame_id: String,
    /// The newest message: its stamp (s) and wrench.
    last: Option<(f64, [f64; 6])>,
    fresh: bool,
    /// Messages, stale ticks, wrong frame, undecodable.
    counts: [u64; 4],
}

impl Topic {
    fn take(&mut self, m: Result<WrenchStamped, cabwipe_ros1::wire::WireError>) -> Option<(f64, [f64; 6])> {
        self.counts[0] += 1;
        match m {
            Ok(m) if !self.frame_id.is_empty() && m.header.frame_id != self.frame_id => {
                if self.counts[2] == 0 {
                    eprintln!(
                        "sensor: a wrench in frame `{}` on the topic, not `{}`: rejected (and every other such)",
                        m.header.frame_id, self.frame_id
                    );
                }
                self.counts[2] += 1;
                None
            }
            Ok(m) => {
                let s = (m.header.stamp.ns() as f64 * 1e-9, m.wrench);
                self.last = Some(s);
                self.fresh = true;
                Some(s)
            }
            Err(_) => {
                self.counts[3] += 1;
                None
            }
        }
    }

    fn drain(&mut self) -> Vec<(f64, [f64; 6])> {
        let msgs = self.sub.drain();
        msgs.into_iter().filter_map(|m| self.take(m)).collect()
    }

    /// Emulated (stamped in plant time): reads until the message of the tick at `t_s` is in.
    fn wait_for(&mut self, t_s: f64, half_period: f64, wait: Duration) {
        let deadline = Instant::now() + wait;
        while self.last.is_none_or(|(t, _)| t < t_s - half_period) {
            match self.sub.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Some(m) => {
                    self.take(m);
                }
                None => break,
            }
        }
    }

    fn counters(&self) -> [u64; DEVICE_COUNTERS] {
        let mut c = [0; DEVICE_COUNTERS];
        c[..4].copy_from_slice(&self.counts);
        c
    }
}

pub fn run(k: &mut Ctx, c: &SensorConfig) -> Result<()> {
    let rate = k.rate;
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    let p = c.sensor.ros1_wrench.clone().unwrap_or_default();
    let out = Out::<RawWrench>::open(ports, RAW_WRENCH)?;
    let mut filter = SampleFilter::new(c.sensor, k.generation, rate);
    let node = Node::new(&master_uri(&p, Some(graph))?, "cabwipe_sensor", Duration::from_secs_f64(p.timeout_s))?;
    let sub = node.subscribe::<WrenchStamped>(&p.topic, 64)?;
    let mut topic = Topic { node, sub, frame_id: p.frame_id.clone(), last: None, fresh: false, counts: [0; 4] };
    if p.emulate {
        // The plant publishes from its first sample on (after the graph is ready, in lockstep):
        // the connection must be up before this stage says it is ready.
        if !topic.sub.wait_connected(Duration::from_secs_f64(p.timeout_s)) {
            bail!(
                "the plant's emulated {} did not connect in {:.1} s: {:?}",
                p.topic,
                p.timeout_s,
                topic.sub.take_errors()
            );
        }
    } else {
        let m = first(&topic.sub, &p)?;
        topic.take(Ok(m));
    }
    let counters = stats.device_counters();
    let result = if p.pace == "device" {
        skips.ready()?;
        let wake = cabwipe_runtime::FdWake::of(topic.sub.wake())?;
        let result = serve(graph, &[(cabwipe_runtime::Wakeup::Fd(&wake), None)], None, |w| {
            if w == Wake::Data(0) {
                for (t, w) in topic.drain() {
                    crate::publish(&out, filter.accept(w, (t * 1e9) as u64, None, monotonic_ns()))?;
                }
                counters.set(topic.counters());
            }
            stats.tick(&[], filter.rejected())?;
            Ok(true)
        });
        stats.finish(&[], filter.rejected());
        result
    } else {
        let input = In::<RawWrench>::open(ports, SIM_TRUE_WRENCH)?;
        // The emulator stamps in plant time: wait for the tick's own message (in lockstep up to
        // 1 s; in real time half a period — it left the plant just before the tick).
        let wait = match (p.emulate, graph.lossless()) {
            (_, true) => Some(Duration::from_secs(1)),
            (true, false) => Some(periods(rate, 0.5)),
            (false, false) => None,
        };
        one_input(graph, &input, rate, stats, skips, |tick| {
            let t_s = tick.header.source_stamp_ns as f64 * 1e-9;
            topic.fresh = false;
            topic.drain();
            if let Some(wait) = wait {
                topic.wait_for(t_s, 0.5 / rate, wait);
            }
            counters.set(topic.counters());
            let Some((_, w)) = topic.last.filter(|_| topic.fresh) else {
                topic.counts[1] += 1;
                return Ok(Outcome::Nothing);
            };
            crate::publish(&out, filter.accept(w, tick.header.source_stamp_ns, Some(tick.header.seq), monotonic_ns()))
        })
    };
    counters.set(topic.counters());
    topic.node.shutdown();
    result
}
