//! Starting a launch's components in order, waiting for their nodes, and the ordered stop
//! (actuator bridge first). One process is started by `crate::process`.

use super::*;
use crate::logs::RunLogs;

/// Starts the graph in order: the recorder first (it must be subscribed before anything is
/// published), then everything but the plant, then the plant once the others are listening. In
/// lockstep the plant comes first instead: it publishes nothing until every peer has said that its
/// ports are open, and it must be listening to hear them (the word is sent once and not kept for
/// a late reader). `procs` holds what was started, also on an error (so that it is stopped).
pub(super) fn start_all(
    planned: &[Planned],
    opts: &SpawnOptions,
    graph: &Graph,
    node: &cabwipe_runtime::GraphNode,
    lockstep: bool,
    record: bool,
    procs: &mut Vec<Proc>,
) -> Result<()> {
    let sim_plan = planned.iter().find(|p| p.is(Component::Sim));
    if let Some(p) = sim_plan.filter(|_| lockstep) {
        procs.push(Proc::start(p, opts)?);
        wait_for_nodes(graph, procs, Duration::from_secs(10))?;
        wait_for_plant_listening(graph, node, procs, Duration::from_secs(10))?;
    }
    if record {
        let rec = Planned {
            node: crate::process::Node::Stage(Component::Recorder),
            command: None,
            restart: Restart::Never,
            max_restarts: 0,
            backoff_ms: 0,
        };
        procs.push(Proc::start(&rec, opts)?);
        wait_for_nodes(graph, procs, Duration::from_secs(10))?;
    }
    for p in planned.iter().filter(|p| !p.is(Component::Sim)) {
        procs.push(Proc::start(p, opts)?);
    }
    wait_for_nodes(graph, procs, Duration::from_secs(10))?;
    if let Some(p) = sim_plan.filter(|_| !lockstep) {
        procs.push(Proc::start(p, opts)?);
    }
    Ok(())
}

