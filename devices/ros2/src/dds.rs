//! DDS participants for cabwipe's ROS 2 links: the domain, where discovery may go, the QoS
//! profiles by their ROS 2 names, and topics by their ROS 2 names (`/joint_states` is the DDS
//! topic `rt/joint_states`).

use crate::msgs::RosMessage;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};
use std::net::{IpAddr, Ipv4Addr};
use std::time::Duration;

/// What went wrong on a ROS 2 link, said for a person.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("{0}")]
    Setup(String),
}

fn setup(what: &str) -> impl Fn(&dyn std::fmt::Debug) -> Ros2Error + '_ {
    move |e| Ros2Error::Setup(format!("{what}: {e:?}"))
}

/// Where discovery goes, as `ROS_AUTOMATIC_DISCOVERY_RANGE` says it (ROS 2 Iron and later).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Range {
    /// Only this machine: multicast and the advertised locators on the loopback interface.
    Localhost,
    /// Every interface (DDS's default): the lab network.
    Subnet,
}

impl Range {
    pub fn name(self) -> &'static str {
        match self {
            Range::Localhost => "localhost",
            Range::Subnet => "subnet",
        }
    }

    pub fn parse(s: &str) -> Option<Range> {
        match s {
            "localhost" => Some(Range::Localhost),
            "subnet" => Some(Range::Subnet),
            _ => None,
        }
    }
}

/// The QoS profiles of rclcpp, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Qos {
    /// `rclcpp::SystemDefaultsQoS` as the rmw layers read it and `QoS(10)`: reliable, volatile,
    /// keep the last 10 (what ros2_control's broadcasters and controllers use).
    Default,
    /// `rclcpp::SensorDataQoS`: best effort, keep the last 5.
    SensorData,
    /// `QoS(1).transient_local()`, as robot_state_publisher's `/robot_description`: a late
    /// reader gets the last message.
    Latched,
}

impl Qos {
    pub fn parse(s: &str) -> Option<Qos> {
        match s {
            "default" => Some(Qos::Default),
            "sensor_data" => Some(Qos::SensorData),
            "latched" => Some(Qos::Latched),
            _ => None,
        }
    }

    /// The profile's name, as [`Qos::parse`] takes it.
    pub fn name(self) -> &'static str {
        match self {
            Qos::Default => "default",
            Qos::SensorData => "sensor_data",
            Qos::Latched => "latched",
        }
    }

    pub(crate) fn profile(self) -> QosProfile {
        let volatile = QosProfile::subscription_default().durability(Durability::Volatile);
        match self {
            Qos::Default => volatile.reliability_reliable(WhenFull::DEFAULT).history(History::KeepLast { depth: 10 }),
            Qos::SensorData => volatile.reliability_best_effort().history(History::KeepLast { depth: 5 }),
            Qos::Latched => volatile
                .durability(Durability::TransientLocal)
                .reliability_reliable(WhenFull::DEFAULT)
                .history(History::KeepLast { depth: 1 }),
        }
    }
}

/// A ROS 2 participant with one node: `domain_id` (0–232, as `ROS_DOMAIN_ID`), discovery in
/// `range`.
pub struct Participant {
    ctx: Context,
    node: Node,
}

pub type Publisher<M> = ros2_client::Publisher<M>;
pub type Subscription<M> = ros2_client::Subscription<M>;

/// The ROS 2 name of a topic (`/ns/name`), checked.
fn topic_name(topic: &str) -> Result<Name, Ros2Error> {
    Name::parse(topic).map_err(|e| Ros2Error::Setup(format!("topic `{topic}`: {e:?}")))
}

