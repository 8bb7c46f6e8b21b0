//! Faults in running graphs and hostile input (issue: reliability): stopped and hung stages,
//! owner-only files, the launch registry, files left behind, and values that validate but used
//! to hang, panic or exhaust memory.

use crate::common::*;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn signal(pid: u32, sig: i32) {
    unsafe { libc::kill(pid as i32, sig) };
}

/// Two busy loops, one per core, for the duration of a test: the machine is loaded.
struct Load(Vec<Child>);
impl Load {
    fn new() -> Load {
        Load((0..2).map(|_| Command::new("sh").args(["-c", "while :; do :; done"]).spawn().unwrap()).collect())
    }
}
impl Drop for Load {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Ctrl-Z and `fg` of the launcher (SIGTSTP / SIGCONT) and SIGSTOP / SIGCONT of every stage, one
/// after the other, on a loaded machine: nothing is restarted or counted as hung, and the run
/// completes within its Table I bounds.
#[test]
fn stopped_and_continued_processes_carry_on_where_they_were() {
    let _turn = busy_turn();
    let _load = Load::new();
    let m = "launch/baxter_spiral.toml";
    let child = spawn_cabwipe(&["launch", m, "--lockstep", "--json", "--quiet"]);
    let launcher = child.id();
    let pids: Vec<(&str, u32)> =
        ["sim", "actuator_bridge", "sensor", "frame_transform", "admittance", "path_tracker", "ik_solver"]
            .iter()
            .map(|s| (*s, wait_for_child(launcher, &format!("component {s}"))))
            .collect();
    std::thread::sleep(Duration::from_millis(300));
    // Every file of the running graph is the user's only.
    let graph = {
        let l = json(&cabwipe(&["swap", "--list", "--json"]));
        let mine = l.as_array().unwrap().iter().find(|a| a["pid"] == launcher).cloned().expect("announced");
        mine["graph"].as_str().unwrap().to_string()
    };
    let files = graph_files(&graph);
    assert!(files.len() > 10 && files.iter().any(|f| f.ends_with("global_mgmt")), "{files:?}");
    for f in &files {
        use std::os::unix::fs::PermissionsExt;
        if let Ok(meta) = std::fs::metadata(f) {
            assert_eq!(meta.permissions().mode() & 0o077, 0, "{f} is open to others");
        }
    }
    signal(launcher, libc::SIGTSTP);
    std::thread::sleep(Duration::from_millis(600));
    signal(launcher, libc::SIGCONT);
    for (_, pid) in &pids {
        signal(*pid, libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(200));
        signal(*pid, libc::SIGCONT);
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = child.wait_with_output().unwrap();
    let v = json(&out);
    assert_eq!(v["completed"], true, "{v}");
    assert!(v["components"].as_array().unwrap().iter().all(|c| c["restarts"] == 0 && c["hangs"] == 0), "{v}");
    // Within the paper's Table I bounds (the acceptance bounds of the sim backend).
    assert!(f(&v, &["tracking_error_mm", "mean"]) < 2.44 && f(&v, &["tracking_error_mm", "std"]) < 1.64, "{v}");
    assert!((f(&v, &["force_z_n", "mean"]) + 10.0).abs() < 0.3 && f(&v, &["force_z_n", "std"]) < 1.35, "{v}");
    assert!(f(&v, &["coverage_pct"]) > 95.0, "{v}");
    // Lockstep depends on the data only: stopped stages and a loaded machine change nothing,
    // the run equals the single-process simulation to the last bit.
    assert_equals_sim(m, &v);
}

/// The Table I figures of a lockstep launch are those of `cabwipe sim` on the same manifest,
/// exactly, and no cycle was missed.
fn assert_equals_sim(m: &str, v: &serde_json::Value) {
    let s = json(&cabwipe(&["sim", m, "--json", "--no-compare"]));
    for key in ["tracking_error_mm", "force_z_n", "alignment_error_deg", "true_normal_force_n"] {
        for stat in ["mean", "std", "max"] {
            assert_eq!(f(v, &[key, stat]), f(&s, &[key, stat]), "{key}.{stat}: launch {v} sim {s}");
        }
    }
    assert_eq!(v["steps"], s["steps"], "{v}");
    assert_eq!(v["coverage_pct"], s["coverage_pct"], "{v}");
    assert_eq!(v["missed_cycles"], 0, "{v}");
}

/// On a loaded machine a lockstep recording loses nothing: the lossless graph waits for the
/// recorder instead of overwriting what it has not read.
#[test]
fn lockstep_under_load_records_everything() {
    let _turn = busy_turn();
    let _load = Load::new();
    let m = "launch/baxter_spiral.toml";
    let rec = scratch("loaded").join("r.mcap");
    let o = cabwipe(&["launch", m, "--lockstep", "--json", "--quiet", "--record", rec.to_str().unwrap()]);
    let v = json(&o);
    assert_eq!(v["completed"], true, "{v}");
    let mut checked = 0;
    for (topic, c) in
        v["recording"]["channels"].as_object().unwrap().iter().filter(|(_, c)| c.get("received").is_some())
    {
        assert_eq!(c["lost_before_recorder"], 0, "{topic}");
        assert_eq!(c["received"], c["written"], "{topic}");
        checked += 1;
    }
    // Not vacuous: the graph's dozen channels were there to check.
    assert!(checked >= 10, "{checked} channels with counts in {}", v["recording"]);
    assert_equals_sim(m, &v);
}

/// Files of the graph with this prefix, in /dev/shm and under iceoryx2's root.
fn graph_files(prefix: &str) -> Vec<String> {
    let mut out = Vec::new();
    fn walk(dir: &std::path::Path, prefix: &str, inside: bool, out: &mut Vec<String>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            let mine = inside || e.file_name().to_string_lossy().starts_with(prefix);
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                walk(&e.path(), prefix, mine, out);
            } else if mine {
                out.push(e.path().display().to_string());
            }
        }
    }
    walk(std::path::Path::new("/dev/shm"), prefix, false, &mut out);
    walk(std::path::Path::new("/tmp/iceoryx2"), prefix, false, &mut out);
    out
}

