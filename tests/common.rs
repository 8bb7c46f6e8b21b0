//! Helpers shared by the end-to-end tests: run the built `cabwipe` binary as a user would.
#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The real-time tests take turns, within a test binary and across binaries and `cargo test`
/// runs on the machine: several real-time graphs (and emulators) at once on a two-core machine
/// starve each other's loops. A real-time test holds the turn alone; the calls that keep both
/// cores busy without a clock of their own (a `--lockstep` launch, `sim`, `tune`: see
/// [`cabwipe`]) share a turn with each other, never with a real-time test. A reader–writer lock
/// orders the threads of one binary; a lock on one file in the temporary folder (released by the
/// kernel when the holder exits, even killed) orders the processes. Hold the guard for the whole
/// test. A thread that a test holding a turn starts must not call `cabwipe` with a lockstep
/// launch (it would wait for its own test's turn); a test that starts such threads takes no turn
/// itself ([`timed`]) and lets each call take its own.
///
/// All tests are one binary (`tests/e2e.rs`), so the turns order every test of the suite: each
/// takes [`realtime_turn`], [`busy_turn`] (also the real-time tests that are robust to a second
/// graph beside them) or [`timed`] at its start (one ROS 2 test runs its `sim` references first,
/// each call in a shared turn of its own, then takes its turn). Each guard also times its test from when the
/// turn is held (not while it waits) and, when dropped, appends the seconds and the test's name to
/// `target/test-times.txt`, from which `.ci/run` lists the slowest tests.
pub struct Turn {
    file: Option<std::fs::File>,
    thread: TurnGuard,
    since: Instant,
    timed: bool,
}

enum TurnGuard {
    Alone(std::sync::RwLockWriteGuard<'static, ()>),
    Shared(std::sync::RwLockReadGuard<'static, ()>),
    None,
}

static TURNS: std::sync::RwLock<()> = std::sync::RwLock::new(());

thread_local! {
    /// This thread holds a turn: 1 shared, 2 alone (its own busy calls need no other, and taking
    /// the shared lock again behind a waiting writer would deadlock).
    static HELD: std::cell::Cell<u8> = const { std::cell::Cell::new(0) };
}

fn turn_file() -> std::fs::File {
    let path = std::env::temp_dir().join("cabwipe-tests-realtime.lock");
    std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .unwrap_or_else(|e| panic!("cannot open the real-time tests' lock {}: {e}", path.display()))
}

pub fn realtime_turn() -> Turn {
    assert_eq!(HELD.with(|h| h.get()), 0, "a test takes one turn, as its first line");
    let thread = TURNS.write().unwrap_or_else(|e| e.into_inner());
    let file = turn_file();
    file.lock().unwrap_or_else(|e| panic!("cannot take the real-time tests' lock: {e}"));
    HELD.with(|h| h.set(2));
    Turn { file: Some(file), thread: TurnGuard::Alone(thread), since: Instant::now(), timed: true }
}

/// A turn shared with other busy calls, none while a real-time test runs; `None` on a thread that
/// holds a turn already (a real-time test holds the machine; a busy one shares it).
pub fn busy_turn() -> Option<Turn> {
    if HELD.with(|h| h.get()) != 0 {
        return None;
    }
    let thread = TURNS.read().unwrap_or_else(|e| e.into_inner());
    let file = turn_file();
    file.lock_shared().unwrap_or_else(|e| panic!("cannot share the real-time tests' lock: {e}"));
    HELD.with(|h| h.set(1));
    Some(Turn { file: Some(file), thread: TurnGuard::Shared(thread), since: Instant::now(), timed: true })
}

impl Turn {
    /// The same turn, its time not written: a call's turn inside a test, not a test's.
    fn untimed(mut self) -> Turn {
        self.timed = false;
        self
    }
}

/// No turn, only the timing: for a test whose threads take their own turns, and for the quick
/// ones that run nothing in real time.
pub fn timed() -> Turn {
    Turn { file: None, thread: TurnGuard::None, since: Instant::now(), timed: true }
}

impl Drop for Turn {
    fn drop(&mut self) {
        if matches!(self.thread, TurnGuard::Alone(_) | TurnGuard::Shared(_)) {
            HELD.with(|h| h.set(0));
        }
        if self.timed {
            let name = std::thread::current().name().unwrap_or("?").to_string();
            let line = format!("{:.1} {name}\n", self.since.elapsed().as_secs_f64());
            let path = root().join("target/test-times.txt");
            // One write of one line to a file opened to append: lines of tests ending at once
            // do not interleave.
            if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
                let _ = std::io::Write::write_all(&mut f, line.as_bytes());
            }
        }
        // The locks go with the fields, after the line is written.
        drop(self.file.take());
    }
}

/// Appended to a real-time `launch` whose test is not about missed cycles: the launcher's limit
/// on them (`launch.max_missed_pct`, 10 % by default) off. CI's two virtual cores lose up to 40 %
/// of their time to the hypervisor (steal, `/proc/stat`), and a run there misses a fifth to a half
/// of its cycles while its results stay those of the simulation (measured in BENCHMARKS.md);
/// the limit itself is tested by `reliability_cli`.
pub const NO_MISSED_LIMIT: [&str; 2] = ["--set", "launch.max_missed_pct=100"];

/// Runs the built `cabwipe` with `args` to its end. A call that keeps the cores busy without a
/// clock (a `--lockstep` launch, `sim`, `tune`) waits while a real-time test runs ([`busy_turn`]).
pub fn cabwipe(args: &[&str]) -> Output {
    let busy = args.contains(&"--lockstep") || matches!(args.first(), Some(&("sim" | "tune")));
    let _turn = if busy { busy_turn().map(Turn::untimed) } else { None };
    Command::new(env!("CARGO_BIN_EXE_cabwipe"))
        .args(args)
        .current_dir(root())
        .env("CABWIPE_LOG_DIR", test_logs())
        .output()
        .expect("run cabwipe")
}

/// The built `cabwipe`, its launches' logs under [`test_logs`].
pub fn cabwipe_command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cabwipe"));
    c.env("CABWIPE_LOG_DIR", test_logs());
    c
}

