//! The names the launcher gives its children and the children read: environment variables,
//! observer names. One place, so the spawner and the spawned cannot disagree.

/// Environment variable through which the launcher tells every component how many observers
/// the graph has (the Unix-socket publishers send to each).
pub const OBSERVERS_ENV: &str = "CABWIPE_OBSERVERS";

/// The most observers a graph takes (each service then admits as many more subscribers:
/// `cabwipe_runtime::EXTRA_READERS_ENV`).
pub const MAX_OBSERVERS: usize = 16;

/// How many observers this process's graph has.
pub fn observers() -> usize {
    std::env::var(OBSERVERS_ENV).ok().and_then(|v| v.parse().ok()).unwrap_or(0)
}

/// The name of observer `i`: its node's, and its sockets' prefix.
pub fn observer_name(i: usize) -> String {
    format!("observer{i}")
}

/// Environment variable through which the launcher tells the sensor and observer 0 the size of
/// each frame (0 or absent: no stream).
pub const PAYLOAD_ENV: &str = "CABWIPE_PAYLOAD_BYTES";

/// The largest frame `--payload-bytes` takes.
pub const MAX_PAYLOAD_BYTES: usize = 64 << 20;

/// This process's graph's frame size (0: no stream).
pub fn payload_bytes() -> usize {
    std::env::var(PAYLOAD_ENV).ok().and_then(|v| v.parse().ok()).unwrap_or(0)
}

/// The environment variable that names the host a gateway serves (set by `launch --host`).
pub const HOST_ENV: &str = "CABWIPE_HOST";

/// Environment variable carrying a user node's spec as JSON.
pub const NODE_ENV: &str = "CABWIPE_NODE";
