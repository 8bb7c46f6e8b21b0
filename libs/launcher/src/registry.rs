//! The registry of running launches, and the manifest a swapped-in component runs with.
//!
//! Hot swap: `cabwipe swap COMPONENT [--set key=value ...] [--backend NAME]` (`cmd/swap.rs`) asks a running
//! `cabwipe launch` (over its iceoryx2 request-response control service, whose shared memory is
//! the user's own: iceoryx2 creates it owner-only) to replace a component while the graph runs.
//! Make-before-break: the replacement starts with the next generation and runs beside the old
//! process until it is seen publishing; then the old one is stopped. Downstream stages accept
//! each sample once, in order, preferring the newer generation (`interfaces::Freshness`), so
//! the overlap is invisible to them. A replacement that dies or does not publish within the
//! timeout is abandoned and the old process keeps running.
//!
//! Launches announce themselves in a per-user directory (`$TMPDIR/cabwipe-<uid>/`, mode 0700),
//! so `swap` finds the running launch without being told its graph.

use anyhow::{bail, Context, Result};
use cabwipe_interfaces::{text_field, SwapRequest, SwapResponse, CONTROL_TEXT};
use std::path::PathBuf;
use std::time::Duration;

/// The per-user directory where running launches announce themselves: `$XDG_RUNTIME_DIR/cabwipe`
/// where the session has one (private to the user by definition), else `$TMPDIR/cabwipe-<uid>`.
pub fn registry_dir() -> PathBuf {
    // SAFETY: getuid has no preconditions.
    let uid = unsafe { libc::getuid() };
    match std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        Some(d) if d.is_absolute() && d.is_dir() => d.join("cabwipe"),
        _ => std::env::temp_dir().join(format!("cabwipe-{uid}")),
    }
}

/// The registry directory, created owner-only if it is not there; refused if someone else owns
/// it or may write to it (they could then remove or forge announcements: `swap` would not find
/// the launch, or would talk to theirs).
pub fn checked_registry_dir() -> Result<PathBuf> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    let dir = registry_dir();
    if !dir.exists() {
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let meta = std::fs::symlink_metadata(&dir).with_context(|| format!("cannot read {}", dir.display()))?;
    // SAFETY: getuid has no preconditions.
    let uid = unsafe { libc::getuid() };
    if !meta.is_dir() {
        bail!("launch registry {} is not a directory (remove it)", dir.display());
    }
    if meta.uid() != uid {
        bail!(
            "launch registry {} belongs to uid {}, not to you (uid {uid}): refusing to use it (remove it, or set TMPDIR)",
            dir.display(),
            meta.uid()
        );
    }
    if meta.mode() & 0o022 != 0 {
        bail!(
            "launch registry {} is writable by others (mode {:o}): refusing to use it (chmod 700 it)",
            dir.display(),
            meta.mode() & 0o777
        );
    }
    Ok(dir)
}

/// A running launch, as announced.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct Announced {
    pub graph: String,
    pub pid: u32,
    pub manifest: String,
    pub name: String,
    /// The graph's QoS, which every process that opens its services must share (`cabwipe live`
    /// attaching to it).
    #[serde(default)]
    pub lossless: bool,
    #[serde(default)]
    pub extra_readers: usize,
}

/// Announces a launch; the file is removed by [`Announcement`]'s drop.
pub struct Announcement(PathBuf);

impl Announcement {
    pub fn new(a: &Announced) -> Result<Announcement> {
        let dir = checked_registry_dir()?;
        let p = dir.join(format!("{}.json", a.graph));
        std::fs::write(&p, serde_json::to_string(a)?).with_context(|| format!("cannot write {}", p.display()))?;
        Ok(Announcement(p))
    }
}