/// Where the tests' launches put their log folders (not the user's `~/.local/state`).
pub fn test_logs() -> PathBuf {
    root().join("target/test-logs")
}

/// The example Rust node (`sdk/examples/lowpass_node`), which manifests name by its path
/// (`launch/examples/baxter_spiral_lowpass.toml` validates only once it exists). `cargo test
/// --workspace` builds it before any test runs (its package has a test of its own); a test run
/// of this package alone builds it as a user would (`cargo build --release -p ...`) when it is
/// missing or older than the sources it is built from.
pub fn build_example_node() {
    static BUILT: std::sync::Once = std::sync::Once::new();
    BUILT.call_once(|| {
        let exe = root().join("target/release/cabwipe-lowpass-node");
        let built = std::fs::metadata(&exe).and_then(|m| m.modified()).ok();
        // The node's crate, the SDK and what the SDK builds on (`sdk/rust/Cargo.toml`).
        let sources =
            ["sdk", "interfaces/src", "libs/runtime/src"].iter().filter_map(|d| newest(&root().join(d))).max();
        if built.is_some_and(|b| sources.is_none_or(|s| s <= b)) {
            return;
        }
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let s = Command::new(cargo)
            .args(["build", "--release", "--quiet", "-p", "cabwipe-lowpass-node"])
            .current_dir(root())
            .status()
            .expect("run cargo");
        assert!(s.success(), "building the example node failed");
    });
}

