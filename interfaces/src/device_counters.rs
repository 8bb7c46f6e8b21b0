//! The names of each device backend's counters in [`crate::ComponentStats::device`], in order.

/// Capacity of [`crate::ComponentStats::device`].
pub const DEVICE_COUNTERS: usize = 8;
/// [`crate::ComponentStats::device`] of the sensor's `netft` backend: RDT records received, lost
/// (sequence gaps never filled), late (out of order, dropped), duplicates (dropped), with a
/// non-zero status word (rejected), datagrams that are no RDT record, start requests sent.
pub const NETFT_CLIENT_COUNTERS: [&str; 7] =
    ["records", "lost", "late", "duplicates", "bad_status", "malformed", "start_requests"];
/// [`crate::ComponentStats::device`] of the sim plant serving the Net F/T emulator.
pub const NETFT_EMULATOR_COUNTERS: [&str; 6] = ["sent", "dropped", "reordered", "duplicated", "silenced", "requests"];
/// [`crate::ComponentStats::device`] of the actuator bridge's `dynamixel` backend: bus cycles (one read
/// of every servo), instructions sent, status packets that did not come, came damaged, refused
/// the instruction, reported a hardware alarm; reads tried again; X-series servos found stopped
/// by their Bus Watchdog and cleared.
pub const DYNAMIXEL_CLIENT_COUNTERS: [&str; 8] =
    ["cycles", "transactions", "timeouts", "corrupt", "refused", "alarms", "retries", "watchdog_clears"];
/// [`crate::ComponentStats::device`] of the sim plant serving an emulated Dynamixel bus (when it
/// serves no Net F/T box): instruction packets, status packets, damaged instructions, packets
/// at a baud rate the servos do not listen at, status packets corrupted and requests left
/// unanswered on purpose, Bus Watchdog stops, and the longest time from the last instruction to
/// such a stop (µs).
pub const DYNAMIXEL_EMULATOR_COUNTERS: [&str; 8] =
    ["packets", "replies", "bad_packets", "wrong_baud", "corrupted", "silenced", "watchdog_trips", "watchdog_stop_us"];

/// [`crate::ComponentStats::device`] of a `ur_rtde` backend (the actuator bridge, the sensor): RTDE
/// samples received, commands written (the bridge), graph ticks with no fresh sample.
pub const UR_CLIENT_COUNTERS: [&str; 3] = ["samples", "commands", "stale_ticks"];
/// [`crate::ComponentStats::device`] of the sim plant serving an emulated UR controller: RTDE samples
/// sent, skipped (a client not reading), input packages taken, programs started, stops by the
/// program's watchdog, protective stops, the time of the last watchdog stop (from the last new
/// command to the arm at rest, ms), connections dropped (fault).
pub const UR_EMULATOR_COUNTERS: [&str; 8] = [
    "samples",
    "skipped",
    "input_packages",
    "programs",
    "watchdog_stops",
    "protective_stops",
    "watchdog_stop_ms",
    "dropped_connections",
];

/// [`crate::ComponentStats::device`] of the bridge's `baxter` backend: joint states received, commands
/// published, ticks with no new joint state, robot states received.
pub const BAXTER_CLIENT_COUNTERS: [&str; 4] = ["joint_states", "commands", "stale_ticks", "robot_states"];
/// [`crate::ComponentStats::device`] of the sensor's `ros1_wrench` and `ros2_wrench` backends: messages received, ticks with
/// no new message, messages of another `frame_id` (rejected), messages that did not read.
pub const ROS1_WRENCH_CLIENT_COUNTERS: [&str; 4] = ["messages", "stale_ticks", "wrong_frame", "undecodable"];
/// [`crate::ComponentStats::device`] of the sim plant serving an emulated Baxter: joint states and
/// robot states published, commands taken, commands ignored, command timeouts (velocity mode left),
/// position-mode commands taken (a client's hold), and 1 if the limb ended in velocity mode with a
/// non-zero velocity (the arm left moving: never, for a bridge that exits or dies).
/// [`crate::ComponentStats::device`] of the actuator bridge's `ros2` backend: joint states received,
/// commands published (the lockstep notice's number), ticks with no new joint state.
pub const ROS2_CLIENT_COUNTERS: [&str; 3] = ["joint_states", "commands", "stale_ticks"];
/// [`crate::ComponentStats::device`] of the sim plant serving an emulated ros2_control arm: joint
/// states published, commands taken, commands refused (wrong size, not finite), and 1 if the
/// forward controller ended holding a non-zero command (the arm left moving: never, for a bridge
/// that exits or dies, thanks to its zero-velocity guard).
pub const ROS2_EMULATOR_COUNTERS: [&str; 4] = ["joint_states", "commands", "refused", "ended_moving"];
pub const BAXTER_EMULATOR_COUNTERS: [&str; 7] =
    ["joint_states", "states", "commands", "ignored", "timeouts", "position_commands", "ended_moving"];
