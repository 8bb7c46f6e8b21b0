//! The messages the cabwipe stages exchange, and the names of the services that carry them.
//!
//! Data only, no logic: every type is `#[repr(C)]`, fixed-size (no heap), `Copy`, and derives
//! iceoryx2's `ZeroCopySend` with a versioned type name (`cabwipe/v1/...`), so that a publisher and
//! a subscriber built from different versions of this crate refuse to connect instead of
//! misreading each other. Change a layout → bump the version in its type name.
//!
//! Every message starts with a [`Header`]: its own sequence number, the generation of the
//! publisher that sent it, and the sequence number and timestamp of the *sensor sample it
//! descends from*, so latency from sample to command and causality can be traced through the
//! graph. Each output also names the sequence numbers of the inputs it was computed from.
//!
//! Units are SI (m, s, N, N·m, rad). Frames as in the paper: G (base), N (flange), F (sensor),
//! S (contact), P (pattern plane). Wrenches and twists are `[x, y, z, rx, ry, rz]`: force/linear
//! first, then torque/angular. Quaternions are `[x, y, z, w]`.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Capacity of the joint arrays; the number of valid entries is the message's `count`.
pub const MAX_JOINTS: usize = 16;
const _: () = assert!(MAX_JOINTS >= 8, "joint arrays must hold at least 8 joints");

/// Common header of every message.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/Header")]
pub struct Header {
    /// Sequence number of this message on its service, from 0, per publisher generation.
    pub seq: u64,
    /// Sequence number of the sensor sample this message descends from.
    pub source_seq: u64,
    /// Timestamp (ns) of the sensor sample this message descends from. In a simulation this is
    /// simulated time; on a robot, the sensor's acquisition time (CLOCK_MONOTONIC).
    pub source_stamp_ns: u64,
    /// CLOCK_MONOTONIC time (ns) at which the sensor stage acquired that sample; copied down
    /// the graph so that any stage can measure the latency from sample to here.
    pub origin_wall_ns: u64,
    /// Generation of the publishing process (incremented on each restart or swap).
    pub generation: u32,
    pub _reserved: u32,
}

impl Header {
    /// The header of a message numbered `seq` by a publisher of `generation`, descending from
    /// the message whose header is `from` (its sensor-sample lineage is copied).
    pub const fn descend(seq: u64, generation: u32, from: &Header) -> Header {
        Header {
            seq,
            source_seq: from.source_seq,
            source_stamp_ns: from.source_stamp_ns,
            origin_wall_ns: from.origin_wall_ns,
            generation,
            _reserved: 0,
        }
    }
}

/// Messages with a [`Header`].
pub trait HasHeader {
    fn header(&self) -> &Header;
    /// For publishers that write the lineage themselves (the SDK's outputs).
    fn header_mut(&mut self) -> &mut Header;
}

/// What a stage must not see twice, or out of order: while two publishers of one service
/// overlap (a swap: the replacement publishes before the old one stops) or after a restart.
/// A message is dropped when it comes from an older publisher generation than one already
/// accepted, or does not descend from a newer sensor sample than the last one accepted.
#[derive(Debug, Clone, Default)]
pub struct Freshness {
    newest_generation: u32,
    last_sample: Option<u64>,
    /// Messages dropped as duplicates or stale.
    pub dropped: u64,
}

impl Freshness {
    pub fn accept(&mut self, h: &Header) -> bool {
        if h.generation < self.newest_generation || self.last_sample.is_some_and(|s| h.source_seq <= s) {
            self.dropped += 1;
            return false;
        }
        self.newest_generation = h.generation;
        self.last_sample = Some(h.source_seq);
        true
    }
}

/// Raw wrench as measured by the F/T sensor, in frame F: the wrench the environment and the tool
/// exert on the sensor, `[fx, fy, fz, tx, ty, tz]` (N, N·m).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/RawWrench")]
pub struct RawWrench {
    pub header: Header,
    pub wrench: [f64; 6],
}

/// Measured joint positions and velocities of the arm's chain, in chain order.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/JointState")]
pub struct JointState {
    pub header: Header,
    /// Timestamp (ns) at which the joints were read.
    pub stamp_ns: u64,
    /// Number of valid joints.
    pub count: u32,
    pub _reserved: u32,
    pub position: [f64; MAX_JOINTS],
    pub velocity: [f64; MAX_JOINTS],
}