/// The newest modification time of a file under `dir`.
fn newest(dir: &Path) -> Option<std::time::SystemTime> {
    let mut best = None;
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let p = e.path();
        let t = if p.is_dir() { newest(&p) } else { e.metadata().and_then(|m| m.modified()).ok() };
        best = best.max(t);
    }
    best
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The graph name of the launch whose launcher is `launcher`, once `cabwipe swap --list`
/// shows it (its control service is up); a panic after 30 s.
pub fn graph_of(launcher: u32) -> String {
    let t0 = Instant::now();
    loop {
        let o = cabwipe(&["swap", "--list", "--json"]);
        let v: Value = serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null);
        if let Some(l) = v.as_array().and_then(|a| a.iter().find(|l| l["pid"] == launcher)) {
            return l["graph"].as_str().unwrap().to_string();
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "launch {launcher} never announced itself: {v}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A fresh scratch directory for one test, `$TMPDIR/cabwipe-test-<pid>-<name>`. The first call
/// of a test binary removes the scratch directories of test processes that have ended (their
/// recordings are hundreds of MB a run); a test's own stay for a look after a failure.
pub fn scratch(name: &str) -> PathBuf {
    static SWEPT: std::sync::Once = std::sync::Once::new();
    SWEPT.call_once(sweep_ended_scratch);
    let d = std::env::temp_dir().join(format!("cabwipe-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sweep_ended_scratch() {
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix("cabwipe-test-").and_then(|r| r.split('-').next()) else { continue };
        let Ok(pid) = pid.parse::<u32>() else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// The example manifest with its URDF path made absolute, so that it can be written anywhere,
/// on the simulated arm (the file drives it through the emulated UR controller; the tests of the
/// launcher's own behaviour use the plain graph, `tests/ur_cli.rs` the controller).
pub fn example_manifest_text() -> String {
    ur_example_manifest_text().replace("backend = \"ur_rtde\"", "backend = \"sim\"")
}

/// The example manifest as it is (driven through the emulated UR controller), URDF path absolute.
pub fn ur_example_manifest_text() -> String {
    let text = std::fs::read_to_string(root().join("launch/examples/ur5_tilted_plane.toml")).unwrap();
    let urdf = root().join("robots/ur5.urdf");
    text.replace("\"../../robots/ur5.urdf\"", &format!("{:?}", urdf.display().to_string()))
}

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `cabwipe` started in the background, its output piped (for tests that act while it runs).
pub fn spawn_cabwipe<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_cabwipe"))
        .args(args)
        .current_dir(root())
        .env("CABWIPE_LOG_DIR", test_logs())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start cabwipe")
}

/// The one JSON object a command printed.
pub fn json(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}\n{}", stdout(o), stderr(o)))
}

/// A number at `path` in a JSON object.
pub fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path:?} missing in {v}"))
}

/// Processes whose parent is `ppid` and whose command line contains `needle`.
pub fn children(ppid: u32, needle: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        let ppid_of =
            stat.rsplit(')').next().and_then(|r| r.split_whitespace().nth(1)).and_then(|p| p.parse::<u32>().ok());
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        if ppid_of == Some(ppid) && cmd.contains(needle) {
            out.push(pid);
        }
    }
    out
}

/// Waits (up to 20 s) for a child of `ppid` whose command line contains `needle`.
pub fn wait_for_child(ppid: u32, needle: &str) -> u32 {
    let t0 = Instant::now();
    loop {
        if let Some(p) = children(ppid, needle).first() {
            return *p;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "`{needle}` never started");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The summary's entry of component `name` (a launch's `--json`).
pub fn component<'a>(v: &'a Value, name: &str) -> &'a Value {
    v["components"].as_array().unwrap().iter().find(|c| c["name"] == name).unwrap_or_else(|| panic!("no {name} in {v}"))
}

/// A component's device counters in the summary.
pub fn device<'a>(v: &'a Value, name: &str) -> &'a Value {
    &component(v, name)["device"]
}

