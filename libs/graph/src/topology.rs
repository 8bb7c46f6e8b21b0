//! The graph's topology, declared once: for every service, the stage that publishes it, its
//! message type, the stages that consume it, and the monitored service it is seen by. A stage's
//! inputs and outputs, the launcher's monitor list, what liveness infers from what, and what the
//! recorder must tap are all derived from [`EDGES`] (and the typed lists that cannot be derived —
//! the monitor's and the recorder's typed ports — are checked against it).

use cabwipe_interfaces::services::*;

/// The built-in components: the six stages of the paper, the sim plant, and the recorder (a
/// component of a launch, not a stage of the control graph).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
#[clap(rename_all = "snake_case")]
pub enum Component {
    Sensor,
    FrameTransform,
    Admittance,
    PathTracker,
    IkSolver,
    ActuatorBridge,
    Sim,
    /// Not a stage of the control graph: started by `launch --record`.
    Recorder,
    /// Not a stage either: one host's share of a `[hosts]` graph joined to the others over
    /// zenoh (`launch --host`, the gateway crate).
    Gateway,
}

/// One service of the graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    pub service: &'static str,
    /// Its name as the producer's output and as each consumer's input: the manifest's
    /// `<producer>.<port>` (`sensor.wrench`), and the key that remaps a consumer's input
    /// (`[launch.components.frame_transform] inputs = { wrench = "notch.wrench" }`).
    pub port: &'static str,
    /// The message type (`cabwipe_interfaces`).
    pub ty: &'static str,
    pub producer: Component,
    pub consumers: &'static [Component],
    /// The monitored service by which the launcher sees this one flow: itself if it is
    /// monitored, else the one its producer publishes with it.
    pub seen_as: &'static str,
}

impl Edge {
    /// Whether the launcher's monitor subscribes to it.
    pub fn monitored(&self) -> bool {
        self.seen_as == self.service
    }
}

use Component::*;

/// Every service, in the order a stage's inputs and outputs are listed (which is the order its
/// statistics name them in, and the order replay publishes a stage's inputs in).
pub const EDGES: [Edge; 12] = [
    Edge {
        service: SIM_JOINT_STATE,
        port: "joint_state",
        ty: "JointState",
        producer: Sim,
        consumers: &[ActuatorBridge],
        seen_as: SIM_TRUTH,
    },
    Edge {
        service: SIM_TRUE_WRENCH,
        port: "wrench",
        ty: "RawWrench",
        producer: Sim,
        consumers: &[Sensor],
        seen_as: SIM_TRUTH,
    },
    Edge { service: SIM_TRUTH, port: "truth", ty: "SimTruth", producer: Sim, consumers: &[], seen_as: SIM_TRUTH },
    Edge {
        service: JOINT_STATE,
        port: "joint_state",
        ty: "JointState",
        producer: ActuatorBridge,
        consumers: &[FrameTransform, IkSolver],
        seen_as: JOINT_STATE,
    },
    // The bridge's commands to the plant: its joint states are the monitored sign of life.
    Edge {
        service: SIM_JOINT_COMMAND,
        port: "sim_command",
        ty: "JointVelocityCommand",
        producer: ActuatorBridge,
        consumers: &[Sim],
        seen_as: JOINT_STATE,
    },
    Edge {
        service: ACTUATOR_STATUS,
        port: "status",
        ty: "ActuatorStatus",
        producer: ActuatorBridge,
        consumers: &[],
        seen_as: ACTUATOR_STATUS,
    },
    Edge {
        service: RAW_WRENCH,
        port: "wrench",
        ty: "RawWrench",
        producer: Sensor,
        consumers: &[FrameTransform],
        seen_as: RAW_WRENCH,
    },
    Edge {
        service: CONTACT_STATE,
        port: "contact",
        ty: "ContactState",
        producer: FrameTransform,
        consumers: &[Admittance, PathTracker],
        seen_as: CONTACT_STATE,
    },
    Edge {
        service: FORCE_TWIST,
        port: "force_twist",
        ty: "ForceTwist",
        producer: Admittance,
        consumers: &[IkSolver],
        seen_as: FORCE_TWIST,
    },
    // The tracker publishes its motion twist and its status for every contact state.
    Edge {
        service: MOTION_TWIST,
        port: "motion_twist",
        ty: "MotionTwist",
        producer: PathTracker,
        consumers: &[IkSolver],
        seen_as: TRACKING_STATUS,
    },
    Edge {
        service: TRACKING_STATUS,
        port: "status",
        ty: "TrackingStatus",
        producer: PathTracker,
        consumers: &[],
        seen_as: TRACKING_STATUS,
    },
    Edge {
        service: JOINT_COMMAND,
        port: "command",
        ty: "JointVelocityCommand",
        producer: IkSolver,
        consumers: &[ActuatorBridge],
        seen_as: JOINT_COMMAND,
    },
];

/// The inputs a stage reads without being woken by them: the IK's joint state (published at the
/// tick, before the sample its twists descend from, it is always there when the pair is).
pub const POLLED: [(Component, &str); 1] = [(Component::IkSolver, JOINT_STATE)];

/// The services the launcher's monitor subscribes to.
pub fn monitored() -> impl Iterator<Item = &'static str> {
    EDGES.iter().filter(|e| e.monitored()).map(|e| e.service)
}

/// The edge of `service`, if it is one of the graph's.
pub fn edge(service: &str) -> Option<&'static Edge> {
    EDGES.iter().find(|e| e.service == service)
}

