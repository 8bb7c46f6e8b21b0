//! `[gateway] keys = "rmw_zenoh"`: the cell's standard ROS 2 views — the recorder's `/joint_states`,
//! `/tf`, `/viz/wrench_f`, `/viz/wrench_s`, `/viz/twist_*`, `/robot_description` — served on
//! rmw_zenoh's keys with its liveliness tokens and attachments ([`super::ros2`]), from the same
//! taps as the recorder and the live view (`cabwipe_node::taps`, polled: no wake-ups on the control path).
//! The `cabwipe_msgs` channels are not served this way: a ROS 2 machine has no type support for them.

use super::ros2::{attachment, dds_type, gid_of, topic_key, type_hash, NodeId};
use anyhow::Result;
use cabwipe_recording::cdr::CdrWriter;
use cabwipe_recording::{realtime_ns, ChannelId, RecordingError, Sink};
use cabwipe_runtime::Graph;
use zenoh::Wait;

struct Topic {
    publisher: zenoh::pubsub::Publisher<'static>,
    _token: zenoh::liveliness::LivelinessToken,
    gid: [u8; 16],
    seq: i64,
}

/// A tap sink that publishes the standard views as an rmw_zenoh node does.
pub struct Ros2Sink {
    session: zenoh::Session,
    node: NodeId,
    _node_token: zenoh::liveliness::LivelinessToken,
    topics: Vec<Option<Topic>>,
    cdr: CdrWriter,
}

impl Ros2Sink {
    pub fn new(session: zenoh::Session, domain: u32, node_name: &str) -> Result<Ros2Sink> {
        let zid = session.zid().to_string();
        let node = NodeId { domain, zid, node: node_name.to_string() };
        let token = session
            .liveliness()
            .declare_token(node.node_token())
            .wait()
            .map_err(|e| anyhow::anyhow!("ROS 2 node token: {e}"))?;
        Ok(Ros2Sink { session, node, _node_token: token, topics: Vec::new(), cdr: CdrWriter::new() })
    }
}

impl Sink for Ros2Sink {
    fn add(&mut self, topic: &str, schema_name: &str, schema: String) -> Result<ChannelId, RecordingError> {
        let err = |reason: String| RecordingError::Channel { path: "rmw_zenoh".into(), topic: topic.into(), reason };
        let id = ChannelId(self.topics.len() as u16);
        if schema_name.starts_with("cabwipe_msgs/") {
            self.topics.push(None);
            return Ok(id);
        }
        let hash = type_hash(schema_name, &schema).map_err(err)?;
        let ty = dds_type(schema_name);
        let publisher = self
            .session
            .declare_publisher(topic_key(self.node.domain, topic, &ty, &hash))
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .wait()
            .map_err(|e| err(e.to_string()))?;
        let token = self.node.publisher_token(self.topics.len() as u32 + 1, topic, &ty, &hash);
        let gid = gid_of(&token);
        let token = self.session.liveliness().declare_token(token).wait().map_err(|e| err(e.to_string()))?;
        self.topics.push(Some(Topic { publisher, _token: token, gid, seq: 0 }));
        Ok(id)
    }

    fn put(&mut self, ch: ChannelId, _log_time: u64, _publish_time: u64, data: &[u8]) -> Result<(), RecordingError> {
        if let Some(Some(t)) = self.topics.get_mut(ch.0 as usize) {
            t.seq += 1;
            let att = attachment(t.seq, realtime_ns() as i64, &t.gid);
            // Dropped, never queued, when the link is congested (as the gateway's own keys).
            let _ = t.publisher.put(data.to_vec()).attachment(att).wait();
        }
        Ok(())
    }

    fn cdr(&mut self) -> &mut CdrWriter {
        &mut self.cdr
    }
}

/// Serves the views until the process is told to stop (its own iceoryx2 node, on this thread).
pub fn serve(v: crate::ViewsConfig, graph: &Graph, session: zenoh::Session) -> Result<()> {
    let node = graph.node("gateway_ros2")?;
    let name = format!("cabwipe_{}", v.graph_name);
    let mut sink = Ros2Sink::new(session, v.domain, &name)?;
    let mut taps = cabwipe_node::taps::Taps::open(v.taps, graph, &node, &mut sink)?;
    let r = cabwipe_node::taps::serve_live(graph, &mut taps, &mut sink, std::time::Duration::from_millis(5))?;
    match r {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