/// A loopback port nothing listens on now (UDP and TCP), outside the kernel's ephemeral range.
/// A port from that range (what `bind(…:0)` hands out) is free again once released, and any
/// outgoing connection may take it as its source port before the server binds it: zenoh's
/// listener was refused "Address already in use" so, under two busy loops, once in eight runs of
/// the two-host test. Below the range no connection takes a port by itself; each call hands out
/// the next port of a sequence that starts where this process's id puts it (two `cargo test`
/// runs at once start apart), skipping ports in use, and never the UR controller's fixed
/// 29999–30004.
pub fn free_port() -> u16 {
    static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let (low, high) = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|t| {
            let mut it = t.split_whitespace().map(|x| x.parse::<u32>().ok());
            Some((it.next()??, it.next()??))
        })
        .unwrap_or((32768, 60999));
    // The span below the range (from 10000, under the UR ports), else the one above it.
    let (from, to) = if low >= 12000 { (10000, low.min(29999)) } else { (high + 1, 65536) };
    assert!(to > from + 1000, "no loopback ports outside the ephemeral range {low}–{high} for the tests");
    let start = std::process::id().wrapping_mul(7919);
    loop {
        let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p = (from + start.wrapping_add(k) % (to - from)) as u16;
        if std::net::UdpSocket::bind(("127.0.0.1", p)).is_ok() && std::net::TcpListener::bind(("127.0.0.1", p)).is_ok()
        {
            return p;
        }
    }
}