/// A stage stopped for good (alive, its inputs flowing, publishing nothing) is found within the
/// stall timeout, named, killed and restarted; a run that then keeps missing its cycles ends with
/// a named fault, not "duration reached".
#[test]
fn a_hung_stage_is_found_named_and_restarted() {
    let _turn = busy_turn();
    let dir = scratch("hung");
    let text = format!("{}\n[launch]\nstall_timeout_s = 1.0\n", example_manifest_text());
    let m = write(&dir, "m.toml", &text);
    let (m, limit) = (m.to_str().unwrap(), NO_MISSED_LIMIT);
    let child = spawn_cabwipe(&["launch", m, "--duration", "5", "--json", "--quiet", limit[0], limit[1]]);
    let pid = wait_for_child(child.id(), "component admittance");
    std::thread::sleep(Duration::from_millis(1500));
    signal(pid, libc::SIGSTOP);
    let out = child.wait_with_output().unwrap();
    let v = json(&out);
    let c = component(&v, "admittance").clone();
    assert_eq!((c["hangs"].as_u64(), c["restarts"].as_u64()), (Some(1), Some(1)), "{v}");
    assert!(stderr(&out).contains("`admittance` hung"), "{}", stderr(&out));
    assert!(v["components"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["name"] != "admittance")
        .all(|c| c["restarts"] == 0));

    // The same with a stall timeout longer than the run: the misses go on, and the run ends
    // with the missed-cycle fault.
    let text = format!(
        "{}\n[launch]\nstall_timeout_s = 60.0\nmax_missed_pct = 20.0\nmissed_window_s = 1.0\n",
        example_manifest_text()
    );
    let m = write(&dir, "m2.toml", &text);
    let child = spawn_cabwipe(&["launch", m.to_str().unwrap(), "--duration", "8", "--json", "--quiet"]);
    let pid = wait_for_child(child.id(), "component ik_solver");
    std::thread::sleep(Duration::from_millis(1500));
    signal(pid, libc::SIGSTOP);
    let out = child.wait_with_output().unwrap();
    let v = json(&out);
    assert_eq!(v["end"], "missed cycles over the limit", "{v}");
    assert!(v["error"].as_str().unwrap().contains("launch.max_missed_pct"), "{v}");
    assert_eq!(out.status.code(), Some(1));
    assert!(f(&v, &["duration_s"]) < 7.0, "ended by the fault, not by --duration: {v}");
}

