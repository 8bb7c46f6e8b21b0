//! Where a process finds an emulated device another process of its graph serves: the device's
//! file in the temporary directory, named after the graph, and the wait for it to appear (the
//! plant starts after the stages in real time).

use anyhow::{bail, Result};
use cabwipe_runtime::Graph;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The rendezvous of an emulated Dynamixel bus: a link to the pty the bus is served on.
pub const DYNAMIXEL_BUS: &str = "dynamixel-bus";

/// The rendezvous of an emulated UR controller: its ports, as `cabwipe_ur_rtde`'s
/// `Addresses::to_text` writes them.
pub const UR_CONTROLLER: &str = "ur-controller";

/// The rendezvous of an emulated Baxter: the URI of the ROS master it is registered with.
pub const BAXTER_MASTER: &str = "baxter-master";

/// The rendezvous of the plant's emulated wrench topic (`[sensor.ros1_wrench] emulate`): the URI
/// of its ROS master.
pub const ROS1_WRENCH_MASTER: &str = "ros1-wrench-master";

/// The rendezvous file of the graph's device `name` (`dynamixel-bus`, `ur-controller`).
pub fn path(graph: &Graph, name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("{}{name}", graph.prefix()))
}

/// Waits (up to 30 s) for an emulated device the plant serves to show at its rendezvous
/// `path`: `found` says what is there, if it is ready.
pub fn wait_for<T>(path: &Path, device: &str, mut found: impl FnMut(&Path) -> Option<T>) -> Result<T> {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(t) = found(path) {
            return Ok(t);
        }
        if t0.elapsed() > Duration::from_secs(30) {
            bail!("the emulated {device} (served by the sim plant) did not appear at {} in 30 s", path.display());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Writes `text` at the graph's rendezvous `name` for the `device` it names (atomically: a reader
/// never sees half of it); returns the file, for the host to remove when it stops.
pub fn write_text(graph: &Graph, name: &str, device: &str, text: &str) -> Result<PathBuf> {
    let link = path(graph, name);
    let tmp = link.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, &link))
        .map_err(|e| anyhow::anyhow!("{device}: cannot write {}: {e}", link.display()))?;
    Ok(link)
}

/// Waits (up to 30 s) for an emulated device's ROS master URI (`http://…`) at the graph's
/// rendezvous `name`.
pub fn wait_for_uri(graph: &Graph, name: &str, device: &str) -> Result<String> {
    wait_for_text(graph, name, device, |t| Some(t.trim().to_string()).filter(|t| t.starts_with("http://")))
}

/// Waits (up to 30 s) for the text at the graph's rendezvous `name` to read as `parse` wants.
pub fn wait_for_text<T>(graph: &Graph, name: &str, device: &str, parse: impl Fn(&str) -> Option<T>) -> Result<T> {
    wait_for(&path(graph, name), device, |p| std::fs::read_to_string(p).ok().as_deref().and_then(&parse))
}