/// Joint velocity command (rad/s or m/s), in chain order.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/JointVelocityCommand")]
pub struct JointVelocityCommand {
    pub header: Header,
    /// `seq` of the joint state, force twist and motion twist this command was computed from.
    pub joint_state_seq: u64,
    pub force_twist_seq: u64,
    pub motion_twist_seq: u64,
    pub count: u32,
    /// `COMMAND_*` bits: how the command was limited on its way.
    pub limited: u32,
    pub velocity: [f64; MAX_JOINTS],
}

/// [`JointVelocityCommand::limited`]: the IK scaled the command down to a velocity limit.
pub const COMMAND_LIMITED_VELOCITY: u32 = 1;
/// The IK held a joint at a position limit.
pub const COMMAND_LIMITED_POSITION: u32 = 2;
/// The actuator bridge's watchdog zero-velocity command (not computed by the controller).
pub const COMMAND_WATCHDOG_STOP: u32 = 4;
/// With [`COMMAND_WATCHDOG_STOP`]: the stop came from the bridge's wall-clock deadline (no
/// command for the watchdog time), not from counting robot cycles — it depends on timing, not on
/// the data, so replay does not expect to reproduce it.
pub const COMMAND_DEADLINE_STOP: u32 = 8;

/// Contact state from frame_transform: the wrench moved to the contact frame S and the pose of S
/// in G.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/ContactState")]
pub struct ContactState {
    pub header: Header,
    /// `seq` of the raw wrench and of the joint state used.
    pub wrench_seq: u64,
    pub joint_state_seq: u64,
    /// Wrench at the contact point, in S, tool weight and bias compensated.
    pub wrench_s: [f64; 6],
    /// Contact point position in G.
    pub position_g: [f64; 3],
    /// Orientation of S in G, quaternion `[x, y, z, w]`.
    pub orientation_g: [f64; 4],
    /// The sensor bias (F frame) that was subtracted: the tare's result. A restarted
    /// frame_transform resumes from it instead of taring again in contact.
    pub bias_f: [f64; 6],
    /// `CONTACT_FLAG_*` bits.
    pub flags: u32,
    pub _reserved: u32,
}

/// [`ContactState::flags`]: the sensor bias has been tared; the wrench is usable.
pub const CONTACT_FLAG_TARED: u32 = 1;

/// S-frame twist from the admittance stage (eq. 3–4).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/ForceTwist")]
pub struct ForceTwist {
    pub header: Header,
    pub contact_seq: u64,
    /// `[vx, vy, vz, wx, wy, wz]` in S.
    pub twist: [f64; 6],
}

/// S-frame twist from the path tracker (eq. 10–15), with the task selection Ω it wants.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/MotionTwist")]
pub struct MotionTwist {
    pub header: Header,
    pub contact_seq: u64,
    /// `[vx, vy, vz, wx, wy, wz]` in S.
    pub twist: [f64; 6],
    /// Diagonal of Ω (eq. 1): 1 = the axis follows this motion twist, 0 = the force twist.
    /// The paper's wiping selection is `[1, 1, 0, 0, 0, 1]`; the approach, retract and stop
    /// phases use all ones.
    pub selection: [f64; 6],
    /// One of the `PHASE_*` constants.
    pub phase: u32,
    pub _reserved: u32,
}

/// Path tracker status: phase, progress and tracking error in the plane P.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/TrackingStatus")]
pub struct TrackingStatus {
    pub header: Header,
    pub contact_seq: u64,
    pub phase: u32,
    /// Why the run was abandoned (`FAULT_*`), 0 when it was not.
    pub fault: u32,
    /// Arc length θ̂ of the closest point of the path (m).
    pub theta_hat: f64,
    /// Total path length (m).
    pub path_length: f64,
    /// ε: distance in P between the projected contact point and the closest path point (m).
    pub tracking_error: f64,
    /// Projected contact point ᴾx and closest path point p̂, in P coordinates (m).
    pub projected: [f64; 2],
    pub closest: [f64; 2],
}

