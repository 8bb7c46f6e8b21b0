//! What a launch reports at the end: per-component accounts, latencies, the recording's state, and
//! the human-readable table.

use super::*;

/// Latencies, kept to report percentiles.
#[derive(Default)]
pub(super) struct Latencies(pub(super) Vec<u64>);

impl Latencies {
    pub(super) fn summary(&mut self) -> crate::stats::LatencySummary {
        if self.0.is_empty() {
            return crate::stats::LatencySummary::empty();
        }
        self.0.sort_unstable();
        let q = |p: f64| self.0[((self.0.len() - 1) as f64 * p).round() as usize];
        let over_1ms = self.0.iter().filter(|&&v| v > 1_000_000).count() as u64;
        let l = crate::stats::LatencySummary::from_ns(self.0.len() as u64, [q(0.5), q(0.99), q(0.999), q(1.0)]);
        crate::stats::LatencySummary { over_1ms: Some(over_1ms), ..l }
    }
}

#[derive(Serialize)]
pub(super) struct ComponentSummary {
    pub(super) name: String,
    pub(super) restarts: u32,
    /// Times it was found hung and killed (each then counts as a failure for the restart policy).
    pub(super) hangs: u32,
    pub(super) state: &'static str,
    pub(super) last_error: String,
    /// Inputs rejected (non-finite, out of range, wrong size) and dropped (duplicate or stale),
    /// over all generations.
    pub(super) rejected_inputs: u64,
    pub(super) dropped_inputs: u64,
    pub(super) cpu_s: f64,
    /// The process's heap calls per message of its first input in steady state (its last
    /// generation, after 200 messages), all threads; null where it cannot be told.
    pub(super) allocations_per_cycle: Option<f64>,
    /// Per input (in the component's order), latency from the sensor sample to arrival here,
    /// of the last generation: `{count, p50_us, p99_us, p999_us, max_us}`.
    pub(super) input_latency: Vec<crate::stats::LatencySummary>,
    /// A device backend's counters, over all generations (the Net F/T client in the sensor,
    /// the emulator in the plant).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) device: Option<BTreeMap<&'static str, u64>>,
    /// The gateway of a `launch --host` share (the gateway component).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) gateway: Option<GatewaySummary>,
}

/// What a host's gateway carried, over all its generations, and the clock offset it measured
/// last (to the first other host, by name).
#[derive(Serialize, Debug, PartialEq)]
pub(super) struct GatewaySummary {
    pub(super) exported: u64,
    pub(super) imported: u64,
    /// Imported samples older than `[gateway] max_age_ms` on arrival, in this host's clock.
    pub(super) dropped_stale: u64,
    /// Imported before the sender's clock offset was known (at start, after a reconnection).
    pub(super) dropped_unsynced: u64,
    /// Overwritten in the gateway's queue by newer samples of the same service (a burst).
    pub(super) dropped_overrun: u64,
    /// Times another host left (its liveliness token went away).
    pub(super) peers_lost: u64,
    /// Other hosts away at the end.
    pub(super) peers_away: u64,
    /// The other host's clock minus this host's (µs), within ± half the round trip.
    pub(super) clock_offset_us: f64,
    pub(super) clock_rtt_us: f64,
}

/// What the recorder wrote, from the file it left: per channel, received and written messages
/// and the messages lost before they reached it (gaps in the publishers' numbering).
pub(super) fn recording_summary(path: &Path, recorder_error: Option<&str>) -> serde_json::Value {
    if !path.is_file() {
        // A device (/dev/full, a pipe) cannot be read back as a recording.
        let mut v = serde_json::json!({ "file": path.display().to_string(), "error": "not a regular file: cannot be read back" });
        if let Some(e) = recorder_error {
            v["recorder_error"] = serde_json::json!(e);
        }
        return v;
    }
    let r = match cabwipe_recording::Recording::open(path) {
        Ok(r) => r,
        Err(e) => return serde_json::json!({ "file": path.display().to_string(), "error": e.to_string() }),
    };
    let mut channels = serde_json::Map::new();
    let counts = r.counts();
    let meta = r.metadata.get(cabwipe_recording::META_RECORDER);
    let get = |k: String| meta.and_then(|m| m.get(&k)).and_then(|v| v.parse::<u64>().ok());
    for (topic, n) in &counts {
        let mut c = serde_json::json!({ "in_file": n });
        if let Some(rx) = get(format!("{topic}.received")) {
            c["received"] = serde_json::json!(rx);
            c["written"] = serde_json::json!(get(format!("{topic}.written")));
            c["lost_before_recorder"] = serde_json::json!(get(format!("{topic}.lost_before_recorder")));
        }
        channels.insert(topic.clone(), c);
    }
    let mut v = serde_json::json!({
        "file": path.display().to_string(),
        "closed_cleanly": r.clean,
        "messages": r.messages.len(),
        "channels": channels,
    });
    if let Some(p) = &r.problem {
        v["problem"] = serde_json::json!(p);
    }
    if let Some(e) = recorder_error {
        v["recorder_error"] = serde_json::json!(e);
    }
    v
}