/// A launch registry another user could write to is refused with a clear error.
#[test]
fn a_registry_open_to_others_is_refused() {
    let _turn = busy_turn();
    use std::os::unix::fs::PermissionsExt;
    let tmp = scratch("registry");
    let uid = unsafe { libc::getuid() };
    let reg = tmp.join(format!("cabwipe-{uid}"));
    std::fs::create_dir_all(&reg).unwrap();
    std::fs::set_permissions(&reg, std::fs::Permissions::from_mode(0o777)).unwrap();
    let o = cabwipe_command()
        .args(["launch", "launch/baxter_spiral.toml", "--lockstep", "--quiet"])
        .current_dir(root())
        .env("TMPDIR", &tmp)
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("writable by others"), "{}", stderr(&o));
    let o =
        cabwipe_command().args(["swap", "--list"]).env("TMPDIR", &tmp).env_remove("XDG_RUNTIME_DIR").output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// Values `validate` used to accept and that then hung, panicked or exhausted memory: each is
/// one `file:line: field` error with exit 2.
#[test]
fn values_that_cannot_run_are_refused_by_validate() {
    let _turn = busy_turn();
    let dir = scratch("ranges");
    let spiral = std::fs::read_to_string(root().join("launch/baxter_spiral.toml")).unwrap().replace(
        "\"../robots/baxter.urdf\"",
        &format!("{:?}", root().join("robots/baxter.urdf").display().to_string()),
    );
    let raster = std::fs::read_to_string(root().join("launch/baxter_raster_3cm.toml")).unwrap().replace(
        "\"../robots/baxter.urdf\"",
        &format!("{:?}", root().join("robots/baxter.urdf").display().to_string()),
    );
    // `key = value` in `[section]` (dotted: nested tables, inline ones too), rewritten as TOML.
    let set = |text: &str, section: &str, key: &str, value: &str| -> String {
        let mut table: toml::Table = toml::from_str(text).unwrap();
        let mut t = &mut table;
        for part in section.split('.') {
            t = t
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .unwrap();
        }
        let v: toml::Table = toml::from_str(&format!("v = {value}")).unwrap();
        t.insert(key.to_string(), v["v"].clone());
        toml::to_string(&table).unwrap()
    };
    let cases: Vec<(String, &str)> = vec![
        (set(&spiral, "path_tracker.pattern", "pitch", "1e308"), "path_tracker.pattern.pitch"),
        (set(&spiral, "path_tracker.pattern", "pitch", "1e-9"), "path_tracker.pattern.pitch"),
        (set(&spiral, "path_tracker.pattern", "outer_radius", "1e6"), "path_tracker.pattern.outer_radius"),
        (set(&raster, "path_tracker.pattern", "width", "1e308"), "path_tracker.pattern.width"),
        (set(&raster, "path_tracker.pattern", "height", "1e308"), "path_tracker.pattern.height"),
        (set(&spiral, "run", "rate_hz", "1e-6"), "run.rate_hz"),
        (set(&spiral, "launch", "spin_us", "-1.0"), "launch.spin_us"),
        (set(&spiral, "launch", "spin_us", "1e9"), "launch.spin_us"),
        (set(&spiral, "run", "max_duration_s", "nan"), "run.max_duration_s"),
        (set(&spiral, "sim", "physics_rate_hz", "1e9"), "sim.physics_rate_hz"),
        (set(&spiral, "sim.pad", "points", "100000000"), "sim.pad.points"),
        (set(&spiral, "run.reference", "force_z_std_n", "nan"), "run.reference"),
        (set(&spiral, "robot", "posture", "[1e308, 0, 0, 0, 0, 0, 0]"), "robot.posture"),
        // (kz: the shipped damped law's table sets its own kxy over this one.)
        (set(&spiral, "admittance", "kz", "nan"), "admittance.kz"),
        (set(&spiral, "path_tracker", "contact_force", "nan"), "path_tracker.contact_force"),
        (set(&spiral, "launch", "stall_timeout_s", "0"), "launch.stall_timeout_s"),
        (
            set(
                &set(&set(&raster, "path_tracker.pattern", "width", "1e6"), "path_tracker.pattern", "height", "1e6"),
                "path_tracker.pattern",
                "spacing",
                "1e-6",
            ),
            "path_tracker.pattern",
        ),
    ];
    for (i, (text, field)) in cases.iter().enumerate() {
        let m = write(&dir, &format!("m{i}.toml"), text);
        let o = cabwipe(&["validate", m.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "case {i} ({field}) accepted:\n{e}");
        assert!(e.contains(&format!("`{field}")) && e.contains(m.to_str().unwrap()), "case {i}: {e}");
        assert_eq!(e.lines().count(), 1, "one line: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    // A component that is not a program.
    let m = write(
        &dir,
        "cmd.toml",
        &format!("{}\n[launch.components.sensor]\ncommand = [\"/etc/passwd\"]\n", example_manifest_text()),
    );
    let o = cabwipe(&["validate", m.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not executable"), "{}", stderr(&o));
    // Command-line values.
    let o = cabwipe(&["launch", "launch/baxter_spiral.toml", "--duration", "nan"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--duration"), "{}", stderr(&o));
    let o = cabwipe(&["sim", "launch/baxter_spiral.toml", "--quiet", "--csv", "/dev/full"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/dev/full"), "{}", stderr(&o));
    let o = cabwipe(&["launch", "launch/baxter_spiral.toml", "--record", "/nonexistent/dir/r.mcap"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/dir/r.mcap") && stderr(&o).contains("No such file"), "{}", stderr(&o));
}

/// Seeded mutation of the shipped manifests' numbers (NaN, ±inf, 0, negative, 1e±308): no
/// mutation panics `validate`, and every one it accepts runs `sim` to its end within a budget
/// proportional to its simulated time limit.
#[test]
fn mutated_manifests_never_panic_and_accepted_ones_finish() {
    let _turn = busy_turn();
    let dir = scratch("fuzz");
    let values = ["nan", "inf", "-inf", "0", "-1", "1e308", "-1e308", "1e-308"];
    let mut rng: u64 = 0x5eed_cab1;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    let manifests =
        ["launch/baxter_spiral.toml", "launch/baxter_raster_3cm.toml", "launch/prototype_raster_1p5cm.toml"];
    let (mut accepted, mut refused) = (0, 0);
    let t_all = Instant::now();
    for path in manifests {
        let base = std::fs::read_to_string(root().join(path)).unwrap();
        let dirpath = root().join(path).parent().unwrap().to_path_buf();
        let base = base.replace("\"../robots/", &format!("\"{}/../robots/", dirpath.display()));
        // The byte ranges of the numbers outside comments and strings.
        let mut numbers = Vec::new();
        for (lstart, line) in base.split_inclusive('\n').scan(0, |o, l| {
            let s = *o;
            *o += l.len();
            Some((s, l))
        }) {
            let code = line.split('#').next().unwrap_or("");
            if code.trim_start().starts_with('[') || !code.contains('=') || code.contains('"') {
                continue;
            }
            let bytes = code.as_bytes();
            let mut i = code.find('=').unwrap() + 1;
            while i < bytes.len() {
                if bytes[i].is_ascii_digit()
                    || (bytes[i] == b'-' && i + 1 < bytes.len() && bytes[i + 1].is_ascii_digit())
                {
                    let j = (i + 1..bytes.len())
                        .find(|&j| !(bytes[j].is_ascii_digit() || b".eE-+_".contains(&bytes[j])))
                        .unwrap_or(bytes.len());
                    numbers.push((lstart + i, lstart + j));
                    i = j;
                } else {
                    i += 1;
                }
            }
        }
        for _ in 0..25 {
            let (a, b) = numbers[(next() % numbers.len() as u64) as usize];
            let v = values[(next() % values.len() as u64) as usize];
            let text = format!("{}{}{}", &base[..a], v, &base[b..]);
            let m = write(&dir, "m.toml", &text);
            let o = cabwipe(&["validate", m.to_str().unwrap()]);
            let e = stderr(&o);
            assert!(!e.contains("panicked"), "{} → {v}: {e}", &base[a..b]);
            match o.status.code() {
                Some(0) => {
                    accepted += 1;
                    let max_s: f64 = toml::from_str::<toml::Table>(&text).unwrap()["run"]
                        .get("max_duration_s")
                        .and_then(|x| x.as_float())
                        .unwrap_or(600.0);
                    let t0 = Instant::now();
                    let mut c = cabwipe_command()
                        .args(["sim", m.to_str().unwrap(), "--json", "--quiet", "--no-compare"])
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped())
                        .spawn()
                        .unwrap();
                    // Simulated time runs well over 10× real time on one core.
                    let budget = Duration::from_secs_f64(10.0 + max_s / 5.0);
                    let status = loop {
                        if let Some(s) = c.try_wait().unwrap() {
                            break s;
                        }
                        if t0.elapsed() > budget {
                            let _ = c.kill();
                            panic!("{} → {v}: sim still running after {budget:?}", &base[a..b]);
                        }
                        std::thread::sleep(Duration::from_millis(20));
                    };
                    let mut err = String::new();
                    std::io::Read::read_to_string(c.stderr.as_mut().unwrap(), &mut err).unwrap();
                    assert!(!err.contains("panicked") && status.code() != Some(101), "{} → {v}: {err}", &base[a..b]);
                }
                Some(2) => {
                    refused += 1;
                    assert_eq!(e.lines().count(), 1, "{e}");
                }
                other => panic!("validate exited {other:?}: {e}"),
            }
        }
    }
    assert!(accepted > 0 && refused > 0, "{accepted} accepted, {refused} refused");
    eprintln!("fuzz: {accepted} accepted, {refused} refused in {:?}", t_all.elapsed());
}

/// `replay` refuses an output that is its input, and a key it cannot apply; leaves no shared
/// memory behind; and a truncated recording's cut-off outputs are not replayable, not missing.
#[test]
fn replay_refuses_what_it_cannot_do_and_leaves_nothing() {
    let _turn = busy_turn();
    let dir = scratch("replay-rel");
    let rec = dir.join("r.mcap");
    let o = cabwipe(&[
        "launch",
        "launch/prototype_raster_3cm.toml",
        "--lockstep",
        "--quiet",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let size = std::fs::metadata(&rec).unwrap().len();
    let link = dir.join("link.mcap");
    std::fs::hard_link(&rec, &link).unwrap();
    for out in [&rec, &link] {
        let o = cabwipe(&[
            "replay",
            rec.to_str().unwrap(),
            "--component",
            "ik_solver",
            "--fast",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::metadata(&rec).unwrap().len(), size, "the recording is untouched");
    let o = cabwipe(&[
        "replay",
        rec.to_str().unwrap(),
        "--component",
        "ik_solver",
        "--fast",
        "--set",
        "robot.urdf=/nonexistent",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("robot.urdf"), "{}", stderr(&o));

    // No file of the replay's graph is left (its prefix starts with cw<pid>x).
    let child = spawn_cabwipe(&["replay", rec.to_str().unwrap(), "--component", "admittance", "--fast", "--json"]);
    let pid = child.id();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let left = graph_files(&format!("cw{pid}x"));
    assert!(left.is_empty(), "left behind: {left:?}");

    // Cut the file at 60 %: the replay of what is left is bit-identical, the cut-off outputs are
    // counted apart.
    let cut = dir.join("cut.mcap");
    let bytes = std::fs::read(&rec).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let o = cabwipe(&["replay", cut.to_str().unwrap(), "--component", "ik_solver", "--fast", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}\n{}", stdout(&o), stderr(&o));
    let v = json(&o);
    let channels = v["channels"].as_object().unwrap();
    assert!(!channels.is_empty(), "nothing compared: {v}");
    for (topic, c) in channels {
        assert_eq!(c["missing"], 0, "{topic}: {c}");
        assert_eq!(c["differing"], 0, "{topic}: {c}");
        // Something of what is left was compared (the cut keeps 60 % of the run).
        assert!(c["compared"].as_u64().is_some_and(|n| n > 100), "{topic}: {c}");
    }
}

/// A recording that cannot be written (a full disk) names the file and the error in the
/// summary, and the exit status says the recording is incomplete.
#[test]
fn a_recording_that_fails_mid_run_is_reported() {
    let _turn = busy_turn();
    let o = cabwipe(&["launch", "launch/prototype_raster_3cm.toml", "--lockstep", "--quiet", "--record", "/dev/full"]);
    let (out, err) = (stdout(&o), stderr(&o));
    // Either the recorder fails before the graph starts (exit 2, nothing runs) or during the run
    // (exit 3: the run's outcome stands, its record does not); either way the file and the OS
    // error are named.
    match o.status.code() {
        Some(3) => {
            assert!(out.contains("INCOMPLETE") && out.contains("/dev/full"), "{out}");
            assert!(err.contains("recording /dev/full is incomplete"), "{err}");
        }
        Some(2) => assert!(err.contains("/dev/full") && err.contains("recorder"), "{err}"),
        other => panic!("exit {other:?}: {out}\n{err}"),
    }
    assert!(err.contains("No space left on device"), "the OS error is named: {err}");

    // A limit on the file size met in the middle of the run (set on the running recorder: the
    // graph's shared memory counts against it too): the run's outcome stands, the recording is
    // reported incomplete with the file and the OS error.
    let rec = scratch("fsize").join("r.mcap");
    let child = spawn_cabwipe(&[
        "launch",
        "launch/baxter_spiral.toml",
        "--duration",
        "4",
        "--json",
        "--quiet",
        "--record",
        rec.to_str().unwrap(),
        NO_MISSED_LIMIT[0],
        NO_MISSED_LIMIT[1],
    ]);
    let pid = wait_for_child(child.id(), "component recorder");
    std::thread::sleep(Duration::from_millis(500));
    let size = std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0);
    let lim = libc::rlimit { rlim_cur: size + 100_000, rlim_max: size + 100_000 };
    // SAFETY: prlimit on a child of ours, with a valid rlimit.
    assert_eq!(unsafe { libc::prlimit(pid as i32, libc::RLIMIT_FSIZE, &lim, std::ptr::null_mut()) }, 0);
    let o = child.wait_with_output().unwrap();
    // Stopped by --duration, the pattern is not completed: exit 1 (3 is for a completed run).
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("is incomplete"), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}");
    let e = v["recording"]["recorder_error"].as_str().unwrap_or_default().to_string();
    assert!(e.contains("r.mcap") && e.contains("File too large"), "{v}");
}