/// Lockstep: waits until the plant sleeps on the peers' words ([`LOCKSTEP_SKIP`]'s wake-up has a
/// listener), or it died, or the timeout. Its node alone says too little: on a loaded machine the
/// plant may still be building its model and emulators when the first peer says it is ready —
/// a word lost then left the plant waiting for it until the stall timeout ended the run.
fn wait_for_plant_listening(
    graph: &Graph,
    node: &cabwipe_runtime::GraphNode,
    procs: &mut [Proc],
    timeout: Duration,
) -> Result<()> {
    let t0 = Instant::now();
    let listeners = cabwipe_runtime::listeners(node, graph, LOCKSTEP_SKIP)?;
    while listeners() == 0 {
        if let Some(why) = procs.iter_mut().find_map(exited_while_starting) {
            bail!(why);
        }
        if t0.elapsed() > timeout {
            bail!("the plant did not listen for its peers within {timeout:?} (lockstep)");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Waits until every started component's node is alive in the graph (its ports are opened right
/// after), or a component died, or the timeout.
pub(super) fn wait_for_nodes(graph: &Graph, procs: &mut [Proc], timeout: Duration) -> Result<()> {
    let t0 = Instant::now();
    loop {
        let alive = graph.alive_nodes();
        if procs.iter().all(|p| alive.iter().any(|n| n == p.plan.name()) || p.plan.command.is_some()) {
            // Let the ports open after the node.
            std::thread::sleep(Duration::from_millis(100));
            return Ok(());
        }
        // A component that is not restarted (the recorder) and exits while starting: its own
        // last words say why. The others are restarted by the supervisor once it runs.
        if let Some(why) = procs.iter_mut().filter(|p| p.plan.restart == Restart::Never).find_map(exited_while_starting)
        {
            bail!(why);
        }
        if t0.elapsed() > timeout {
            // Each with its last words, if it said any (a device it could not set up).
            let missing: Vec<String> = procs
                .iter()
                .filter(|p| !alive.iter().any(|n| n == p.plan.name()))
                .map(|p| match p.last_error.lock().map(|e| e.clone()).unwrap_or_default() {
                    e if e.is_empty() => p.plan.name().to_string(),
                    e => format!("{} ({e})", p.plan.name()),
                })
                .collect();
            bail!("components did not start within {:?}: {}", timeout, missing.join(", "));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Why `p` is gone, if it exited while the graph was starting: its status and its own last
/// words.
fn exited_while_starting(p: &mut Proc) -> Option<String> {
    let status = p.child.as_mut().and_then(|c| c.try_wait().ok().flatten())?;
    // Give its stderr reader a moment to take the last line.
    std::thread::sleep(Duration::from_millis(50));
    let err = p.last_error.lock().map(|e| e.clone()).unwrap_or_default();
    let err = if err.is_empty() { "no message" } else { &err };
    Some(format!("component `{}` exited while starting ({status}): {err}", p.plan.name()))
}

/// Orderly stop: the actuator bridge first (it commands zero velocity as it exits), then the
/// rest; SIGKILL for anything still there after a grace period. Returns false if something had
/// to be killed.
pub(super) fn stop_all(procs: &mut [Proc]) -> bool {
    let mut clean = true;
    let order = [Component::ActuatorBridge];
    for first in order {
        for p in procs.iter_mut().filter(|p| p.plan.is(first)) {
            clean &= stop_one(p, Duration::from_secs(2));
        }
    }
    let rest = |p: &&mut Proc| !p.plan.is(Component::Recorder);
    for p in procs.iter().filter(|p| p.child.is_some() && !p.plan.is(Component::Recorder)) {
        signal(p.pid, libc::SIGTERM);
    }
    for p in procs.iter_mut().filter(rest) {
        clean &= stop_one(p, Duration::from_secs(3));
    }
    // The recorder last: it has seen everything the others published, and closes its file.
    for p in procs.iter_mut().filter(|p| p.plan.is(Component::Recorder)) {
        clean &= stop_one(p, Duration::from_secs(10));
    }
    clean
}

pub(super) fn stop_one(p: &mut Proc, grace: Duration) -> bool {
    let Some(child) = p.child.as_mut() else { return true };
    signal(p.pid, libc::SIGTERM);
    let t0 = Instant::now();
    loop {
        if let Ok(Some(_)) = child.try_wait() {
            p.child = None;
            return true;
        }
        if t0.elapsed() > grace {
            let _ = child.kill();
            let _ = child.wait();
            p.child = None;
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The live view (`launch --live`): `cabwipe live` in the graph, not supervised (it is not in the
/// data path, and its death changes nothing for the robot). Returns once it listens, with the
/// address it serves; a view that cannot listen (address in use) fails the launch by name.
pub(super) fn start_live(
    addr: &str,
    manifest: &std::path::Path,
    graph: &Graph,
    logs: &RunLogs,
) -> Result<(Child, String)> {
    let (child, line) =
        start_extra(&["live", "--addr", addr], manifest, graph, ("live view: ", "the live view"), logs)?;
    Ok((child, line.split_whitespace().next().unwrap_or(&line).to_string()))
}

/// `cabwipe <args> --manifest M` beside the graph (the live view, the ROS 2 views), once it has
/// printed its line starting with `ready` (returned without it); `what` names it in errors. Its
/// output goes to the run's log folder as `<args[0]>.log`.
pub(super) fn start_extra(
    args: &[&str],
    manifest: &std::path::Path,
    graph: &Graph,
    (ready, what): (&str, &str),
    logs: &RunLogs,
) -> Result<(Child, String)> {
    let mut c = std::process::Command::new(std::env::current_exe()?);
    c.args(args).arg("--manifest").arg(manifest);
    crate::process::graph_env(&mut c, graph);
    crate::process::die_with_parent(&mut c);
    c.stdin(std::process::Stdio::null()).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped());
    let mut child = c.spawn().map_err(|e| anyhow::anyhow!("cannot start {what}: {e}"))?;
    let (out, err) = (child.stdout.take(), child.stderr.take());
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let last = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    logs.follow(args[0], &format!("pid {}", child.id()), out, err, last, Some(tx))?;
    let mut last = String::new();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(10) {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(line) => {
                if let Some(rest) = line.strip_prefix(ready) {
                    return Ok((child, rest.to_string()));
                }
                if line.starts_with("warning:") {
                    eprintln!("{line}");
                }
                last = line;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    let why = last.strip_prefix("error: ").unwrap_or(&last);
    bail!("{what} did not start: {}", if why.is_empty() { "no message" } else { why })
}