pub(super) fn print_summary(v: &serde_json::Value, m: &Metrics) {
    let s = |x: &Stats| format!("{:.2} / {:.2}", x.mean, x.std);
    println!(
        "{} ({}): {} — {}",
        v["name"].as_str().unwrap_or(""),
        v["mode"].as_str().unwrap_or(""),
        if m.completed { "pattern completed" } else { "NOT completed" },
        v["end"].as_str().unwrap_or("")
    );
    println!("  tracking error μ/s   {} mm   (max {:.2})", s(&m.tracking_error_mm), m.tracking_error_mm.max);
    println!("  force f_z μ/s        {} N", s(&m.force_z_n));
    println!("  alignment mean/max   {:.2}° / {:.2}°", m.alignment_error_deg.mean, m.alignment_error_deg.max);
    println!("  coverage             {:.1} %", m.coverage_pct);
    println!(
        "  simulated time       {:.1} s, {} cycles, missed {} ({:.3} %)",
        m.duration_s,
        m.steps,
        v["missed_cycles"],
        v["missed_cycles_pct"].as_f64().unwrap_or(0.0)
    );
    let l = &v["latency_sample_to_bridge"];
    let us = |k: &str| l[k].as_f64().map_or("–".to_string(), |v| format!("{v:.0}"));
    println!(
        "  latency sample→bridge p50 {} µs, p99 {} µs, p99.9 {} µs, max {} µs",
        us("p50_us"),
        us("p99_us"),
        us("p999_us"),
        us("max_us")
    );
    if let Some(cs) = v["components"].as_array() {
        let r: Vec<String> =
            cs.iter().map(|c| format!("{} {}", c["name"].as_str().unwrap_or(""), c["restarts"])).collect();
        println!("  restarts             {}", r.join(", "));
    }
    let rec = &v["recording"];
    if !rec.is_null() {
        let file = rec["file"].as_str().unwrap_or("");
        match (rec["recorder_error"].as_str(), rec["error"].as_str(), rec["closed_cleanly"].as_bool()) {
            (Some(e), _, _) => println!("  recording            INCOMPLETE: {file}: {e}"),
            (None, Some(e), _) => println!("  recording            UNREADABLE: {file}: {e}"),
            (None, None, Some(false)) => println!("  recording            {file} (not closed cleanly)"),
            _ => println!("  recording            {file}, {} messages", rec["messages"]),
        }
    }
    let _ = std::io::stdout().flush();
}

/// Whether the launch summary's recording is whole: written to the end and closed cleanly.
pub(super) fn recording_complete(v: &serde_json::Value) -> bool {
    let r = &v["recording"];
    r.is_null() || (r["recorder_error"].is_null() && r["error"].is_null() && r["closed_cleanly"] == true)
}

/// The launch's summary (`--json`; the field names are part of the CLI's contract): the run's
/// Table I metrics, then how it ended and what each component did.
#[derive(Serialize)]
pub(super) struct LaunchSummary<'a> {
    #[serde(flatten)]
    pub(super) metrics: &'a Metrics,
    pub(super) name: &'a str,
    pub(super) end: &'a str,
    pub(super) mode: &'static str,
    pub(super) transport: &'static str,
    pub(super) wall_time_s: f64,
    pub(super) components: &'a [ComponentSummary],
    pub(super) missed_cycles: u64,
    pub(super) missed_cycles_pct: f64,
    pub(super) latency_sample_to_bridge: crate::stats::LatencySummary,
    pub(super) clamped_joint_commands: u64,
    /// Robot cycles the actuator bridge's watchdog held the arm (no fresh command).
    pub(super) watchdog_stop_cycles: u64,
    pub(super) cpu_us_per_cycle: f64,
    pub(super) stopped_cleanly: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) paper: Option<&'a crate::manifest::Reference>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) error: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) recording: Option<serde_json::Value>,
    pub(super) swaps: &'a [serde_json::Value],
    /// The run's log folder: each process's stdout and stderr (`crate::logs`).
    pub(super) log_dir: &'a std::path::Path,
}

/// The last account of every (component, generation), as the components published them, and
/// the first one past the warm-up (see [`Accounts::allocations_per_cycle`]).
#[derive(Default)]
pub(super) struct Accounts {
    last: BTreeMap<(String, u32), ComponentStats>,
    warm: BTreeMap<(String, u32), ComponentStats>,
}

