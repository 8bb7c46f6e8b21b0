//! What a manifest drives and reads: for the arm and the F/T sensor, whether each is the
//! simulation, a recording, a device the sim plant emulates, or real hardware. Decided here once
//! (from the backends and their `emulate` flags), and checked before anything runs:
//!
//! - a real arm must not be force-controlled on simulated, recorded or emulated forces (the real
//!   arm would press on contact it cannot feel) unless `[launch] allow_mixed_sim = true` says it
//!   is a dry run with the arm in the air;
//! - a graph without the sim plant (`[launch.components.sim] enabled = false`) has nothing to
//!   simulate, emulate or pace with: each backend that needs the plant is named with what to
//!   change.

use crate::manifest::{RawManifest, Refusal};

/// Where one side of the cell (the arm, or the F/T sensor) comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// The sim plant's (backend `sim`).
    Sim,
    /// A recorded stream (the sensor's `replay` backend).
    Replay,
    /// A device protocol the sim plant serves (`emulate = true`): the section that says so.
    Emulated(&'static str),
    /// Real hardware: what it is and where, for the user (`the UR controller at ADDRESS`).
    Real(String),
}

impl Source {
    pub fn is_real(&self) -> bool {
        matches!(self, Source::Real(_))
    }

    /// What it is, in a sentence's words.
    pub fn describe(&self) -> String {
        match self {
            Source::Sim => "the simulation".into(),
            Source::Replay => "a recording".into(),
            Source::Emulated(section) => format!("a device the sim plant emulates ([{section}] emulate = true)"),
            Source::Real(what) => what.clone(),
        }
    }
}

/// The arm and the sensor of a manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cell {
    pub arm: Source,
    pub sensor: Source,
}

impl Cell {
    pub fn of(raw: &RawManifest) -> Cell {
        let b = &raw.actuator_bridge;
        let arm = match b.backend.as_str() {
            "dynamixel" => match &b.dynamixel {
                Some(d) if d.emulate => Source::Emulated("actuator_bridge.dynamixel"),
                Some(d) => Source::Real(format!("the Dynamixel bus on {}", d.port)),
                None => Source::Real("a Dynamixel bus".into()),
            },
            "ur_rtde" => match &b.ur_rtde {
                Some(u) if u.emulate => Source::Emulated("actuator_bridge.ur_rtde"),
                Some(u) => Source::Real(format!("the UR controller at {}", u.address)),
                None => Source::Real("a UR controller".into()),
            },
            "baxter" => match &b.baxter {
                Some(x) if x.emulate => Source::Emulated("actuator_bridge.baxter"),
                Some(x) if !x.master_uri.is_empty() => {
                    Source::Real(format!("the Baxter on the ROS master {}", x.master_uri))
                }
                _ => Source::Real("the Baxter on the ROS master of ROS_MASTER_URI".into()),
            },
            "ros2" => match &b.ros2 {
                Some(r) if r.emulate => Source::Emulated("actuator_bridge.ros2"),
                Some(r) => {
                    Source::Real(format!("the ros2_control arm on DDS domain {} ({})", r.domain_id, r.command_topic))
                }
                None => Source::Real("a ros2_control arm".into()),
            },
            _ => Source::Sim,
        };
        let s = &raw.sensor;
        let sensor = match s.backend.as_str() {
            "replay" => Source::Replay,
            "netft" => match &s.netft {
                Some(n) if n.emulate => Source::Emulated("sensor.netft"),
                Some(n) => Source::Real(format!("the Net F/T box at {}", n.address)),
                None => Source::Real("a Net F/T box".into()),
            },
            "ur_rtde" => {
                let own = s.ur_rtde.clone().unwrap_or_default();
                let bridge = b.ur_rtde.as_ref();
                // The same rule the plant serves it by (backend `ur_rtde` here).
                if Emulated::of(raw).ur_sensor {
                    Source::Emulated(if own.emulate { "sensor.ur_rtde" } else { "actuator_bridge.ur_rtde" })
                } else {
                    let at = if own.address.is_empty() { bridge.map(|u| u.address.clone()) } else { Some(own.address) };
                    Source::Real(format!("the UR wrist sensor at {}", at.unwrap_or_default()))
                }
            }
            "ros1_wrench" => {
                let own = s.ros1_wrench.clone().unwrap_or_default();
                if own.emulate {
                    Source::Emulated("sensor.ros1_wrench")
                } else {
                    let master = if own.master_uri.is_empty() { "of ROS_MASTER_URI".into() } else { own.master_uri };
                    Source::Real(format!("the wrench topic {} on the ROS master {master}", own.topic))
                }
            }
            "ros2_wrench" => {
                let own = s.ros2_wrench.clone().unwrap_or_default();
                if own.emulate {
                    Source::Emulated("sensor.ros2_wrench")
                } else {
                    Source::Real(format!("the wrench topic {} on DDS domain {}", own.topic, own.domain_id))
                }
            }
            _ => Source::Sim,
        };
        Cell { arm, sensor }
    }

