//! Derived manifests: a manifest with `--set key=value` overrides (a run's, a swapped-in
//! component's) and a recording's own manifest (for `replay` and `report`), each written to a
//! private directory by one function ([`write_derived`]) — the overrides applied, the paths
//! relative to the original's folder made absolute — and loaded like any manifest. Also opening
//! a recording (a file cut short is read up to its last complete chunk, with a warning).

use crate::manifest::Manifest;
use crate::tempdir::TempDir;
use anyhow::{bail, Context, Result};
use cabwipe_recording::{Recording, ATTACH_MANIFEST, ATTACH_URDF};
use std::path::{Path, PathBuf};

/// `table` with `sets` applied and its relative paths made absolute against `base` (the folder
/// the original manifest is in), then `last` done to it, written as `dir/manifest.toml`.
fn write_derived(
    mut table: toml::Table,
    sets: &[String],
    base: Option<&Path>,
    last: impl FnOnce(&mut toml::Table),
    dir: &Path,
) -> Result<PathBuf> {
    // A law's settings over the manifest, the sets over both (`crate::laws`).
    crate::sets::apply_sets(&mut table, sets)?;
    crate::laws::resolve(&mut table).map_err(anyhow::Error::msg)?;
    crate::sets::apply_sets(&mut table, sets)?;
    if let Some(base) = base {
        absolute_paths(&mut table, base);
    }
    last(&mut table);
    let out = dir.join("manifest.toml");
    std::fs::write(&out, toml::to_string(&table)?).with_context(|| format!("cannot write {}", out.display()))?;
    Ok(out)
}

/// The manifest a replacement (or a `sim --set` run) runs with: the original, with `sets` and
/// `backend` applied, written to `dir` with its relative paths made absolute. Checked like any
/// manifest.
pub fn override_manifest(
    original: &Path,
    sets: &[String],
    backend: Option<&str>,
    stage: &str,
    dir: &Path,
) -> Result<PathBuf> {
    let text = std::fs::read_to_string(original).with_context(|| format!("cannot read {}", original.display()))?;
    let table: toml::Table = toml::from_str(&text).with_context(|| format!("{} does not parse", original.display()))?;
    // Relative paths in it are relative to the original's directory, wherever the copy goes.
    let base = std::fs::canonicalize(original)
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| original.parent().unwrap_or(Path::new(".")).to_path_buf());
    let mut all: Vec<String> = sets.to_vec();
    if let Some(b) = backend {
        all.push(format!("{stage}.backend=\"{b}\""));
    }
    let out = write_derived(table, &all, Some(&base), |_| {}, dir)?;
    Manifest::load(&out)
        .map_err(|e| anyhow::anyhow!("the manifest with {} is invalid: {}", all.join(", "), e.what()))?;
    Ok(out)
}

/// A manifest as a command runs it: the file itself, or with `sets` a derived copy (written by
/// [`override_manifest`] into a scratch folder that lives as long as the returned guard: the
/// components of a launch read it from there).
pub fn load_with_sets(path: &Path, sets: &[String]) -> Result<(Manifest, Option<TempDir>)> {
    if sets.is_empty() {
        return Ok((Manifest::load(path)?, None));
    }
    let dir = TempDir::new("manifest")?;
    let m = Manifest::load(&override_manifest(path, sets, None, "", &dir.0)?)?;
    Ok((m, Some(dir)))
}

/// `<stem>.<suffix>` beside `path` (a manifest's tuned or calibrated copy, a state file, a figure).
pub fn beside(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("manifest");
    path.parent().unwrap_or(Path::new(".")).join(format!("{stem}.{suffix}"))
}

/// Where a command writes its copy of `manifest` (`what`: "tuned", "calibrated"): `out`, or
/// `<stem>.<suffix>` beside it — in the manifest's folder either way, where its relative paths
/// hold.
pub fn copy_path(manifest: &Path, out: Option<&Path>, suffix: &str, what: &str) -> Result<PathBuf> {
    let Some(out) = out else { return Ok(beside(manifest, suffix)) };
    let dir = manifest.parent().unwrap_or(Path::new("."));
    let canon = |p: &Path| std::fs::canonicalize(if p.as_os_str().is_empty() { Path::new(".") } else { p }).ok();
    let out_dir = out.parent().unwrap_or(Path::new("."));
    if canon(out_dir).is_none() || canon(out_dir) != canon(dir) {
        bail!(
            "--out {}: write the {what} manifest into the manifest's folder {} (its paths are relative to it)",
            out.display(),
            dir.display()
        );
    }
    Ok(out.to_path_buf())
}

/// Reads a recording; a file that was not closed cleanly is read as far as it goes, and the user
/// is told.
pub fn open(path: &Path) -> Result<Recording> {
    let r = Recording::open(path)?;
    if !r.clean {
        eprintln!(
            "warning: {} was not closed cleanly ({}); using the {} messages before that",
            path.display(),
            r.problem.as_deref().unwrap_or("no footer"),
            r.messages.len()
        );
    }
    Ok(r)
}

