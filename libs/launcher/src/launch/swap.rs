//! The swap coordinator: a `cabwipe swap` request started (the replacement spawned beside the
//! running component, make-before-break), followed until the replacement's output is seen (then
//! the old process is stopped) or the swap is abandoned, and the witness that measures its gap.

use super::*;

/// Per monitored service: the newest publisher generation seen, and the largest run of samples
/// skipped (consecutive messages whose sample numbers are not consecutive) since `track`.
#[derive(Default)]
pub(super) struct Witness {
    /// Messages seen per service.
    pub(super) seen: BTreeMap<&'static str, u64>,
    pub(super) newest_generation: BTreeMap<&'static str, u32>,
    pub(super) last_sample: BTreeMap<&'static str, u64>,
    pub(super) max_skip: BTreeMap<&'static str, u64>,
}

impl Witness {
    pub(super) fn observe(&mut self, service: &'static str, h: &Header) {
        *self.seen.entry(service).or_default() += 1;
        let g = self.newest_generation.entry(service).or_default();
        *g = (*g).max(h.generation);
        if let Some(last) = self.last_sample.get(service) {
            if h.source_seq > *last {
                let skip = h.source_seq - last - 1;
                if let Some(m) = self.max_skip.get_mut(service) {
                    *m = (*m).max(skip);
                }
            }
        }
        let l = self.last_sample.entry(service).or_insert(h.source_seq);
        *l = (*l).max(h.source_seq);
    }

    /// Starts measuring the skips of `service`.
    pub(super) fn track(&mut self, service: &'static str) {
        self.max_skip.insert(service, 0);
    }

    pub(super) fn skip(&self, service: &'static str) -> u64 {
        self.max_skip.get(service).copied().unwrap_or(0)
    }
}

/// The service that shows a component is publishing, and whose samples tell whether the swap
/// left a control cycle without a fresh sample downstream: the sensor's is the contact state
/// (what frame_transform made of the samples it accepted).
pub(super) fn swap_failure(generation: Option<u32>, why: &str) -> SwapResponse {
    SwapResponse {
        ok: 0,
        old_generation: 0,
        new_generation: generation.unwrap_or(0),
        old_pid: 0,
        new_pid: 0,
        refused: 0,
        gap_cycles: 0,
        duration_us: 0,
        message: text_field(why),
    }
}

/// A replacement started and not yet in charge.
pub(super) struct SwapInProgress {
    pub(super) request: cabwipe_runtime::ControlRequest,
    /// The component's name, and the services of [`Component::swap_witness`] (a user node's
    /// first output, both).
    pub(super) name: &'static str,
    pub(super) own: &'static str,
    pub(super) downstream: &'static str,
    /// A user node's plan with the swap's parameters, which the component keeps once swapped.
    pub(super) plan: Option<Planned>,
    pub(super) index: usize,
    /// The replacement's process, until it moves into the component's `Proc`.
    pub(super) child: Option<Child>,
    pub(super) pid: u32,
    pub(super) generation: u32,
    pub(super) last_error: Arc<Mutex<String>>,
    pub(super) manifest: Option<(PathBuf, crate::tempdir::TempDir)>,
    pub(super) started: Instant,
    pub(super) deadline: Instant,
    /// When the old process was stopped (and the downstream messages seen by then), the old
    /// generation and pid.
    pub(super) handed_over: Option<(Instant, u64, u32, u32)>,
}

pub(super) struct SwapDone {
    pub(super) response: SwapResponse,
}

impl SwapDone {
    pub(super) fn summary(&self, name: &str) -> serde_json::Value {
        let r = &self.response;
        serde_json::json!({
            "component": name,
            "ok": r.ok == 1,
            "old_generation": r.old_generation,
            "new_generation": r.new_generation,
            "gap_cycles": r.gap_cycles,
            "duration_ms": r.duration_us as f64 / 1e3,
            "message": field_text(&r.message),
        })
    }
}