    /// Whether anything of the cell is real hardware.
    pub fn any_real(&self) -> bool {
        self.arm.is_real() || self.sensor.is_real()
    }
}

/// The devices the sim plant serves in a manifest (their `emulate = true`), decided here once:
/// the plant starts them, the wrappers connect to them, the summary names their counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Emulated {
    /// A Net F/T box (`[sensor.netft] emulate`).
    pub netft: bool,
    /// A Dynamixel bus (`[actuator_bridge.dynamixel] emulate`).
    pub dynamixel: bool,
    /// A UR controller the bridge drives (backend `ur_rtde`, `[actuator_bridge.ur_rtde] emulate`).
    pub ur_arm: bool,
    /// A Baxter on a ROS master (backend `baxter`, `[actuator_bridge.baxter] emulate`).
    pub baxter: bool,
    /// A ros2_control arm on DDS (backend `ros2`, `[actuator_bridge.ros2] emulate`).
    pub ros2: bool,
    /// A UR controller the sensor reads: its own `emulate`, or the bridge's emulated controller
    /// when the `ur_rtde` sensor names no address of its own.
    pub ur_sensor: bool,
}

impl Emulated {
    pub fn of(raw: &RawManifest) -> Emulated {
        let bridge = raw.actuator_bridge.ur_rtde.as_ref();
        let wrist = raw.sensor.ur_rtde.as_ref();
        Emulated {
            netft: raw.sensor.netft.as_ref().is_some_and(|n| n.emulate),
            dynamixel: raw.actuator_bridge.dynamixel.as_ref().is_some_and(|d| d.emulate),
            ur_arm: raw.actuator_bridge.backend == "ur_rtde" && bridge.is_some_and(|b| b.emulate),
            baxter: raw.actuator_bridge.backend == "baxter"
                && raw.actuator_bridge.baxter.as_ref().is_some_and(|b| b.emulate),
            ros2: raw.actuator_bridge.backend == "ros2" && raw.actuator_bridge.ros2.as_ref().is_some_and(|b| b.emulate),
            ur_sensor: wrist.is_some_and(|s| s.emulate)
                || (raw.sensor.backend == "ur_rtde"
                    && wrist.is_none_or(|s| s.address.is_empty())
                    && bridge.is_some_and(|b| b.emulate)),
        }
    }

    /// Whether the plant serves a UR controller (for the bridge, the sensor or both).
    pub fn ur(&self) -> bool {
        self.ur_arm || self.ur_sensor
    }
}

/// Whether the manifest's graph has the sim plant.
pub fn sim_enabled(raw: &RawManifest) -> bool {
    raw.launch.components.get("sim").is_none_or(|c| c.enabled)
}

/// The checks of a real cell and of a graph without the plant (see the module's text).
pub fn check(raw: &RawManifest) -> Result<(), Refusal> {
    let cell = Cell::of(raw);
    if cell.arm.is_real() && !cell.sensor.is_real() && !raw.launch.allow_mixed_sim {
        return Err((
            "sensor",
            "backend",
            format!(
                "the actuator bridge drives real hardware ({}) but the forces would come from {}: the real arm \
                 would be force-controlled on contact it cannot feel. Give the sensor its real backend \
                 ([sensor] backend = \"netft\" with [sensor.netft] address, \"ur_rtde\", \"ros1_wrench\" or \"ros2_wrench\"), or, for a dry run \
                 with the arm in the air, set [launch] allow_mixed_sim = true",
                cell.arm.describe(),
                cell.sensor.describe()
            ),
        ));
    }
    if !sim_enabled(raw) {
        without_plant(raw, &cell)?;
    }
    Ok(())
}

