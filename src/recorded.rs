//! Opening a recording for `replay` and `report`: the recording itself (a file cut short is
//! read up to its last complete chunk, with a warning), and the manifest and URDF it carries,
//! written to a private directory and loaded like any manifest — with `--set key=value`
//! overrides applied and checked there.

use crate::manifest::Manifest;
use anyhow::{bail, Context, Result};
use cabwipe_recording::{Recording, ATTACH_MANIFEST, ATTACH_URDF};
use std::path::{Path, PathBuf};

/// A directory removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Result<TempDir> {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
        let d = std::env::temp_dir().join(format!("cabwipe-{tag}-{}-{nanos:x}", std::process::id()));
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        Ok(TempDir(d))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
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

/// `key=value` → (dotted key, TOML value). Values are TOML (`-0.05`, `true`, `[1, 2]`, `"x"`);
/// anything that is not valid TOML is taken as a string.
fn parse_set(kv: &str) -> Result<(Vec<String>, toml::Value)> {
    let Some((k, v)) = kv.split_once('=') else { bail!("--set `{kv}`: expected key=value (e.g. admittance.kz=-0.05)") };
    let path: Vec<String> = k.trim().split('.').map(|s| s.trim().to_string()).collect();
    if path.len() < 2 || path.iter().any(|p| p.is_empty()) {
        bail!("--set `{kv}`: the key must be section.field (e.g. admittance.kz)");
    }
    let value = match toml::from_str::<toml::Table>(&format!("v = {}", v.trim())) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(v.to_string())),
        Err(_) => toml::Value::String(v.trim().to_string()),
    };
    Ok((path, value))
}

/// Applies `key=value` overrides to a manifest table (sections created as needed; whether the
/// key exists is checked when the manifest is loaded).
pub fn apply_sets(table: &mut toml::Table, sets: &[String]) -> Result<()> {
    for kv in sets {
        let (path, value) = parse_set(kv)?;
        let mut t = &mut *table;
        for p in &path[..path.len() - 1] {
            let entry = t.entry(p.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = match entry {
                toml::Value::Table(t) => t,
                _ => bail!("--set `{kv}`: `{p}` is a value, not a section"),
            };
        }
        t.insert(path[path.len() - 1].clone(), value);
    }
    Ok(())
}

/// The recording's manifest, with `sets` applied, loaded from `dir` (with the URDF beside it).
pub fn manifest(rec: &Recording, sets: &[String], dir: &Path) -> Result<Manifest> {
    // The robot is the recorded one: its URDF comes from the recording, whatever the key says.
    if let Some(kv) = sets.iter().find(|kv| kv.split_once('=').is_some_and(|(k, _)| k.trim() == "robot.urdf")) {
        bail!("--set `{kv}`: a replay runs with the URDF recorded in the file; robot.urdf cannot be changed");
    }
    let text = rec.attachment_text(ATTACH_MANIFEST)?;
    let urdf = rec.attachment_text(ATTACH_URDF)?;
    let mut table: toml::Table = toml::from_str(&text)
        .with_context(|| format!("{}: the recorded manifest does not parse", rec.path.display()))?;
    apply_sets(&mut table, sets)?;
    let robot = table.entry("robot").or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(r) = robot {
        r.insert("urdf".into(), toml::Value::String("robot.urdf".into()));
    }
    let mpath = dir.join("manifest.toml");
    std::fs::write(&mpath, toml::to_string(&table)?).with_context(|| format!("cannot write {}", mpath.display()))?;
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