/// Ground truth from the sim plant, one per sample — for metrics only; no controller stage
/// subscribes to it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/SimTruth")]
pub struct SimTruth {
    pub header: Header,
    /// Total normal contact force (N).
    pub normal_force: f64,
    /// Outward surface normal at the centre of pressure, and the tool axis (S z), in G.
    pub surface_normal: [f64; 3],
    pub tool_axis: [f64; 3],
    /// Physics steps in which a joint hit a hard stop, and the largest |q̇| / limit so far.
    pub limit_hits: u64,
    pub max_velocity_ratio: f64,
    /// Control cycles whose joint command had not reached the plant by the next sample.
    pub missed_cycles: u64,
    /// The pad's contact points on the surface (G), `contact_count` of them.
    pub contact_count: u32,
    pub _reserved: u32,
    pub contact_points: [[f64; 3]; MAX_CONTACT_POINTS],
}

/// Capacity of [`SimTruth::contact_points`].
pub const MAX_CONTACT_POINTS: usize = 256;

impl Default for SimTruth {
    fn default() -> Self {
        SimTruth {
            header: Header::default(),
            normal_force: 0.0,
            surface_normal: [0.0; 3],
            tool_axis: [0.0; 3],
            limit_hits: 0,
            max_velocity_ratio: 0.0,
            missed_cycles: 0,
            contact_count: 0,
            _reserved: 0,
            contact_points: [[0.0; 3]; MAX_CONTACT_POINTS],
        }
    }
}

/// Per-command report of the actuator bridge: what it did with the command, and how long the
/// command took from its sensor sample to here.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/ActuatorStatus")]
pub struct ActuatorStatus {
    pub header: Header,
    /// `seq` of the command this reports on.
    pub command_seq: u64,
    /// Sensor sample → command arriving at the bridge (ns).
    pub latency_ns: u64,
    /// Commands rejected, joint commands clamped, cycles stopped by the watchdog, so far.
    pub rejected: u64,
    pub clamped: u64,
    pub watchdog_cycles: u64,
}

/// In a lockstep graph (`launch --lockstep`), a component's word to the sim plant: that plant
/// sample `header.source_seq` gets nothing from it ([`SKIP_NO_OUTPUT`]: it consumed the sample
/// and had nothing to publish — rejected it, or is still taring), or that its ports are open
/// ([`SKIP_READY`]; from a restarted component, `header.generation > 0`, whatever sample it held
/// is lost). The lockstep plant waits for these instead of for a wall-clock give-up, so that a
/// lockstep run depends on the data only.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/SampleSkipped")]
pub struct SampleSkipped {
    pub header: Header,
    /// The component's name, NUL-padded.
    pub component: [u8; 32],
    /// [`SKIP_NO_OUTPUT`] or [`SKIP_READY`].
    pub reason: u32,
    pub _reserved: u32,
}

/// [`SampleSkipped::reason`]: the component consumed the sample and published nothing for it.
pub const SKIP_NO_OUTPUT: u32 = 0;
/// [`SampleSkipped::reason`]: the component's ports are open (it has started, or restarted).
pub const SKIP_READY: u32 = 1;

/// Tracker phases carried in [`MotionTwist::phase`] and [`TrackingStatus::phase`].
pub const PHASE_APPROACH: u32 = 0;
pub const PHASE_WIPING: u32 = 1;
pub const PHASE_RETRACT: u32 = 2;
pub const PHASE_DONE: u32 = 3;
/// Wiping paused by the force safety limit (retracting until contact is back in range).
pub const PHASE_PAUSED: u32 = 4;
/// The run was abandoned (e.g. the approach found no surface within its maximum travel).
pub const PHASE_ABORTED: u32 = 5;

/// [`TrackingStatus::fault`]: the tracking error exceeded its limit.
pub const FAULT_TRACKING_ERROR: u32 = 1;
/// Contact was lost for longer than the timeout while wiping.
pub const FAULT_CONTACT_LOST: u32 = 2;
/// The tool tilted further from its approach direction than allowed.
pub const FAULT_TILT: u32 = 3;
/// The approach travelled its maximum distance without finding the surface.
pub const FAULT_NO_SURFACE: u32 = 4;
/// While in contact, θ̂ did not advance by `stall_distance` within `stall_timeout_s` (the arm
/// cannot follow the pattern there: a joint limit, a singularity, an obstacle).
pub const FAULT_STALLED: u32 = 5;