/// A graph without the sim plant: every backend must be real hardware on its own clock.
fn without_plant(raw: &RawManifest, cell: &Cell) -> Result<(), Refusal> {
    const OFF: &str = "the sim plant is disabled ([launch.components.sim] enabled = false)";
    match &cell.arm {
        Source::Sim => {
            return Err((
                "actuator_bridge",
                "backend",
                format!(
                    "`{}` drives the sim plant's joints, and {OFF}: set backend = \"dynamixel\", \"ur_rtde\" \
                     \"baxter\" or \"ros2\" with its table (README, \"Connecting hardware\"), or enable the plant",
                    raw.actuator_bridge.backend
                ),
            ))
        }
        Source::Emulated(section) => {
            let key = if section.ends_with("dynamixel") {
                "port"
            } else if section.ends_with("baxter") || section.ends_with("ros1_wrench") {
                "master_uri"
            } else if section.ends_with("ros2") {
                "domain_id"
            } else {
                "address"
            };
            return Err((
                section,
                "emulate",
                format!("the sim plant serves the emulated device, and {OFF}: remove `emulate` and set `{key}` to the real device's"),
            ));
        }
        _ => {}
    }
    match &cell.sensor {
        Source::Sim | Source::Replay => {
            return Err((
                "sensor",
                "backend",
                format!(
                    "`{}` reads {} on the sim plant's clock, and {OFF}: a graph without the plant needs a real \
                     sensor backend ([sensor] backend = \"netft\" with [sensor.netft] address and pace = \"device\", \
                     \"ur_rtde\", or \"ros1_wrench\" / \"ros2_wrench\" with its table's pace = \"device\")",
                    raw.sensor.backend,
                    if cell.sensor == Source::Replay { "a recording" } else { "the simulated sensor" }
                ),
            ))
        }
        Source::Emulated(section) => {
            let key = if section.ends_with("ros1_wrench") {
                "master_uri"
            } else if section.ends_with("ros2_wrench") {
                "domain_id"
            } else {
                "address"
            };
            return Err((
                section,
                "emulate",
                format!("the sim plant serves the emulated device, and {OFF}: remove `emulate` and set `{key}` to the real device's"),
            ));
        }
        Source::Real(_) => {}
    }
    let b = &raw.actuator_bridge;
    let arm_pace = match b.backend.as_str() {
        "dynamixel" => b.dynamixel.as_ref().map(|d| ("actuator_bridge.dynamixel", d.pace.as_str())),
        "baxter" => b.baxter.as_ref().map(|x| ("actuator_bridge.baxter", x.pace.as_str())),
        "ros2" => b.ros2.as_ref().map(|x| ("actuator_bridge.ros2", x.pace.as_str())),
        _ => b.ur_rtde.as_ref().map(|u| ("actuator_bridge.ur_rtde", u.pace.as_str())),
    };
    let s = &raw.sensor;
    let sensor_pace = match s.backend.as_str() {
        "netft" => s.netft.as_ref().map(|n| ("sensor.netft", n.pace.as_str())),
        "ros1_wrench" => Some(("sensor.ros1_wrench", s.ros1_wrench.as_ref().map_or("graph", |r| r.pace.as_str()))),
        "ros2_wrench" => Some(("sensor.ros2_wrench", s.ros2_wrench.as_ref().map_or("graph", |r| r.pace.as_str()))),
        _ => Some(("sensor.ur_rtde", s.ur_rtde.as_ref().map_or("graph", |u| u.pace.as_str()))),
    };
    for (section, pace) in [arm_pace, sensor_pace].into_iter().flatten() {
        if pace != "device" {
            return Err((
                section,
                "pace",
                format!(
                    "`{pace}`: the sim plant's clock paces it, and {OFF}: set pace = \"device\" in [{section}] (the \
                     device's own clock at the control rate)"
                ),
            ));
        }
    }
    Ok(())
}