impl Drop for Announcement {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn alive(pid: u32) -> bool {
    // SAFETY: signal 0 only checks that the process exists.
    unsafe { libc::kill(pid as libc::pid_t, 0) == 0 }
}

/// The launches running now (announcements of dead launchers are removed).
pub fn running() -> Result<Vec<Announced>> {
    let mut out = Vec::new();
    if !registry_dir().exists() {
        return Ok(out);
    }
    let Ok(rd) = std::fs::read_dir(checked_registry_dir()?) else { return Ok(out) };
    for e in rd.flatten() {
        let p = e.path();
        let Some(a) = std::fs::read_to_string(&p).ok().and_then(|t| serde_json::from_str::<Announced>(&t).ok()) else {
            continue;
        };
        if alive(a.pid) {
            out.push(a);
        } else {
            let _ = std::fs::remove_file(&p);
        }
    }
    Ok(out)
}

/// The running launch named by `graph` — its graph id, or its run's name (`[run] name`) when
/// one launch runs under that name — or the only one.
pub fn find_launch<'a>(launches: &'a [Announced], graph: Option<&str>) -> Result<&'a Announced> {
    let listed =
        |v: &[&Announced]| v.iter().map(|l| format!("{} ({})", l.name, l.graph)).collect::<Vec<_>>().join(", ");
    let all: Vec<&Announced> = launches.iter().collect();
    Ok(match graph {
        Some(g) => {
            if let Some(l) = launches.iter().find(|l| l.graph == g) {
                return Ok(l);
            }
            let named: Vec<&Announced> = launches.iter().filter(|l| l.name == g).collect();
            match named.as_slice() {
                [one] => one,
                [] if launches.is_empty() => {
                    bail!("--graph {g}: no such launch is running (no `cabwipe launch` runs for this user)")
                }
                [] => bail!("--graph {g}: no such launch is running (by run name or id; running: {})", listed(&all)),
                many => bail!(
                    "--graph {g}: {} running launches have that name; choose one by its id ({})",
                    many.len(),
                    listed(many)
                ),
            }
        }
        None => match launches {
            [one] => one,
            [] => bail!("no `cabwipe launch` is running (for this user)"),
            many => bail!(
                "{} launches are running; choose one with --graph NAME or --graph ID ({})",
                many.len(),
                listed(&all)
            ),
        },
    })
}

/// Asks the launch of the graph `graph` to replace `component` with `sets` (`key=value`, the
/// manifest's keys) and `backend` (empty: the same), and waits for its answer: the launcher's
/// own checks refuse a bad request (`refused`), make-before-break does the rest.
pub fn request(graph: &str, component: &str, backend: &str, sets: &[String], timeout: f64) -> Result<SwapResponse> {
    let sets = sets.join("\n");
    if sets.len() >= CONTROL_TEXT {
        bail!("--set: {} bytes of overrides, at most {} fit", sets.len(), CONTROL_TEXT - 1);
    }
    let req = SwapRequest {
        component: text_field(component),
        backend: text_field(backend),
        sets: text_field(&sets),
        timeout_ms: (timeout * 1000.0) as u32,
        _reserved: 0,
    };
    let graph = cabwipe_runtime::Graph::new(graph)?;
    Ok(cabwipe_runtime::control_call(&graph, req, Duration::from_secs_f64(timeout + 10.0))?)
}

/// A swap's answer as `cabwipe swap --json` prints it.
pub fn response_json(graph: &str, component: &str, r: &SwapResponse) -> serde_json::Value {
    serde_json::json!({
        "graph": graph,
        "component": component,
        "ok": r.ok == 1,
        "old_generation": r.old_generation,
        "new_generation": r.new_generation,
        "old_pid": r.old_pid,
        "new_pid": r.new_pid,
        "gap_cycles": r.gap_cycles,
        "duration_ms": r.duration_us as f64 / 1e3,
        "message": cabwipe_interfaces::field_text(&r.message),
        "refused": r.refused == 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn launch(graph: &str, name: &str) -> Announced {
        Announced {
            graph: graph.into(),
            pid: 1,
            manifest: format!("{name}.toml"),
            name: name.into(),
            lossless: false,
            extra_readers: 0,
        }
    }

    #[test]
    fn a_launch_is_found_by_its_id_or_its_runs_name() {
        let v = [launch("cw1_", "baxter_spiral"), launch("cw2_", "prototype_raster_3cm")];
        assert_eq!(find_launch(&v, Some("cw2_")).unwrap().graph, "cw2_");
        assert_eq!(find_launch(&v, Some("baxter_spiral")).unwrap().graph, "cw1_");
        let e = find_launch(&v, Some("nope")).unwrap_err().to_string();
        assert!(e.contains("baxter_spiral (cw1_)") && e.contains("prototype_raster_3cm (cw2_)"), "{e}");
        let e = find_launch(&v, None).unwrap_err().to_string();
        assert!(e.contains("2 launches") && e.contains("baxter_spiral (cw1_)"), "{e}");
        assert!(find_launch(&[], Some("baxter_spiral")).unwrap_err().to_string().contains("no such launch"));
    }

    #[test]
    fn a_name_two_launches_share_is_refused_and_ids_still_choose() {
        let v = [launch("cw1_", "baxter_spiral"), launch("cw2_", "baxter_spiral")];
        let e = find_launch(&v, Some("baxter_spiral")).unwrap_err().to_string();
        assert!(e.contains("2 running launches have that name") && e.contains("(cw1_)") && e.contains("(cw2_)"), "{e}");
        assert_eq!(find_launch(&v, Some("cw2_")).unwrap().graph, "cw2_");
        assert_eq!(find_launch(&v[..1], None).unwrap().graph, "cw1_");
    }
}
