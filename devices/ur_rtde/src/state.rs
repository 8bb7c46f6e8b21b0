//! The controller's state codes as the RTDE output fields carry them (RTDE Guide, "Field names
//! and associated types": `robot_mode`, `safety_mode`, `runtime_state`), named for messages.

/// `robot_mode` (INT32).
pub const ROBOT_MODES: [(i32, &str); 10] = [
    (-1, "no controller"),
    (0, "disconnected"),
    (1, "confirm safety"),
    (2, "booting"),
    (3, "power off"),
    (4, "power on"),
    (5, "idle"),
    (6, "backdrive"),
    (7, "running"),
    (8, "updating firmware"),
];
pub const ROBOT_MODE_RUNNING: i32 = 7;

/// `safety_mode` (INT32).
pub const SAFETY_MODES: [(i32, &str); 13] = [
    (1, "normal"),
    (2, "reduced"),
    (3, "protective stop"),
    (4, "recovery"),
    (5, "safeguard stop"),
    (6, "system emergency stop"),
    (7, "robot emergency stop"),
    (8, "violation"),
    (9, "fault"),
    (10, "validate joint id"),
    (11, "undefined safety mode"),
    (12, "automatic mode safeguard stop"),
    (13, "system three position enabling stop"),
];
pub const SAFETY_NORMAL: i32 = 1;
pub const SAFETY_REDUCED: i32 = 2;
pub const SAFETY_PROTECTIVE_STOP: i32 = 3;

/// `runtime_state` (UINT32): the program's state.
pub const RUNTIME_STATES: [(u32, &str); 6] =
    [(0, "stopping"), (1, "stopped"), (2, "playing"), (3, "pausing"), (4, "paused"), (5, "resuming")];
pub const RUNTIME_PLAYING: u32 = 2;

fn named<T: PartialEq + std::fmt::Display + Copy>(table: &[(T, &str)], v: T) -> String {
    table.iter().find(|(k, _)| *k == v).map_or_else(|| format!("unknown ({v})"), |(_, n)| n.to_string())
}

pub fn robot_mode(v: i32) -> String {
    named(&ROBOT_MODES, v)
}

pub fn safety_mode(v: i32) -> String {
    named(&SAFETY_MODES, v)
}

pub fn runtime_state(v: u32) -> String {
    named(&RUNTIME_STATES, v)
}

/// Whether the arm may move in this safety mode (normal or reduced); any stop, fault or
/// violation ends a run, and the bridge never restarts motion after one by itself.
pub fn may_move(safety: i32) -> bool {
    safety == SAFETY_NORMAL || safety == SAFETY_REDUCED
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_named_and_stops_stop() {
        assert_eq!(robot_mode(ROBOT_MODE_RUNNING), "running");
        assert_eq!(safety_mode(SAFETY_PROTECTIVE_STOP), "protective stop");
        assert_eq!(safety_mode(42), "unknown (42)");
        assert_eq!(runtime_state(RUNTIME_PLAYING), "playing");
        assert!(may_move(1) && may_move(2));
        assert!((3..=13).all(|s| !may_move(s)));
    }
}
