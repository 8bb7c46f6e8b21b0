//! `cabwipe ros2-views` (started by `cabwipe launch --ros2 N` or `[launch] ros2`): the cell's
//! standard ROS 2 views — the recorder's `/joint_states`, `/tf`, `/viz/wrench_f`,
//! `/viz/wrench_s`, `/viz/twist_*`, `/robot_description` and the coverage maps — on DDS, from
//! the same taps as the recorder and the live view (`cabwipe_node::taps`, polled: no wake-ups on
//! the control path) and in the same CDR bytes (`cabwipe_recording::views`, put on DDS as they
//! are by [`cabwipe_ros2::raw`]). `/robot_description` is latched (transient local, as
//! robot_state_publisher's), the others are rclcpp's default QoS. The `cabwipe_msgs` channels are
//! not served: a ROS 2 machine has no type support for them (read a recording for those).

use anyhow::Result;
use cabwipe_node::taps::TapsConfig;
use cabwipe_recording::cdr::CdrWriter;
use cabwipe_recording::{ChannelId, RecordingError, Sink};
use cabwipe_ros2::raw::RawWriter;
use cabwipe_ros2::{Participant, Qos, Range};
use cabwipe_runtime::{Graph, GraphNode};

/// How often the taps are polled onto DDS.
const POLL: std::time::Duration = std::time::Duration::from_millis(10);

pub struct Ros2ViewsConfig {
    pub taps: TapsConfig,
    pub domain_id: u16,
    pub range: Range,
}

/// The taps on DDS writers, one per standard view.
struct DdsSink {
    part: Participant,
    writers: Vec<Option<RawWriter>>,
    cdr: CdrWriter,
    /// Messages that could not be sent (counted, said once).
    failed: u64,
}

impl Sink for DdsSink {
    fn add(&mut self, topic: &str, schema_name: &str, _schema: String) -> Result<ChannelId, RecordingError> {
        let id = ChannelId(self.writers.len() as u16);
        if schema_name.starts_with("cabwipe_msgs/") {
            self.writers.push(None);
            return Ok(id);
        }
        let qos = if topic == "/robot_description" { Qos::Latched } else { Qos::Default };
        let w = self.part.raw_writer(topic, schema_name, qos).map_err(|e| RecordingError::Channel {
            path: "DDS".into(),
            topic: topic.into(),
            reason: e.to_string(),
        })?;
        self.writers.push(Some(w));
        Ok(id)
    }

    fn put(&mut self, ch: ChannelId, _log_time: u64, _publish_time: u64, data: &[u8]) -> Result<(), RecordingError> {
        if let Some(Some(w)) = self.writers.get(ch.0 as usize) {
            if let Err(e) = w.put(data) {
                if self.failed == 0 {
                    eprintln!("warning: ros2 views: {e} (and every other such, counted)");
                }
                self.failed += 1;
            }
        }
        Ok(())
    }

    fn cdr(&mut self) -> &mut CdrWriter {
        &mut self.cdr
    }
}

/// Serves the views until the process is told to stop.
pub fn run(c: Ros2ViewsConfig, graph: &Graph, node: &GraphNode) -> Result<()> {
    let part = Participant::new(&format!("cabwipe_{}", graph.prefix().replace(['-', '.'], "_")), c.domain_id, c.range)?;
    let mut sink = DdsSink { part, writers: Vec::new(), cdr: CdrWriter::new(), failed: 0 };
    let mut taps = cabwipe_node::taps::Taps::open(c.taps, graph, node, &mut sink)?;
    eprintln!("ros2 views: DDS domain {} (discovery {})", c.domain_id, c.range.name());
    match cabwipe_node::taps::serve_live(graph, &mut taps, &mut sink, POLL)? {
        Some(e) => Err(e.context("ros2 views")),
        None => Ok(()),
    }
}