type Refused = Box<(cabwipe_runtime::ControlRequest, String)>;

/// Starts the replacement a request asks for; on a bad request, gives the request back with why.
/// The swaps of one launch: the one in progress, the processes being retired, and what each
/// swap came to (the summary's `swaps`).
#[derive(Default)]
pub(super) struct Coordinator {
    current: Option<SwapInProgress>,
    retiring: Vec<(Child, Instant)>,
    pub(super) summaries: Vec<serde_json::Value>,
}

impl Coordinator {
    /// The index of the component being swapped, if one is.
    pub(super) fn swapping(&self) -> Option<usize> {
        self.current.as_ref().map(|s| s.index)
    }

    /// One supervision tick: retired processes reaped (killed after 3 s), a new request taken
    /// (refused while another swap runs), the swap in progress followed. Returns the stage whose
    /// swap ended now.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn tick(
        &mut self,
        control: &cabwipe_runtime::ControlServer,
        procs: &mut [Proc],
        opts: &SpawnOptions,
        m: &Manifest,
        gm: &GraphMetrics,
        counts: &BTreeMap<&'static str, u64>,
        witness: &mut Witness,
    ) -> Option<&'static str> {
        self.retiring.retain_mut(|(c, since)| match c.try_wait() {
            Ok(Some(_)) => false,
            _ if since.elapsed() > Duration::from_secs(3) => {
                let _ = c.kill();
                let _ = c.wait();
                false
            }
            _ => true,
        });
        if let Some(req) = control.receive() {
            if self.current.is_some() {
                cabwipe_runtime::answer(
                    req,
                    swap_failure(None, "another swap is in progress; try again when it is done"),
                );
            } else {
                match start_swap(req, procs, opts, m, gm, counts, witness) {
                    Ok(s) => self.current = Some(s),
                    Err(refused) => {
                        let (req, e) = *refused;
                        let name = field_text(&req.payload().component);
                        self.summaries.push(serde_json::json!({ "component": name, "ok": false, "message": e }));
                        cabwipe_runtime::answer(req, SwapResponse { refused: 1, ..swap_failure(None, &e) })
                    }
                }
            }
        }
        let done = self.current.as_mut().and_then(|s| s.progress(procs, witness, &mut self.retiring))?;
        let s = self.current.take().expect("a swap in progress");
        let pr = &mut procs[s.index];
        if done.response.ok == 0 && pr.child.is_none() && pr.state != State::Failed {
            // The old process died during a swap that then failed: restart it as usual, its
            // generation past the abandoned replacement's.
            pr.generation = pr.generation.max(s.generation);
            pr.state = State::RestartingAt(Instant::now());
        }
        self.summaries.push(done.summary(s.name));
        cabwipe_runtime::answer(s.request, done.response);
        Some(s.name)
    }

    /// The launch is ending: the swap in progress is abandoned (its replacement killed, the
    /// requester told), and what is being retired is killed.
    pub(super) fn finish(&mut self) {
        if let Some(mut s) = self.current.take() {
            if let Some(mut c) = s.child.take() {
                let _ = c.kill();
                let _ = c.wait();
            }
            cabwipe_runtime::answer(s.request, swap_failure(Some(s.generation), "the launch stopped during the swap"));
        }
        for (mut c, _) in self.retiring.drain(..) {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

pub(super) fn start_swap(
    req: cabwipe_runtime::ControlRequest,
    procs: &mut [Proc],
    opts: &SpawnOptions,
    m: &Manifest,
    gm: &GraphMetrics,
    counts: &BTreeMap<&'static str, u64>,
    witness: &mut Witness,
) -> std::result::Result<SwapInProgress, Refused> {
    let r = *req.payload();
    let name = field_text(&r.component);
    let sets: Vec<String> = field_text(&r.sets).lines().filter(|l| !l.trim().is_empty()).map(String::from).collect();
    let backend = field_text(&r.backend);
    if let Some(index) = procs.iter().position(|p| p.plan.user().is_some_and(|u| u.name() == name)) {
        return start_user_swap(req, procs, index, opts, &sets, &backend, witness);
    }
    let Some(stage) = Component::from_name(&name).filter(|s| !matches!(s, Component::Sim | Component::Recorder)) else {
        return Err(Box::new((req, format!("`{name}` is not a component that can be swapped (sensor, frame_transform, admittance, path_tracker, ik_solver, actuator_bridge, or a user node)"))));
    };
    let Some(index) = procs.iter().position(|p| p.plan.is(stage)) else {
        return Err(Box::new((req, format!("`{name}` is not running in this launch"))));
    };
    if procs[index].child.is_none() {
        return Err(Box::new((req, format!("`{name}` is not running now ({})", procs[index].state.name()))));
    }
    let manifest = if sets.is_empty() && backend.is_empty() {
        procs[index].swapped.as_ref().map(|(p, _)| p.clone()).map(|p| (p, None))
    } else {
        let dir = match crate::tempdir::TempDir::new("swap") {
            Ok(d) => d,
            Err(e) => return Err(Box::new((req, e.to_string()))),
        };
        let original = procs[index].swapped.as_ref().map_or(m.path.clone(), |(p, _)| p.clone());
        let backend = (!backend.is_empty()).then_some(backend.as_str());
        match cabwipe_config::derived::override_manifest(&original, &sets, backend, stage.name(), &dir.0) {
            Ok(p) => Some((p, Some(dir))),
            Err(e) => return Err(Box::new((req, format!("{e:#}")))),
        }
    };
    let generation = procs[index].generation + 1;
    // A replacement with other settings starts afresh where its settings are its state (a replay
    // sensor given a recording plays it from the start); the tracker and the tare carry over.
    let changed = !(sets.is_empty() && backend.is_empty());
    let resume = resume_state(stage, gm, counts).filter(|r| !(changed && r.starts_with("played=")));
    let o = match &manifest {
        Some((p, _)) => opts.with_manifest(p),
        None => opts.with_manifest(opts.manifest),
    };
    let (child, last_error) = match spawn(&procs[index].plan, &o, generation, resume) {
        Ok(x) => x,
        Err(e) => return Err(Box::new((req, format!("cannot start the replacement: {e}")))),
    };
    let (own, downstream) = Component::swap_witness(stage);
    witness.track(downstream);
    let timeout = Duration::from_millis(u64::from(r.timeout_ms.max(100)));
    Ok(SwapInProgress {
        request: req,
        name: stage.name(),
        own,
        downstream,
        plan: None,
        index,
        pid: child.id(),
        child: Some(child),
        generation,
        last_error,
        manifest: manifest.and_then(|(p, d)| d.map(|d| (p, d))),
        started: Instant::now(),
        deadline: Instant::now() + timeout,
        handed_over: None,
    })
}

/// A user node's swap: the same program, a new generation, with `params.KEY=VALUE` sets applied
/// to its parameters; it has taken over once its first output carries the new generation.
fn start_user_swap(
    req: cabwipe_runtime::ControlRequest,
    procs: &mut [Proc],
    index: usize,
    opts: &SpawnOptions,
    sets: &[String],
    backend: &str,
    witness: &mut Witness,
) -> std::result::Result<SwapInProgress, Refused> {
    let pr = &procs[index];
    let mut u = pr.plan.user().expect("a user node").clone();
    if pr.child.is_none() {
        return Err(Box::new((req, format!("`{}` is not running now ({})", u.name(), pr.state.name()))));
    }
    if !backend.is_empty() {
        return Err(Box::new((req, format!("`{}` is a user node: it has no backends", u.name()))));
    }
    if let Err(e) = crate::nodes::set_params(&mut u, sets) {
        return Err(Box::new((req, e)));
    }
    let Some(first) = u.spec.outputs.first() else {
        return Err(Box::new((req, format!("`{}` publishes nothing: a swap could not see it take over", u.name()))));
    };
    let own = crate::nodes::intern(&first.service);
    let plan = Planned { node: crate::process::Node::User(Arc::new(u)), ..pr.plan.clone() };
    let generation = pr.generation + 1;
    let (child, last_error) = match spawn(&plan, opts, generation, None) {
        Ok(x) => x,
        Err(e) => return Err(Box::new((req, format!("cannot start the replacement: {e}")))),
    };
    witness.track(own);
    let timeout = Duration::from_millis(u64::from(req.payload().timeout_ms.max(100)));
    Ok(SwapInProgress {
        request: req,
        name: plan.static_name(),
        own,
        downstream: own,
        plan: Some(plan),
        index,
        pid: child.id(),
        child: Some(child),
        generation,
        last_error,
        manifest: None,
        started: Instant::now(),
        deadline: Instant::now() + timeout,
        handed_over: None,
    })
}

impl SwapInProgress {
    /// One supervision tick; `Some` when the swap is over (done or abandoned).
    pub(super) fn progress(
        &mut self,
        procs: &mut [Proc],
        witness: &Witness,
        retiring: &mut Vec<(Child, Instant)>,
    ) -> Option<SwapDone> {
        let (own, downstream) = (self.own, self.downstream);
        if let Some((t, seen, old_gen, old_pid)) = self.handed_over {
            // Watch 20 more samples downstream (or 2 s) before reporting the gap.
            let now_seen = witness.seen.get(downstream).copied().unwrap_or(0);
            if now_seen < seen + 20 && t.elapsed() < Duration::from_secs(2) {
                return None;
            }
            return Some(SwapDone {
                response: SwapResponse {
                    ok: 1,
                    old_generation: old_gen,
                    new_generation: self.generation,
                    old_pid,
                    new_pid: self.pid,
                    refused: 0,
                    gap_cycles: witness.skip(downstream),
                    duration_us: (t - self.started).as_micros() as u64,
                    message: text_field(&format!("{} swapped", self.name)),
                },
            });
        }
        if let Some(Ok(Some(status))) = self.child.as_mut().map(|c| c.try_wait()) {
            let err = super::supervisor::last_words(&self.last_error);
            return Some(SwapDone {
                response: swap_failure(
                    Some(self.generation),
                    &format!(
                        "the replacement exited ({status}) before taking over: {err}; the old process keeps running"
                    ),
                ),
            });
        }
        if witness.newest_generation.get(own).is_some_and(|g| *g >= self.generation) {
            // The replacement publishes: it takes over, the old process goes.
            let pr = &mut procs[self.index];
            let old_gen = pr.generation;
            let old_pid = pr.pid;
            if let Some(old) = pr.child.take() {
                signal(old_pid, libc::SIGTERM);
                retiring.push((old, Instant::now()));
            }
            pr.child = self.child.take();
            pr.pid = self.pid;
            pr.generation = self.generation;
            pr.last_error = self.last_error.clone();
            pr.state = State::Running;
            if let Some(mf) = self.manifest.take() {
                pr.swapped = Some(mf);
            }
            if let Some(plan) = self.plan.take() {
                pr.plan = plan;
            }
            self.handed_over =
                Some((Instant::now(), witness.seen.get(downstream).copied().unwrap_or(0), old_gen, old_pid));
            return None;
        }
        if Instant::now() > self.deadline {
            if let Some(mut c) = self.child.take() {
                let _ = c.kill();
                let _ = c.wait();
            }
            return Some(SwapDone {
                response: swap_failure(
                    Some(self.generation),
                    &format!(
                        "the replacement did not publish within {:.1} s; abandoned, the old process keeps running",
                        (self.deadline - self.started).as_secs_f64()
                    ),
                ),
            });
        }
        None
    }
}