/// Human-readable name of a fault value.
pub fn fault_name(fault: u32) -> &'static str {
    match fault {
        0 => "none",
        FAULT_TRACKING_ERROR => "tracking error over its limit",
        FAULT_CONTACT_LOST => "contact lost",
        FAULT_TILT => "tool tilted over its limit",
        FAULT_NO_SURFACE => "no surface within the approach travel",
        FAULT_STALLED => "pattern stalled: the tool stopped advancing along the pattern",
        _ => "unknown",
    }
}

/// Human-readable name of a phase value.
pub fn phase_name(phase: u32) -> &'static str {
    match phase {
        PHASE_APPROACH => "approach",
        PHASE_WIPING => "wiping",
        PHASE_RETRACT => "retract",
        PHASE_DONE => "done",
        PHASE_PAUSED => "paused",
        PHASE_ABORTED => "aborted",
        _ => "unknown",
    }
}

impl Default for JointState {
    fn default() -> Self {
        Self {
            header: Header::default(),
            stamp_ns: 0,
            count: 0,
            _reserved: 0,
            position: [0.0; MAX_JOINTS],
            velocity: [0.0; MAX_JOINTS],
        }
    }
}

impl Default for JointVelocityCommand {
    fn default() -> Self {
        Self {
            header: Header::default(),
            joint_state_seq: 0,
            force_twist_seq: 0,
            motion_twist_seq: 0,
            count: 0,
            limited: 0,
            velocity: [0.0; MAX_JOINTS],
        }
    }
}

