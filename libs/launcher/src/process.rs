//! One component process: what it is (`Planned`), its command line, CPU pinning and real-time
//! priority, death with its parent (PR_SET_PDEATHSIG), its stderr's last line kept — shared by
//! the launcher and replay, which both start stages.

use anyhow::Result;
use cabwipe_graph::Component;
use cabwipe_runtime::Graph;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};

use cabwipe_config::nodes::NodeSpec;
pub use cabwipe_config::plan::{executable, on_path, Node, Planned};

/// What every component of one launch is started with.
pub struct SpawnOptions<'a> {
    pub manifest: &'a Path,
    pub graph: &'a Graph,
    pub seed: Option<u64>,
    pub lockstep: bool,
    pub rt_priority: i32,
    pub cpus: Vec<usize>,
    pub record: Option<PathBuf>,
    pub uds_dir: Option<PathBuf>,
    /// Lockstep: the components the plant waits for before its first sample (built-in ones
    /// only: they say when their ports are open; see `crate::skips`).
    pub lockstep_peers: Vec<String>,
    /// Passive observers of the graph (`launch --observers`), which Unix-socket publishers send to.
    pub observers: usize,
    /// Bytes per cycle of the sensor's large stream to observer 0 (`crate::payload`).
    pub payload_bytes: usize,
    /// `launch --host`: the host whose share this is (the gateway's `CABWIPE_HOST`).
    pub host: Option<String>,
    /// The launch's log folder, which each process's stdout and stderr go to (none: stdout
    /// discarded, stderr's last line kept).
    pub logs: Option<Arc<crate::logs::RunLogs>>,
}

impl SpawnOptions<'_> {
    /// The same options with another manifest (a swapped component's).
    pub fn with_manifest<'b>(&'b self, manifest: &'b Path) -> SpawnOptions<'b> {
        SpawnOptions {
            manifest,
            graph: self.graph,
            seed: self.seed,
            lockstep: self.lockstep,
            rt_priority: self.rt_priority,
            cpus: self.cpus.clone(),
            record: self.record.clone(),
            uds_dir: self.uds_dir.clone(),
            lockstep_peers: self.lockstep_peers.clone(),
            observers: self.observers,
            payload_bytes: self.payload_bytes,
            host: self.host.clone(),
            logs: self.logs.clone(),
        }
    }
}

impl<'a> SpawnOptions<'a> {
    /// For a component started on its own, outside a launch (a replayed stage, a calibration's
    /// sensor and bridge): real time, no recording, no observers, no scheduling.
    pub fn alone(manifest: &'a Path, graph: &'a Graph, seed: u64) -> SpawnOptions<'a> {
        SpawnOptions {
            manifest,
            graph,
            seed: Some(seed),
            lockstep: false,
            lockstep_peers: Vec::new(),
            rt_priority: 0,
            cpus: Vec::new(),
            record: None,
            uds_dir: None,
            observers: 0,
            payload_bytes: 0,
            host: None,
            logs: None,
        }
    }
}

/// A component started on its own ([`SpawnOptions::alone`]): its process and the last line it
/// wrote to stderr.
pub struct Started {
    pub name: String,
    pub child: Child,
    pub last_error: Arc<Mutex<String>>,
}

impl Started {
    /// Why it is gone, if it exited.
    pub fn died(&mut self) -> Option<String> {
        match self.child.try_wait() {
            Ok(Some(st)) => Some(format!(
                "component `{}` exited ({st}): {}",
                self.name,
                self.last_error.lock().map(|e| e.clone()).unwrap_or_default()
            )),
            _ => None,
        }
    }
}

pub fn spawn(
    p: &Planned,
    o: &SpawnOptions,
    generation: u32,
    resume: Option<String>,
) -> Result<(Child, Arc<Mutex<String>>)> {
    let mut cmd = command(p, o, generation, resume)?;
    environment(&mut cmd, p, o, generation)?;
    let stdout = if o.logs.is_some() { Stdio::piped() } else { Stdio::null() };
    cmd.stdin(Stdio::null()).stdout(stdout).stderr(Stdio::piped());
    schedule(&mut cmd, p, o);
    let mut child = cmd.spawn()?;
    let last = Arc::new(Mutex::new(String::new()));
    let (out, err) = (child.stdout.take(), child.stderr.take());
    match &o.logs {
        Some(logs) => {
            let line: Vec<_> =
                std::iter::once(cmd.get_program()).chain(cmd.get_args()).map(|a| a.to_string_lossy()).collect();
            let header = format!("generation {generation}, pid {}: {}", child.id(), line.join(" "));
            logs.follow(p.name(), &header, out, err, last.clone(), None)?;
        }
        None => {
            if let Some(err) = err {
                crate::logs::keep_last(p.name(), err, last.clone());
            }
        }
    }
    Ok((child, last))
}

/// What every child of a launch is told of its graph: its name (the files' prefix), whether it is
/// lossless (lockstep) and how many extra readers its services admit — for the components, the
/// observers and the live view alike.
pub fn graph_env(cmd: &mut Command, graph: &Graph) {
    cmd.env(cabwipe_runtime::GRAPH_ENV, graph.prefix())
        .env(cabwipe_runtime::LOSSLESS_ENV, if graph.lossless() { "1" } else { "0" })
        .env(cabwipe_runtime::EXTRA_READERS_ENV, graph.extra_readers().to_string());
}