impl Participant {
    pub fn new(node_name: &str, domain_id: u16, range: Range) -> Result<Participant, Ros2Error> {
        let mut b = rustdds::DomainParticipantBuilder::new(domain_id);
        if range == Range::Localhost {
            b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let dp = b.build().map_err(|e| Ros2Error::Setup(format!("DDS domain {domain_id}: {e:?}")))?;
        let ctx = Context::from_domain_participant(dp).map_err(|e| setup("ROS 2 context")(&e))?;
        let name = NodeName::new("/", node_name).map_err(|e| setup("node name")(&e))?;
        let node = ctx.new_node(name, NodeOptions::new()).map_err(|e| setup("ROS 2 node")(&e))?;
        Ok(Participant { ctx, node })
    }

    fn topic<M: RosMessage>(&mut self, topic: &str, qos: Qos) -> Result<rustdds::Topic, Ros2Error> {
        self.node
            .create_topic(&topic_name(topic)?, MessageTypeName::new(M::PACKAGE, M::NAME), &qos.profile())
            .map_err(|e| Ros2Error::Setup(format!("topic {topic}: {e:?}")))
    }

    pub fn publisher<M: RosMessage>(&mut self, topic: &str, qos: Qos) -> Result<Publisher<M>, Ros2Error> {
        let t = self.topic::<M>(topic, qos)?;
        self.node.create_publisher(&t, None).map_err(|e| Ros2Error::Setup(format!("publisher of {topic}: {e:?}")))
    }

    pub fn subscription<M: RosMessage>(&mut self, topic: &str, qos: Qos) -> Result<Subscription<M>, Ros2Error> {
        let t = self.topic::<M>(topic, qos)?;
        self.node.create_subscription(&t, None).map_err(|e| Ros2Error::Setup(format!("subscription of {topic}: {e:?}")))
    }

    /// The DDS types of the other participants' readers of `topic` discovered so far.
    pub fn readers_of(&self, topic: &str) -> Vec<String> {
        let dds = dds_topic(topic);
        let dp = self.ctx.domain_participant();
        dp.discovered_readers()
            .iter()
            .filter(|r| r.subscription_topic_data.topic_name() == &dds)
            .map(|r| r.subscription_topic_data.type_name().clone())
            .collect()
    }

    /// The DDS types of the other participants' writers of `topic` discovered so far.
    pub fn writers_of(&self, topic: &str) -> Vec<String> {
        let dds = dds_topic(topic);
        let dp = self.ctx.domain_participant();
        dp.discovered_writers()
            .iter()
            .filter(|w| w.publication_topic_data.topic_name == dds)
            .map(|w| w.publication_topic_data.type_name.clone())
            .collect()
    }

    /// The RustDDS participant under the ROS 2 context.
    pub(crate) fn dds(&self) -> rustdds::DomainParticipant {
        self.ctx.domain_participant()
    }

    pub fn domain_id(&self) -> u16 {
        self.ctx.domain_id()
    }
}

/// The DDS topic of a ROS 2 topic (`/a/b` → `rt/a/b`).
pub fn dds_topic(topic: &str) -> String {
    format!("rt/{}", topic.trim_start_matches('/'))
}

/// Everything `take` returns until the queue is empty; a sample that does not decode ends it
/// with its error text.
pub fn drain<M: RosMessage>(s: &Subscription<M>) -> Result<Vec<M>, String> {
    let mut out = Vec::new();
    loop {
        match s.take() {
            Ok(Some((m, _))) => out.push(m),
            Ok(None) => return Ok(out),
            Err(e) => return Err(format!("{e:?}")),
        }
    }
}

/// A subscription with a poll to sleep on until a sample arrives, and a descriptor that is
/// readable while one waits (the poll's epoll descriptor, for a caller's own wait set).
pub struct Stream<M: RosMessage> {
    sub: Subscription<M>,
    poll: rustdds::mio1::Poll,
    events: rustdds::mio1::Events,
}

impl<M: RosMessage> Stream<M> {
    pub fn open(p: &mut Participant, topic: &str, qos: Qos) -> Result<Stream<M>, Ros2Error> {
        let mut sub = p.subscription::<M>(topic, qos)?;
        let poll = rustdds::mio1::Poll::new().map_err(|e| Ros2Error::Setup(format!("a poll for {topic}: {e}")))?;
        poll.registry()
            .register(&mut sub, rustdds::mio1::Token(0), rustdds::mio1::Interest::READABLE)
            .map_err(|e| Ros2Error::Setup(format!("a poll for {topic}: {e}")))?;
        Ok(Stream { sub, poll, events: rustdds::mio1::Events::with_capacity(4) })
    }

    /// The samples that arrived; if none, waits up to `wait` for one. A sample that does not
    /// decode ends the batch with its error text.
    pub fn take(&mut self, wait: Duration) -> Result<Vec<M>, String> {
        // Consumes the poll's readiness, so that its descriptor sleeps until the next sample.
        let _ = self.poll.poll(&mut self.events, Some(Duration::ZERO));
        let got = drain(&self.sub)?;
        if !got.is_empty() || wait.is_zero() {
            return Ok(got);
        }
        let _ = self.poll.poll(&mut self.events, Some(wait));
        drain(&self.sub)
    }

    /// Readable while samples may be waiting ([`Stream::take`] clears it).
    pub fn fd(&self) -> &impl std::os::fd::AsRawFd {
        &self.poll
    }
}