/// The recording's manifest, with `sets` applied, loaded from `dir` (with the URDF beside it).
pub fn manifest(rec: &Recording, sets: &[String], dir: &Path) -> Result<Manifest> {
    // The robot is the recorded one: its URDF comes from the recording, whatever the key says.
    if let Some(kv) = sets.iter().find(|kv| kv.split_once('=').is_some_and(|(k, _)| k.trim() == "robot.urdf")) {
        bail!("--set `{kv}`: a replay runs with the URDF recorded in the file; robot.urdf cannot be changed");
    }
    let text = rec.attachment_text(ATTACH_MANIFEST)?;
    let urdf = rec.attachment_text(ATTACH_URDF)?;
    let table: toml::Table = toml::from_str(&text)
        .with_context(|| format!("{}: the recorded manifest does not parse", rec.path.display()))?;
    // Its paths were relative to where the run's manifest was; the URDF is the recorded one,
    // written beside the copy.
    let from = rec.metadata[cabwipe_recording::META_RUN].get("manifest_dir").map(PathBuf::from);
    let beside = |t: &mut toml::Table| {
        if let toml::Value::Table(r) = t.entry("robot").or_insert_with(|| toml::Value::Table(toml::Table::new())) {
            r.insert("urdf".into(), toml::Value::String("robot.urdf".into()));
        }
    };
    let mpath = write_derived(table, sets, from.as_deref(), beside, dir)?;
    std::fs::write(dir.join("robot.urdf"), urdf).with_context(|| format!("cannot write into {}", dir.display()))?;
    Manifest::load(&mpath).map_err(|e| {
        let what = e.what();
        if sets.is_empty() {
            anyhow::anyhow!("{}: the recorded manifest is invalid: {what}", rec.path.display())
        } else {
            anyhow::anyhow!("--set {}: {what}", sets.join(" --set "))
        }
    })
}

/// Every path of a manifest that is relative to its folder, made absolute against `base`: the
/// URDF, a replayed recording, replaced components' and user nodes' programs (those named by a
/// path, not looked up on PATH) and Python scripts.
fn absolute_paths(table: &mut toml::Table, base: &Path) {
    let join = |v: &mut toml::Value| {
        if let toml::Value::String(p) = v {
            *p = base.join(&*p).display().to_string();
        }
    };
    let program = |cmd: Option<&mut toml::Value>| {
        if let Some(toml::Value::String(p)) = cmd.and_then(|c| c.as_array_mut()).and_then(|a| a.first_mut()) {
            if p.contains('/') {
                *p = base.join(&*p).display().to_string();
            }
        }
    };
    if let Some(r) = table.get_mut("robot").and_then(|v| v.get_mut("urdf")) {
        join(r);
    }
    if let Some(f) = table.get_mut("sensor").and_then(|v| v.get_mut("replay_file")) {
        join(f);
    }
    let Some(launch) = table.get_mut("launch").and_then(|v| v.as_table_mut()) else { return };
    if let Some(components) = launch.get_mut("components").and_then(|v| v.as_table_mut()) {
        for (_, c) in components.iter_mut() {
            program(c.get_mut("command"));
        }
    }
    if let Some(nodes) = launch.get_mut("node").and_then(|v| v.as_array_mut()) {
        for n in nodes {
            program(n.get_mut("command"));
            if let Some(py) = n.get_mut("python") {
                join(py);
            }
        }
    }
}

/// The recording's manifest, changed by `edit`, written to `out` for the user to run: `header`
/// (comment lines) on top, the recorded URDF beside it as `<stem>.urdf`, its other relative paths
/// made absolute. Checked like any manifest before it is left there.
pub fn write_from_recording(
    rec: &Recording,
    out: &Path,
    header: &str,
    edit: impl FnOnce(&mut toml::Table),
) -> Result<()> {
    let text = rec.attachment_text(ATTACH_MANIFEST)?;
    let urdf = rec.attachment_text(ATTACH_URDF)?;
    let mut table: toml::Table = toml::from_str(&text)
        .with_context(|| format!("{}: the recorded manifest does not parse", rec.path.display()))?;
    if let Some(from) = rec.metadata[cabwipe_recording::META_RUN].get("manifest_dir") {
        absolute_paths(&mut table, Path::new(from));
    }
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "rewipe".into());
    let urdf_name = format!("{stem}.urdf");
    if let toml::Value::Table(r) = table.entry("robot").or_insert_with(|| toml::Value::Table(toml::Table::new())) {
        r.insert("urdf".into(), toml::Value::String(urdf_name.clone()));
    }
    edit(&mut table);
    let dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::write(dir.join(&urdf_name), urdf)
        .with_context(|| format!("cannot write {}", dir.join(&urdf_name).display()))?;
    let body = toml::to_string(&table)?;
    std::fs::write(out, format!("{header}\n{body}")).with_context(|| format!("cannot write {}", out.display()))?;
    Manifest::load(out)
        .map_err(|e| anyhow::anyhow!("{}: the manifest written is invalid: {}", out.display(), e.what()))?;
    Ok(())
}
