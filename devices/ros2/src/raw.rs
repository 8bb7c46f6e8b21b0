//! Writers of messages already in CDR: a recording's standard views (`sensor_msgs/JointState`,
//! `tf2_msgs/TFMessage`, …) encoded once by `cabwipe_recording::views` and put on DDS as they
//! are, under their ROS 2 type names — one encoder for the recording, the live view, the
//! rmw_zenoh views and these.

use crate::dds::{dds_topic, Participant, Qos, Ros2Error};
use rustdds::bytes::Bytes;
use rustdds::RepresentationIdentifier;

/// One message's CDR body (without its 4-byte encapsulation header, which the writer adds).
#[derive(Debug)]
pub struct RawCdr(pub Bytes);

/// Hands [`RawCdr`] to RustDDS unchanged, as little-endian CDR (XCDR1, as rmw writes).
pub struct RawAdapter;

impl rustdds::no_key::SerializerAdapter<RawCdr> for RawAdapter {
    type Error = std::convert::Infallible;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(value: &RawCdr) -> Result<Bytes, Self::Error> {
        Ok(value.0.clone())
    }
}

pub struct RawWriter {
    writer: rustdds::no_key::DataWriter<RawCdr, RawAdapter>,
}

/// The DDS type of a ROS 2 type (`sensor_msgs/msg/JointState` → `sensor_msgs::msg::dds_::JointState_`).
pub fn dds_type(ros_type: &str) -> String {
    let mut parts: Vec<&str> = ros_type.split('/').collect();
    let name = parts.pop().unwrap_or_default();
    format!("{}::dds_::{name}_", parts.join("::"))
}

impl Participant {
    /// A writer of `ros_type` (`sensor_msgs/msg/JointState`) on the ROS 2 topic `topic`.
    pub fn raw_writer(&self, topic: &str, ros_type: &str, qos: Qos) -> Result<RawWriter, Ros2Error> {
        let dp = self.dds();
        let policies = rustdds::QosPolicies::from(&qos.profile());
        let err = |e: &dyn std::fmt::Debug| Ros2Error::Setup(format!("a writer of {topic}: {e:?}"));
        let t = dp
            .create_topic(dds_topic(topic), dds_type(ros_type), &policies, rustdds::TopicKind::NoKey)
            .map_err(|e| err(&e))?;
        let publisher = dp.create_publisher(&policies).map_err(|e| err(&e))?;
        let writer = publisher.create_datawriter_no_key::<RawCdr, RawAdapter>(&t, None).map_err(|e| err(&e))?;
        Ok(RawWriter { writer })
    }
}

impl RawWriter {
    /// Puts one message: `cdr` with its encapsulation header (as the recording stores it).
    pub fn put(&self, cdr: &[u8]) -> Result<(), Ros2Error> {
        let body = cdr.get(4..).ok_or_else(|| Ros2Error::Setup("a CDR message shorter than its header".into()))?;
        self.writer
            .write(RawCdr(Bytes::copy_from_slice(body)), None)
            .map_err(|e| Ros2Error::Setup(format!("a view not sent: {e:?}")))
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn ros2_types_become_dds_types() {
        assert_eq!(super::dds_type("sensor_msgs/msg/JointState"), "sensor_msgs::msg::dds_::JointState_");
        assert_eq!(super::dds_type("tf2_msgs/msg/TFMessage"), "tf2_msgs::msg::dds_::TFMessage_");
    }
}