/// Messages a component's first input must have taken before its heap calls are counted: the
/// start (ports, buffers, the first samples) allocates, the steady state should not.
const WARM_UP_MESSAGES: u64 = 200;

impl Accounts {
    pub(super) fn insert(&mut self, s: ComponentStats) {
        let key = (field_text(&s.component), s.header.generation);
        if s.input_count[0] >= WARM_UP_MESSAGES {
            self.warm.entry(key.clone()).or_insert(s);
        }
        self.last.insert(key, s);
    }

    /// Heap calls per message of the first input in the component's last generation, between
    /// its first account past the warm-up and its last one; `None` without two such accounts or
    /// with an allocator that does not count (the SDK's nodes report 0).
    fn allocations_per_cycle(&self, name: &str) -> Option<f64> {
        let (key, last) = self.last.iter().rfind(|((n, _), _)| n == name)?;
        let early = self.warm.get(key)?;
        let cycles = last.input_count[0].checked_sub(early.input_count[0]).filter(|c| *c > 0)?;
        (last.allocations != 0).then(|| last.allocations.wrapping_sub(early.allocations) as f64 / cycles as f64)
    }

    fn of<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a ComponentStats> + 'a {
        self.last.iter().filter(move |((n, _), _)| n == name).map(|(_, s)| s)
    }

    /// Inputs rejected by every stage, over all generations.
    pub(super) fn rejected(&self) -> u64 {
        Component::ALL.iter().flat_map(|s| self.of(s.name())).map(|s| s.rejected).sum()
    }

    /// A device backend's counters over all generations, named (`None` for a component without
    /// one: the sensor reading a Net F/T box, the plant serving one).
    fn device(&self, stage: Component, m: &Manifest) -> Option<BTreeMap<&'static str, u64>> {
        let netft = m.raw.sensor.netft.as_ref();
        let dxl = m.raw.actuator_bridge.dynamixel.as_ref();
        let names: &[&'static str] = match stage {
            Component::Sensor if matches!(m.raw.sensor.backend.as_str(), "ros1_wrench" | "ros2_wrench") => {
                &ROS1_WRENCH_CLIENT_COUNTERS
            }
            Component::Sensor
                if netft.is_some()
                    && (m.raw.sensor.backend == "netft"
                        || self.of("sensor").any(|s| s.device != [0; DEVICE_COUNTERS])) =>
            {
                &NETFT_CLIENT_COUNTERS
            }
            Component::Sim if netft.is_some_and(|n| n.emulate) => &NETFT_EMULATOR_COUNTERS,
            Component::Sim if m.emulated().ur() => &UR_EMULATOR_COUNTERS,
            Component::Sim if m.emulated().baxter => &BAXTER_EMULATOR_COUNTERS,
            Component::ActuatorBridge if m.raw.actuator_bridge.backend == "baxter" => &BAXTER_CLIENT_COUNTERS,
            Component::Sim if m.emulated().ros2 => &ROS2_EMULATOR_COUNTERS,
            Component::ActuatorBridge if m.raw.actuator_bridge.backend == "ros2" => &ROS2_CLIENT_COUNTERS,
            Component::Sensor if m.raw.sensor.backend == "ur_rtde" => &UR_CLIENT_COUNTERS,
            Component::ActuatorBridge if m.raw.actuator_bridge.backend == "ur_rtde" => &UR_CLIENT_COUNTERS,
            Component::Sim if dxl.is_some_and(|d| d.emulate) => &DYNAMIXEL_EMULATOR_COUNTERS,
            Component::ActuatorBridge if m.raw.actuator_bridge.backend == "dynamixel" => &DYNAMIXEL_CLIENT_COUNTERS,
            _ => return None,
        };
        let mut out: BTreeMap<&'static str, u64> = names.iter().map(|k| (*k, 0)).collect();
        for s in self.of(stage.name()) {
            for (k, v) in names.iter().zip(s.device) {
                *out.get_mut(k).expect("named") += v;
            }
        }
        Some(out)
    }

    /// The gateway's counters (see `cabwipe_interfaces::gateway_counter`): totals over its generations,
    /// the peers and the clock of the last account.
    fn gateway(&self) -> Option<GatewaySummary> {
        let all: Vec<&ComponentStats> = self.of(Component::Gateway.name()).collect();
        let last = all.last()?;
        use cabwipe_interfaces::gateway_counter::*;
        let sum = |i: usize| all.iter().map(|s| s.device[i]).sum::<u64>();
        let (_, away) = cabwipe_interfaces::gateway_counter::peers_of(last.device[PEERS]);
        Some(GatewaySummary {
            exported: sum(EXPORTED),
            imported: sum(IMPORTED),
            dropped_stale: sum(STALE),
            dropped_unsynced: sum(UNSYNCED),
            dropped_overrun: sum(OVERRUN),
            peers_lost: all.iter().map(|s| cabwipe_interfaces::gateway_counter::peers_of(s.device[PEERS]).0).sum(),
            peers_away: away,
            clock_offset_us: last.device[OFFSET] as i64 as f64 * 1e-3,
            clock_rtt_us: last.device[RTT] as f64 * 1e-3,
        })
    }

    /// Other hosts away now, by the newest account of the gateway (0 without one).
    pub(super) fn hosts_away(&self) -> u64 {
        self.of(Component::Gateway.name()).last().map_or(0, |s| {
            cabwipe_interfaces::gateway_counter::peers_of(s.device[cabwipe_interfaces::gateway_counter::PEERS]).1
        })
    }

    /// A component's line of the summary: its own counts over all generations, the latency of
    /// its inputs in the last one.
    pub(super) fn summary(&self, p: &Proc, m: &Manifest) -> ComponentSummary {
        let name = p.plan.name();
        let sum = |f: fn(&ComponentStats) -> u64| self.of(name).map(f).sum::<u64>();
        let input_latency = self
            .of(name)
            .last()
            .map(|s| {
                (0..STATS_INPUTS)
                    .filter(|i| s.input_count[*i] > 0)
                    .map(|i| crate::stats::LatencySummary::from_ns(s.input_count[i], s.input_latency_ns[i]))
                    .collect()
            })
            .unwrap_or_default();
        ComponentSummary {
            name: name.to_string(),
            restarts: p.restarts,
            hangs: p.stalls,
            state: if p.state == State::Failed { "failed" } else { "stopped" },
            last_error: p.last_error.lock().map(|e| e.clone()).unwrap_or_default(),
            rejected_inputs: sum(|s| s.rejected),
            dropped_inputs: sum(|s| s.dropped),
            cpu_s: sum(|s| s.cpu_ns) as f64 * 1e-9,
            allocations_per_cycle: self.allocations_per_cycle(name),
            device: p.plan.stage().and_then(|s| self.device(s, m)),
            gateway: if p.plan.is(Component::Gateway) { self.gateway() } else { None },
            input_latency,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per cycle in the last generation, from its first account past the warm-up, across the
    /// counter's wrap at 2³²; none before the warm-up or where nothing counts.
    #[test]
    fn heap_calls_per_cycle_come_from_the_last_generation_past_its_warm_up() {
        let at = |generation: u32, taken: u64, allocations: u32| {
            let mut s = account("ik_solver", generation, 0, 0);
            s.input_count[0] = taken;
            s.allocations = allocations;
            s
        };
        let mut a = Accounts::default();
        a.insert(at(0, 150, 10));
        assert_eq!(a.allocations_per_cycle("ik_solver"), None, "still warming up");
        a.insert(at(0, 5000, 7000));
        a.insert(at(1, 100, 50));
        a.insert(at(1, 250, u32::MAX - 9));
        a.insert(at(1, 450, 190));
        // Generation 1: 200 cycles from 250 to 450, 200 heap calls across the wrap.
        assert_eq!(a.allocations_per_cycle("ik_solver"), Some(1.0));
        let mut b = Accounts::default();
        b.insert(at(0, 300, 0));
        b.insert(at(0, 400, 0));
        assert_eq!(b.allocations_per_cycle("ik_solver"), None, "an allocator that does not count");
    }

    fn account(name: &str, generation: u32, rejected: u64, device: u64) -> ComponentStats {
        let mut s = ComponentStats { component: text_field(name), rejected, ..Default::default() };
        s.header.generation = generation;
        s.device[1] = device;
        s
    }

    #[test]
    fn accounts_add_up_over_generations_and_keep_the_last_of_each() {
        let mut a = Accounts::default();
        a.insert(account("admittance", 0, 2, 0));
        a.insert(account("admittance", 0, 5, 0)); // the same generation's later account
        a.insert(account("admittance", 1, 1, 0));
        a.insert(account("sensor", 0, 3, 7));
        a.insert(account("sensor", 2, 0, 4));
        a.insert(account("recorder", 0, 100, 0)); // not a stage: not counted
        assert_eq!(a.rejected(), 5 + 1 + 3);
        let m = crate::manifest::Manifest::load(
            &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../launch/baxter_netft.toml"),
        )
        .unwrap();
        let d = a.device(Component::Sensor, &m).expect("a netft sensor");
        assert_eq!(d["lost"], 11);
        assert_eq!(a.device(Component::Admittance, &m), None);
    }
}