/// Before a launch whose arm is real hardware (and runs here): refuses `--lockstep` (the
/// device runs on its own clock), shows what is about to move and with what limits, and waits for
/// Enter on a terminal — unless `yes`. Without a terminal and without `yes` it refuses: a script
/// must say so.
pub fn confirm(m: &crate::manifest::Manifest, lockstep: bool, yes: bool, local_bridge: bool) -> anyhow::Result<()> {
    use std::io::{BufRead, IsTerminal, Write};
    let cell = Cell::of(&m.raw);
    if !cell.any_real() {
        return Ok(());
    }
    if lockstep {
        anyhow::bail!(
            "--lockstep steps the sim plant's clock, and this graph has real hardware (arm: {}; sensor: {}), which runs on its own: run it without --lockstep",
            cell.arm.describe(),
            cell.sensor.describe()
        );
    }
    if !(cell.arm.is_real() && local_bridge) {
        return Ok(());
    }
    let r = &m.raw;
    let t = &r.path_tracker;
    let mut err = std::io::stderr().lock();
    let _ = writeln!(
        err,
        "cabwipe launch: about to drive REAL hardware\n  arm:    {}\n  sensor: {}\n  press with {} N (admittance.fz), pause above {} N (path_tracker.max_force); wipe at {} m/s (cv), approach at {} m/s\n  the bridge's watchdog stops the arm after {} cycles without a command\n  keep the emergency stop in reach; start with the pattern clear of the surface and low speeds (--first-contact halves them)",
        cell.arm.describe(),
        cell.sensor.describe(),
        -r.admittance.setpoint_wrench()[2],
        t.max_force,
        t.cv,
        t.approach_speed,
        r.actuator_bridge.watchdog_cycles
    );
    if r.launch.allow_mixed_sim {
        let _ = writeln!(err, "  [launch] allow_mixed_sim = true: a dry run — keep the arm in the air");
    }
    if yes {
        return Ok(());
    }
    let stdin = std::io::stdin();
    if !stdin.is_terminal() {
        anyhow::bail!(
            "{} drives real hardware ({}) and standard input is not a terminal: pass --yes to start it from a script",
            m.path.display(),
            cell.arm.describe()
        );
    }
    let _ = write!(err, "Press Enter to start, Ctrl-C to abort: ");
    let _ = err.flush();
    let mut line = String::new();
    match stdin.lock().read_line(&mut line) {
        Ok(n) if n > 0 => Ok(()),
        _ => anyhow::bail!("not started: no answer on standard input"),
    }
}