macro_rules! has_header {
    ($($t:ty),*) => {$(
        impl HasHeader for $t {
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    )*};
}
has_header!(
    RawWrench,
    JointState,
    JointVelocityCommand,
    ContactState,
    ForceTwist,
    MotionTwist,
    TrackingStatus,
    SimTruth,
    ActuatorStatus,
    ComponentStats,
    SampleSkipped
);

/// Inputs of one component whose arrival latency [`ComponentStats`] reports.
pub const STATS_INPUTS: usize = 3;

/// A component's own account, published about once a second and when it stops: how many inputs
/// it rejected (non-finite, out of range, wrong size) and dropped (duplicate or stale, see
/// [`Freshness`]), its CPU time, and per input the latency from the sensor sample to the
/// message's arrival here.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/ComponentStats")]
pub struct ComponentStats {
    pub header: Header,
    /// The component's name, NUL-padded.
    pub component: [u8; 32],
    pub rejected: u64,
    pub dropped: u64,
    /// User + system CPU time of the process so far (ns).
    pub cpu_ns: u64,
    /// Messages taken per input, and the latency percentiles (p50, p99, p99.9, max; ns) of their
    /// arrival after the sensor sample they descend from.
    pub input_count: [u64; STATS_INPUTS],
    pub input_latency_ns: [[u64; 4]; STATS_INPUTS],
    /// A device backend's own counters (names: [`NETFT_CLIENT_COUNTERS`],
    /// [`NETFT_EMULATOR_COUNTERS`], [`DYNAMIXEL_CLIENT_COUNTERS`],
    /// [`DYNAMIXEL_EMULATOR_COUNTERS`], [`UR_CLIENT_COUNTERS`], [`UR_EMULATOR_COUNTERS`],
    /// [`BAXTER_CLIENT_COUNTERS`], [`BAXTER_EMULATOR_COUNTERS`]); zeros
    /// for the others.
    pub device: [u64; DEVICE_COUNTERS],
    /// 1 in the last message, sent as the component stops.
    pub last: u32,
    /// Heap calls of the process so far, modulo 2³² (0 where no counting allocator is installed,
    /// as in the SDK's nodes).
    pub allocations: u32,
}

/// The gateway's counters in its component account (`ComponentStats::device`): exported,
/// imported, dropped stale, dropped unsynced, dropped overrun, the peers (see [`gateway_counter::peers_word`]),
/// the clock offset to the first other host (signed ns, two's complement) and its round trip.
mod device_counters;
pub use device_counters::*;
pub mod node;

pub mod gateway_counter {
    pub const EXPORTED: usize = 0;
    pub const IMPORTED: usize = 1;
    pub const STALE: usize = 2;
    pub const UNSYNCED: usize = 3;
    pub const OVERRUN: usize = 4;
    pub const PEERS: usize = 5;
    pub const OFFSET: usize = 6;
    pub const RTT: usize = 7;

    /// Times another host left (low 32 bits) and hosts away now (high 32 bits), in one counter.
    pub fn peers_word(lost: u64, away: u64) -> u64 {
        (away << 32) | (lost & 0xffff_ffff)
    }

    /// (times lost, away now) from [`peers_word`].
    pub fn peers_of(word: u64) -> (u64, u64) {
        (word & 0xffff_ffff, word >> 32)
    }
}

/// Capacity of the text fields of the launch's control messages (bytes, UTF-8, NUL-padded).
pub const CONTROL_TEXT: usize = 1024;

/// `cabwipe swap` → the launcher: replace a running component (make-before-break).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/SwapRequest")]
pub struct SwapRequest {
    /// The component's name (`sensor`, …), NUL-padded.
    pub component: [u8; 32],
    /// `--backend` (empty: unchanged).
    pub backend: [u8; 32],
    /// `--set key=value` overrides, one per line.
    pub sets: [u8; CONTROL_TEXT],
    /// How long the replacement may take to publish (ms).
    pub timeout_ms: u32,
    pub _reserved: u32,
}

/// The launcher's answer to a [`SwapRequest`], sent when the swap is over.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("cabwipe/v1/SwapResponse")]
pub struct SwapResponse {
    /// 1: the replacement runs and the old process is stopped; 0: nothing changed.
    pub ok: u32,
    pub old_generation: u32,
    pub new_generation: u32,
    pub old_pid: u32,
    pub new_pid: u32,
    /// 1: the request itself was refused as invalid (unknown component, bad override): nothing
    /// was started. The caller's error, not the replacement's.
    pub refused: u32,
    /// Control cycles during the swap without a fresh sample downstream of the component.
    pub gap_cycles: u64,
    /// From the request to the old process being stopped (µs).
    pub duration_us: u64,
    /// Why it failed, or what was done.
    pub message: [u8; CONTROL_TEXT],
}

/// A NUL-padded text field from a string (cut at the capacity, on a character boundary).
pub fn text_field<const N: usize>(s: &str) -> [u8; N] {
    let mut out = [0u8; N];
    let mut n = s.len().min(N);
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    out[..n].copy_from_slice(&s.as_bytes()[..n]);
    out
}

/// The string in a NUL-padded text field.
pub fn field_text(b: &[u8]) -> String {
    let end = b.iter().position(|c| *c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

/// Service names, relative to a graph's own prefix (the runtime prepends it so that two graphs
/// on one machine never see each other's services).
pub mod services {
    /// [`super::RawWrench`] from `sensor`.
    pub const RAW_WRENCH: &str = "wrench/raw";
    /// [`super::JointState`] from `actuator_bridge`.
    pub const JOINT_STATE: &str = "joint/state";
    /// [`super::JointVelocityCommand`] from `ik_solver`.
    pub const JOINT_COMMAND: &str = "joint/command";
    /// [`super::ContactState`] from `frame_transform`.
    pub const CONTACT_STATE: &str = "contact/state";
    /// [`super::ForceTwist`] from `admittance`.
    pub const FORCE_TWIST: &str = "twist/force";
    /// [`super::MotionTwist`] from `path_tracker`.
    pub const MOTION_TWIST: &str = "twist/motion";
    /// [`super::TrackingStatus`] from `path_tracker`.
    pub const TRACKING_STATUS: &str = "tracking/status";
    /// [`super::ActuatorStatus`] from `actuator_bridge`.
    pub const ACTUATOR_STATUS: &str = "actuator/status";
    /// [`super::SimTruth`] from the sim plant (metrics only).
    pub const SIM_TRUTH: &str = "sim/truth";
    /// Sim plant → sensor (sim backend): the noise-free wrench at F, tool weight included
    /// ([`super::RawWrench`]).
    pub const SIM_TRUE_WRENCH: &str = "sim/wrench";
    /// Sim plant → actuator_bridge (sim backend): the simulated joint encoders
    /// ([`super::JointState`]).
    pub const SIM_JOINT_STATE: &str = "sim/joint_state";
    /// actuator_bridge (sim backend) → sim plant: the servo set-points
    /// ([`super::JointVelocityCommand`]).
    pub const SIM_JOINT_COMMAND: &str = "sim/joint_command";
    /// The launcher's control service (request-response: [`super::SwapRequest`] →
    /// [`super::SwapResponse`]).
    pub const CONTROL: &str = "launch/control";
    /// [`super::ComponentStats`] from every component.
    pub const COMPONENT_STATS: &str = "component/stats";
    /// [`super::SampleSkipped`] from every control stage to the sim plant, in lockstep graphs only.
    pub const LOCKSTEP_SKIP: &str = "lockstep/skip";
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_zero_copy<T: ZeroCopySend>() -> &'static str {
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    fn freshness_drops_duplicates_old_generations_and_going_back() {
        let h = |generation, source_seq| Header { generation, source_seq, ..Default::default() };
        let mut f = Freshness::default();
        assert!(f.accept(&h(0, 1)));
        assert!(!f.accept(&h(1, 1)), "the same sample from the replacement: a duplicate");
        assert!(f.accept(&h(1, 2)), "the replacement's next sample");
        assert!(!f.accept(&h(0, 3)), "the old publisher, once the new one was accepted");
        assert!(f.accept(&h(1, 5)), "a gap is not a reason to drop");
        assert!(!f.accept(&h(1, 4)), "out of order");
        assert_eq!(f.dropped, 3);
    }

    #[test]
    fn text_fields_round_trip_and_cut_on_character_boundaries() {
        let t: [u8; 8] = text_field("sensor");
        assert_eq!(field_text(&t), "sensor");
        let t: [u8; 4] = text_field("aé€x");
        assert_eq!(field_text(&t), "aé");
    }

    #[test]
    fn type_names_are_versioned_and_distinct() {
        let names = [
            assert_zero_copy::<RawWrench>(),
            assert_zero_copy::<JointState>(),
            assert_zero_copy::<JointVelocityCommand>(),
            assert_zero_copy::<ContactState>(),
            assert_zero_copy::<ForceTwist>(),
            assert_zero_copy::<MotionTwist>(),
            assert_zero_copy::<TrackingStatus>(),
            assert_zero_copy::<SimTruth>(),
            assert_zero_copy::<ActuatorStatus>(),
        ];
        for (i, n) in names.iter().enumerate() {
            assert!(n.starts_with("cabwipe/v1/"), "{n}");
            assert!(!names[..i].contains(n));
        }
    }

    #[test]
    fn layouts_have_no_implicit_padding() {
        // Sizes written out from the field lists: a field added without bumping the type name's
        // version, or padding the compiler inserted, changes them.
        assert_eq!(std::mem::size_of::<Header>(), 40);
        let h = std::mem::size_of::<Header>();
        assert_eq!(std::mem::size_of::<RawWrench>(), h + 48);
        assert_eq!(std::mem::size_of::<JointState>(), h + 16 + 2 * 8 * MAX_JOINTS);
        assert_eq!(std::mem::size_of::<JointVelocityCommand>(), h + 24 + 8 + 8 * MAX_JOINTS);
        assert_eq!(std::mem::size_of::<ContactState>(), h + 16 + 48 + 24 + 32 + 48 + 8);
        assert_eq!(std::mem::size_of::<MotionTwist>(), h + 8 + 48 + 48 + 8);
        assert_eq!(std::mem::size_of::<TrackingStatus>(), h + 16 + 24 + 32);
        assert_eq!(std::mem::size_of::<SimTruth>(), h + 8 + 48 + 24 + 8 + 24 * MAX_CONTACT_POINTS);
        assert_eq!(std::mem::size_of::<ActuatorStatus>(), h + 40);
    }
}