/// A child in its own process group (a terminal's Ctrl-C reaches the launcher only, which then
/// stops the graph in order) that dies with the launcher, however the launcher dies.
pub fn die_with_parent(cmd: &mut Command) {
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            libc::setpgid(0, 0);
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
}

/// The program and its arguments: the user's, or `cabwipe component <stage>` with the
/// launch's options.
fn command(p: &Planned, o: &SpawnOptions, generation: u32, resume: Option<String>) -> Result<Command> {
    let (manifest, seed, lockstep) = (o.manifest, o.seed, o.lockstep);
    Ok(match &p.command {
        Some(v) => {
            let mut c = Command::new(&v[0]);
            c.args(&v[1..]);
            c
        }
        None => {
            let stage = p.stage().ok_or_else(|| anyhow::anyhow!("node `{}` has no command", p.name()))?;
            let mut c = Command::new(std::env::current_exe()?);
            c.args(["component", stage.name(), "--manifest"]).arg(manifest);
            c.args(["--generation", &generation.to_string()]);
            if let Some(r) = &resume {
                c.args(["--resume", r]);
            }
            if let Some(s) = seed {
                c.args(["--seed", &s.to_string()]);
            }
            if lockstep && matches!(stage, Component::Sim | Component::Recorder) {
                c.arg("--lockstep");
            }
            if lockstep && stage == Component::Sim && !o.lockstep_peers.is_empty() {
                c.arg("--lockstep-peers").arg(o.lockstep_peers.join(","));
            }
            if let (Component::Recorder, Some(out)) = (stage, &o.record) {
                c.arg("--out").arg(out);
            }
            if let Some(d) = &o.uds_dir {
                c.arg("--uds-dir").arg(d);
            }
            c
        }
    })
}

/// The graph's environment: its prefix and QoS, the generation, the observers, the payload, the
/// host, a user node's spec and (Python) where the SDK is.
fn environment(cmd: &mut Command, p: &Planned, o: &SpawnOptions, generation: u32) -> Result<()> {
    let graph = o.graph;
    graph_env(cmd, graph);
    cmd.env("CABWIPE_GENERATION", generation.to_string())
        .env(cabwipe_graph::names::OBSERVERS_ENV, o.observers.to_string())
        .env(crate::payload::PAYLOAD_ENV, o.payload_bytes.to_string());
    if let Some(h) = &o.host {
        cmd.env(cabwipe_graph::names::HOST_ENV, h);
    }
    if let Some(u) = p.user() {
        cmd.env(crate::nodes::NODE_ENV, serde_json::to_string(&spec_in_graph(&u.spec, graph))?);
        if u.python {
            cmd.env("PYTHONPATH", crate::sdk::python_path()?).env("PYTHONUNBUFFERED", "1");
        }
    }
    Ok(())
}

/// Its own process group, death with the launcher, and the CPUs and real-time priority the
/// manifest gives it (the recorder: the other CPUs, normal priority).
fn schedule(cmd: &mut Command, p: &Planned, o: &SpawnOptions) {
    die_with_parent(cmd);
    let rt_priority = o.rt_priority;
    let parent = std::process::id() as libc::pid_t;
    // Built before fork: only the syscall runs in the child.
    // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET only write into it.
    let mut cpuset: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // The recorder is not real-time: it runs at normal priority, on the CPUs the control graph
    // was not given (all of them when the graph is not pinned or has every CPU).
    let recorder = p.is(Component::Recorder);
    // SAFETY: sysconf has no preconditions.
    let ncpu = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_CONF) }.max(1) as usize;
    let cpus: Vec<usize> = if recorder { (0..ncpu).filter(|c| !o.cpus.contains(c)).collect() } else { o.cpus.clone() };
    for &c in &cpus {
        unsafe { libc::CPU_SET(c, &mut cpuset) };
    }
    let pin = !(cpus.is_empty() || recorder && o.cpus.is_empty());
    let rt_priority = if recorder { 0 } else { rt_priority };
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            if pin {
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &cpuset);
            }
            if rt_priority > 0 {
                // Real-time scheduling where the user may have it; without the privilege the
                // component runs at normal priority (the summary's missed cycles tell).
                let param = libc::sched_param { sched_priority: rt_priority };
                libc::sched_setscheduler(0, libc::SCHED_FIFO, &param);
            }
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

pub fn signal(pid: u32, sig: i32) {
    // SAFETY: kill(2) on a pid we spawned.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

/// The spec with the QoS of every service the node opens in `graph`.
pub fn spec_in_graph(spec: &NodeSpec, graph: &Graph) -> NodeSpec {
    use cabwipe_interfaces::services::{COMPONENT_STATS, LOCKSTEP_SKIP};
    let mut s = spec.clone();
    let services = spec.inputs.iter().chain(&spec.outputs).map(|p| p.service.as_str());
    for service in services.chain([COMPONENT_STATS, LOCKSTEP_SKIP]) {
        let q = graph.service_qos(service);
        s.qos.insert(
            service.to_string(),
            serde_json::json!({
                "max_publishers": q.max_publishers,
                "max_subscribers": q.max_subscribers,
                "max_nodes": q.max_nodes,
                "buffer": q.buffer,
                "lossless": q.lossless,
                "max_notifiers": q.max_notifiers,
                "max_listeners": q.max_listeners,
            }),
        );
    }
    s
}