/// The tolerance of frame_transform's start-up sign check, when it runs (`[frame_transform]
/// weight_check`; unset: on for the real-device backends whose readings carry the tool's weight —
/// a Net F/T box that does not zero itself, a ROS wrench topic — off for the simulation, a
/// replay and a UR's wrist sensor, whose controller takes the payload out).
pub fn weight_check(raw: &RawManifest) -> Option<f64> {
    let on = raw.frame_transform.weight_check.unwrap_or_else(|| match raw.sensor.backend.as_str() {
        "netft" => !raw.sensor.netft.as_ref().is_some_and(|n| n.box_bias),
        "ros1_wrench" | "ros2_wrench" => true,
        _ => false,
    });
    on.then_some(raw.frame_transform.weight_check_tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(text: &str) -> RawManifest {
        let base = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../launch/examples/ur5_tilted_plane.toml"
        ))
        .unwrap();
        toml::from_str(&format!("{base}\n{text}")).unwrap()
    }

    fn with(from: &str, to: &str) -> RawManifest {
        let base = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../launch/examples/ur5_tilted_plane.toml"
        ))
        .unwrap();
        assert!(base.contains(from), "{from}");
        toml::from_str(&base.replacen(from, to, 1)).unwrap()
    }

    #[test]
    fn the_sign_check_runs_where_the_reading_carries_the_tools_weight() {
        let mut r = raw("");
        assert_eq!(weight_check(&r), None, "the simulated sensor");
        r.sensor.backend = "ur_rtde".into();
        assert_eq!(weight_check(&r), None, "a UR's wrist sensor: the controller takes the payload out");
        for b in ["ros1_wrench", "ros2_wrench"] {
            r.sensor.backend = b.into();
            assert_eq!(weight_check(&r), Some(1.0), "{b}");
        }
        r.sensor.backend = "netft".into();
        r.sensor.netft = Some(toml::from_str("address = \"192.168.1.1\"").unwrap());
        assert_eq!(weight_check(&r), Some(1.0));
        r.sensor.netft = Some(toml::from_str("address = \"192.168.1.1\"\nbox_bias = true").unwrap());
        assert_eq!(weight_check(&r), None, "a box that zeroes itself, the weight with it");
        r.frame_transform.weight_check = Some(true);
        r.frame_transform.weight_check_tolerance = 0.5;
        assert_eq!(weight_check(&r), Some(0.5), "asked for");
        r.sensor.netft = None;
        r.frame_transform.weight_check = Some(false);
        assert_eq!(weight_check(&r), None, "the override");
    }

    #[test]
    fn the_shipped_emulated_cell_is_not_real() {
        let r = raw("");
        let c = Cell::of(&r);
        assert_eq!(c.arm, Source::Emulated("actuator_bridge.ur_rtde"));
        assert_eq!(c.sensor, Source::Sim);
        assert!(!c.any_real());
        assert_eq!(check(&r), Ok(()));
    }

    #[test]
    fn a_real_arm_on_simulated_forces_is_refused_unless_asked_for() {
        let r = with("\nemulate = true\n", "\naddress = \"127.0.0.2\"\n");
        assert_eq!(Cell::of(&r).arm, Source::Real("the UR controller at 127.0.0.2".into()));
        let (section, key, why) = check(&r).unwrap_err();
        assert_eq!((section, key), ("sensor", "backend"));
        assert!(why.contains("the UR controller at 127.0.0.2") && why.contains("the simulation"), "{why}");
        assert!(why.contains("allow_mixed_sim"), "{why}");
        let mut dry = r.clone();
        dry.launch.allow_mixed_sim = true;
        assert_eq!(check(&dry), Ok(()));
        // The wrist sensor of that same (real) controller is real too.
        let wrist = with("\nemulate = true\n", "\naddress = \"127.0.0.2\"\n");
        let mut wrist = wrist;
        wrist.sensor.backend = "ur_rtde".into();
        assert_eq!(Cell::of(&wrist).sensor, Source::Real("the UR wrist sensor at 127.0.0.2".into()));
        assert_eq!(check(&wrist), Ok(()));
    }

    #[test]
    fn a_graph_without_the_plant_names_each_backend_that_needs_it() {
        let off = "\n[launch.components.sim]\nenabled = false\n";
        // Emulated arm first.
        let (s, k, why) = check(&raw(off)).unwrap_err();
        assert_eq!((s, k), ("actuator_bridge.ur_rtde", "emulate"), "{why}");
        assert!(why.contains("address") && why.contains("enabled = false"), "{why}");
        // A real arm and the simulated sensor (allowed as mixed, but there is no plant).
        let mut r = with("\nemulate = true\n", "\naddress = \"127.0.0.2\"\n");
        r.launch.allow_mixed_sim = true;
        r.launch.components.insert("sim".into(), toml::from_str("enabled = false").unwrap());
        let (s, _, why) = check(&r).unwrap_err();
        assert_eq!(s, "sensor", "{why}");
        assert!(why.contains("real sensor backend"), "{why}");
        // A real sensor, paced by the plant's clock: pace named.
        r.sensor.backend = "ur_rtde".into();
        let (s, k, why) = check(&r).unwrap_err();
        assert_eq!((s, k), ("actuator_bridge.ur_rtde", "pace"), "{why}");
        r.actuator_bridge.ur_rtde.as_mut().unwrap().pace = "device".into();
        let (s, k, _) = check(&r).unwrap_err();
        assert_eq!((s, k), ("sensor.ur_rtde", "pace"));
        r.sensor.ur_rtde = Some(toml::from_str("pace = \"device\"").unwrap());
        assert_eq!(check(&r), Ok(()));
        // The sim arm backend without the plant.
        let mut sim_arm = raw(off);
        sim_arm.actuator_bridge.backend = "sim".into();
        let (s, k, _) = check(&sim_arm).unwrap_err();
        assert_eq!((s, k), ("actuator_bridge", "backend"));
    }
}