/// Waits (up to 10 s) for a file a process makes (an emulator's link), naming `what` if it never
/// comes.
pub fn wait_for_path(path: &Path, what: &str) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(t0.elapsed() < Duration::from_secs(10), "{what} never appeared at {}", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits (up to 10 s) until `emulator` listens on TCP `host:port`. Someone else's server on the
/// port would answer too: an emulator that cannot bind exits at once, so it must still be running
/// 200 ms after the port answered.
pub fn wait_for_tcp(emulator: &mut Child, host: &str, port: u16) {
    let t0 = Instant::now();
    let exited = |e: &mut Child| e.try_wait().expect("the emulator's status");
    while std::net::TcpStream::connect((host, port)).is_err() {
        if let Some(status) = exited(emulator) {
            panic!("the emulator for {host}:{port} exited ({status}) before it listened");
        }
        assert!(t0.elapsed() < Duration::from_secs(10), "the emulator on {host}:{port} never listened");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(200));
    if let Some(status) = exited(emulator) {
        panic!("the emulator for {host}:{port} exited ({status}): is another program on that port?");
    }
}

/// `cabwipe emulate dynamixel` serving `manifest`'s servos for 30 s on a pseudo-terminal linked
/// at `link`, returned once the link is there.
pub fn emulated_bus(manifest: &Path, link: &Path) -> Child {
    let bus = spawn_cabwipe(&[
        "emulate",
        "dynamixel",
        "--manifest",
        manifest.to_str().unwrap(),
        "--link",
        link.to_str().unwrap(),
        "--duration",
        "30",
    ]);
    wait_for_path(link, "the emulated bus");
    bus
}

/// SIGINT (an emulator's clean stop).
pub fn kill_int(pid: u32) {
    let _ = Command::new("kill").args(["-INT", &pid.to_string()]).status();
}

/// SIGKILL.
pub fn kill9(pid: u32) {
    assert!(Command::new("kill").args(["-KILL", &pid.to_string()]).status().unwrap().success());
}

/// python3 with the test-only packages on its path: the README's test command installs them
/// with `pip install --target target/pydeps` (no virtual environment, and allowed on systems
/// whose Python is externally managed, PEP 668).
pub fn python() -> Command {
    let mut c = Command::new("python3");
    c.env("PYTHONPATH", pythonpath(&[]));
    c
}

/// The `PYTHONPATH` of [`python`], with `first` before the test packages (for a `cabwipe`
/// whose Python nodes inherit it, or a node run by hand with the SDK's folder).
pub fn pythonpath(first: &[&Path]) -> std::ffi::OsString {
    let deps = root().join("target/pydeps");
    let mut parts: Vec<&Path> = first.to_vec();
    parts.push(&deps);
    let mut v = std::env::join_paths(parts).expect("paths without ':'");
    if let Some(p) = std::env::var_os("PYTHONPATH").filter(|p| !p.is_empty()) {
        v.push(":");
        v.push(p);
    }
    v
}

/// The acceptance bounds of a Table I experiment (the control-stages issue's) on a `sim` or
/// `launch` summary: completed, μ_ε and s_ε and s_fz within the paper's, μ_fz within 0.3 N of
/// the set-point, alignment ≤ 3°, coverage ≥ 95 %, and the truths the controller never saw.
#[allow(dead_code)]
pub fn assert_table_i_bounds(v: &Value, what: &str, fz_setpoint: f64) {
    assert!(v["completed"] == true, "{what}: not completed: {v}");
    let (mu_e, s_e) = (f(v, &["tracking_error_mm", "mean"]), f(v, &["tracking_error_mm", "std"]));
    let (mu_f, s_f) = (f(v, &["force_z_n", "mean"]), f(v, &["force_z_n", "std"]));
    assert!(mu_e <= f(v, &["paper", "tracking_error_mean_mm"]), "{what}: μ_ε {mu_e}");
    assert!(s_e <= f(v, &["paper", "tracking_error_std_mm"]), "{what}: s_ε {s_e}");
    assert!((mu_f - fz_setpoint).abs() <= 0.3, "{what}: μ_fz {mu_f}");
    assert!(s_f <= f(v, &["paper", "force_z_std_n"]), "{what}: s_fz {s_f}");
    assert!(f(v, &["alignment_error_deg", "mean"]) <= 3.0, "{what}: alignment {v}");
    assert!(f(v, &["coverage_pct"]) >= 95.0, "{what}: coverage {v}");
    assert!((f(v, &["true_normal_force_n", "mean"]) + fz_setpoint).abs() <= 0.5, "{what}: {v}");
    assert_eq!(v["joint_limit_hits"], 0, "{what}");
    assert!(f(v, &["max_joint_velocity_ratio"]) <= 1.0, "{what}");
}

/// A real-time run cut at its `--duration` while it wiped: ended by the duration, in contact for
/// more than 2 s, the mean normal force within 0.5 N of the set-point, the tool within 5° of the
/// normal on average (the first contact tilts it by up to 11° while it aligns, which weighs more
/// in a short run: a whole run's mean is ~2.4°), no joint limit met. (The Table I bounds are the
/// lockstep runs'.)
pub fn assert_wiping(v: &Value, what: &str, fz_setpoint: f64) {
    assert_eq!(v["end"], "duration reached", "{what}: {v}");
    assert!(f(v, &["contact_duration_s"]) > 2.0, "{what}: the wiping was not under way: {v}");
    assert!((f(v, &["force_z_n", "mean"]) - fz_setpoint).abs() <= 0.5, "{what}: μ_fz: {v}");
    assert!(f(v, &["alignment_error_deg", "mean"]) <= 5.0, "{what}: alignment: {v}");
    assert_eq!(v["joint_limit_hits"], 0, "{what}: {v}");
}

/// While controller commands were missing (more than watchdog_cycles = 3 robot samples), the
/// bridge stopped the robot: a zero-velocity stop within 3 + 1 samples of the last command it
/// received — counted from the sample at which that command reached it (its recorded latency:
/// on a busy machine the last command arrives samples late, and the watchdog rightly counts from
/// then) — or, where the machine did not run the bridge then (it published no joint state for
/// those samples: CI's virtual cores lose up to 40 % of their time to the hypervisor), at the
/// first sample it ran for after them. Returns how many such gaps there were (in real time, a
/// busy machine's late commands make gaps of their own).
pub fn stops_within_watchdog(rec: &std::path::Path, what: &str) -> usize {
    let r = cabwipe_recording::Recording::open(rec).unwrap();
    let cmds = r.topic::<cabwipe_interfaces::JointVelocityCommand>("/sim/joint_command").unwrap();
    let ran = bridge_ran(&r);
    let controller: Vec<u64> =
        cmds.iter().filter(|c| !watchdog_stop(&c.msg)).map(|c| c.msg.header.source_seq).collect();
    let gaps: Vec<&[u64]> = controller.windows(2).filter(|w| w[1] > w[0] + 4).collect();
    let period_ns = 1e9 / r.metadata[cabwipe_recording::META_RUN]["rate_hz"].parse::<f64>().unwrap();
    // How many samples after its own each command reached the bridge (its ActuatorStatus).
    let late: std::collections::BTreeMap<u64, u64> = r
        .topic::<cabwipe_interfaces::ActuatorStatus>("/actuator/status")
        .unwrap()
        .iter()
        .map(|s| (s.msg.header.source_seq, (s.msg.latency_ns as f64 / period_ns).ceil() as u64))
        .collect();
    for w in &gaps {
        // The watchdog ran out 4 samples after the last command reached the bridge — unless the
        // next command had reached it by then (both late, the gap between them shorter at the
        // bridge than in their samples): no stop was due.
        let out = w[0] + late.get(&w[0]).copied().unwrap_or(0) + 4;
        if w[1] + late.get(&w[1]).copied().unwrap_or(0) <= out {
            continue;
        }
        // The bridge's first sample from then on.
        let due = ran.range(out..w[1].max(out + 1)).next().copied().unwrap_or(out);
        assert!(
            cmds.iter()
                .any(|c| watchdog_stop(&c.msg) && c.msg.header.source_seq > w[0] && c.msg.header.source_seq <= due),
            "{what}: commands missing from sample {} to {}, and no stop by sample {due} (the bridge ran for {:?})",
            w[0],
            w[1],
            ran.range(w[0]..w[1].min(w[0] + 20)).collect::<Vec<_>>()
        );
    }
    gaps.len()
}

/// The bridge's zero-velocity stop for missing commands (its watchdog), as recorded.
pub fn watchdog_stop(c: &cabwipe_interfaces::JointVelocityCommand) -> bool {
    c.limited & cabwipe_interfaces::COMMAND_WATCHDOG_STOP != 0 && c.velocity.iter().all(|v| *v == 0.0)
}

/// The plant samples for which the bridge published its joint state: those it ran for.
fn bridge_ran(r: &cabwipe_recording::Recording) -> std::collections::BTreeSet<u64> {
    r.topic::<cabwipe_interfaces::JointState>("/joint/state").unwrap().iter().map(|s| s.msg.header.source_seq).collect()
}

/// The first plant sample from `from` on for which the bridge published its joint state (it
/// was running): when a stop is due at `from`, this is when the bridge could give it.
pub fn bridge_ran_from(rec: &std::path::Path, from: u64) -> u64 {
    let r = cabwipe_recording::Recording::open(rec).unwrap();
    bridge_ran(&r).range(from..).next().copied().unwrap_or(from)
}

/// The paper's law on the ideal plant: the `--set`s of the runs that pin exact behaviour (the
/// shipped Table I manifests run their realistic profile with the damped law).
pub const PAPER_IDEAL: [&str; 2] = ["sim.profile=\"ideal\"", "admittance.law=\"paper\""];

/// [`manifest_copy`] running the paper's law on the ideal plant ([`PAPER_IDEAL`]), for the
/// commands that take no `--set` (`emulate`).
pub fn paper_ideal_copy(name: &str, manifest: &str) -> (PathBuf, PathBuf) {
    let (dir, m) = manifest_copy(name, manifest, "");
    let text = std::fs::read_to_string(&m).unwrap();
    let (law, profile) = (text.matches("\nlaw = \"damped\"").count(), text.matches("\nprofile = \"").count());
    assert_eq!((law, profile), (1, 1), "{manifest}: one law and one profile line");
    let mut out = String::new();
    for line in text.lines() {
        let line = if line.starts_with("law = \"damped\"") {
            "law = \"paper\"".to_string()
        } else if line.starts_with("profile = \"") {
            "profile = \"ideal\"".to_string()
        } else {
            line.to_string()
        };
        out.push_str(&line);
        out.push('\n');
    }
    std::fs::write(&m, out).unwrap();
    (dir, m)
}

/// A copy of a shipped manifest in a scratch folder (the robot's URDF path made absolute), with
/// `extra` appended: a run may write beside it (calibrated or tuned manifests, state files).
pub fn manifest_copy(name: &str, manifest: &str, extra: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let text = std::fs::read_to_string(root().join(manifest)).unwrap();
    assert!(text.contains("\"../robots/"), "{manifest}: the URDF path");
    let text = text.replace("\"../robots/", &format!("\"{}/", root().join("robots").display()));
    let m = dir.join("m.toml");
    std::fs::write(&m, text + extra).unwrap();
    (dir, m)
}