impl Component {
    /// The components of a launch's control graph, in data-flow order from the plant.
    pub const ALL: [Component; 7] = [Sim, ActuatorBridge, Sensor, FrameTransform, Admittance, PathTracker, IkSolver];

    /// The six stages of the paper, in data-flow order from the sensor: the components a
    /// recording replays one at a time, the live view's parameter sections, what `swap` replaces.
    pub const STAGES: [Component; 6] = [Sensor, FrameTransform, Admittance, PathTracker, IkSolver, ActuatorBridge];

    pub fn name(self) -> &'static str {
        match self {
            Sensor => "sensor",
            FrameTransform => "frame_transform",
            Admittance => "admittance",
            PathTracker => "path_tracker",
            IkSolver => "ik_solver",
            ActuatorBridge => "actuator_bridge",
            Sim => "sim",
            Recorder => "recorder",
            Gateway => "gateway",
        }
    }

    pub fn from_name(s: &str) -> Option<Component> {
        Component::ALL.into_iter().find(|st| st.name() == s)
    }

    /// (service, message type) of the stage's inputs. The recorder subscribes to everything
    /// and no stage depends on it: none here.
    pub fn inputs(self) -> Vec<(&'static str, &'static str)> {
        EDGES.iter().filter(|e| e.consumers.contains(&self)).map(|e| (e.service, e.ty)).collect()
    }

    /// Whether the stage sleeps on a futex inbox that `service` rings (`launch.wakeup = "inbox"`):
    /// one of its inputs, not polled, and not the plant's (which keeps its wait set).
    pub fn wakes_on(self, service: &str) -> bool {
        self != Sim && self.input_index(service).is_some() && !POLLED.contains(&(self, service))
    }

    /// Where `service` stands among the stage's [`Component::inputs`] (its bit in an inbox).
    pub fn input_index(self, service: &str) -> Option<usize> {
        self.inputs().iter().position(|(s, _)| *s == service)
    }

    /// The edge of the stage's output named `port` (`sensor` + `wrench` → RAW_WRENCH).
    pub fn output_port(self, port: &str) -> Option<&'static Edge> {
        EDGES.iter().find(|e| e.producer == self && e.port == port)
    }

    /// The edge of the stage's input named `port` (`frame_transform` + `wrench` → RAW_WRENCH).
    pub fn input_port(self, port: &str) -> Option<&'static Edge> {
        EDGES.iter().find(|e| e.consumers.contains(&self) && e.port == port)
    }

    /// (service, message type) of the stage's outputs.
    pub fn outputs(self) -> Vec<(&'static str, &'static str)> {
        EDGES.iter().filter(|e| e.producer == self).map(|e| (e.service, e.ty)).collect()
    }

    /// How the launcher sees a swapped-in generation take over: the service on which its first
    /// message is awaited, and the service on which the gap of the swap is measured (downstream,
    /// where a missing sample shows).
    pub fn swap_witness(self) -> (&'static str, &'static str) {
        match self {
            Sensor => (RAW_WRENCH, CONTACT_STATE),
            FrameTransform => (CONTACT_STATE, CONTACT_STATE),
            Admittance => (FORCE_TWIST, FORCE_TWIST),
            PathTracker => (TRACKING_STATUS, TRACKING_STATUS),
            IkSolver => (JOINT_COMMAND, JOINT_COMMAND),
            _ => (JOINT_STATE, JOINT_STATE),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_service_has_one_producer_and_every_input_a_producer() {
        for (i, e) in EDGES.iter().enumerate() {
            assert!(EDGES[..i].iter().all(|o| o.service != e.service), "{} listed twice", e.service);
            // What it is seen by is monitored, and published by the same stage.
            let by = edge(e.seen_as).expect("seen_as is a service");
            assert!(by.monitored() && by.producer == e.producer, "{} seen as {}", e.service, e.seen_as);
        }
        for s in Component::ALL {
            for (service, ty) in s.inputs() {
                let producers: Vec<_> =
                    Component::ALL.iter().filter(|p| p.outputs().contains(&(service, ty))).collect();
                assert_eq!(producers.len(), 1, "{}: input {service}", s.name());
            }
        }
    }

    #[test]
    fn the_derived_lists_are_the_graphs() {
        // Orders that the statistics and replay depend on.
        assert_eq!(Component::FrameTransform.inputs(), vec![(JOINT_STATE, "JointState"), (RAW_WRENCH, "RawWrench")]);
        assert_eq!(
            Component::IkSolver.inputs().iter().map(|i| i.0).collect::<Vec<_>>(),
            vec![JOINT_STATE, FORCE_TWIST, MOTION_TWIST]
        );
        assert_eq!(
            Component::ActuatorBridge.inputs().iter().map(|i| i.0).collect::<Vec<_>>(),
            vec![SIM_JOINT_STATE, JOINT_COMMAND]
        );
        assert_eq!(
            Component::Sim.outputs().iter().map(|i| i.0).collect::<Vec<_>>(),
            vec![SIM_JOINT_STATE, SIM_TRUE_WRENCH, SIM_TRUTH]
        );
        let m: Vec<_> = monitored().collect();
        assert_eq!(m.len(), 8);
        for s in Component::ALL.iter().filter(|s| **s != Sim) {
            let (first, gap) = s.swap_witness();
            assert!(edge(first).is_some_and(|e| e.monitored()) && edge(gap).is_some_and(|e| e.monitored()));
        }
        assert!(Component::Recorder.inputs().is_empty() && Component::Recorder.outputs().is_empty());
    }
}
