//! Opening a recording for `replay` and `report`: the recording itself (a file cut short is
//! read up to its last complete chunk, with a warning), and the manifest and URDF it carries,
//! written to a private directory and loaded like any manifest — with `--set key=value`
//! overrides applied and checked there.

use crate::manifest::Manifest;
use anyhow::{bail, Context, Result};
use cabwipe_recording::{Recording, ATTACH_MANIFEST, ATTACH_URDF};
use std::path::Path;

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
    let mut table: toml::Table = toml::from_str(&text)
        .with_context(|| format!("{}: the recorded manifest does not parse", rec.path.display()))?;
    crate::sets::apply_sets(&mut table, sets)?;
    let from = rec.metadata[cabwipe_recording::META_RUN].get("manifest_dir").map(std::path::PathBuf::from);
    if let Some(from) = from {
        user_programs_from(&mut table, &from);
    }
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

/// The user nodes' programs of a manifest that lived in `dir`, as absolute paths: the recorded
/// manifest is loaded from elsewhere, the programs are where they were.
fn user_programs_from(table: &mut toml::Table, dir: &Path) {
    let Some(toml::Value::Table(launch)) = table.get_mut("launch") else { return };
    let Some(toml::Value::Array(nodes)) = launch.get_mut("node") else { return };
    // A program is a path when it has a `/` (else it is looked up on PATH); a script always is.
    let absolute = |v: &mut toml::Value, path_only: bool| {
        if let toml::Value::String(p) = v {
            if (p.contains('/') || !path_only) && !Path::new(p.as_str()).is_absolute() {
                *p = dir.join(&*p).display().to_string();
            }
        }
    };
    for n in nodes.iter_mut().filter_map(|n| n.as_table_mut()) {
        if let Some(toml::Value::Array(c)) = n.get_mut("command") {
            if let Some(program) = c.first_mut() {
                absolute(program, true);
            }
        }
        if let Some(p) = n.get_mut("python") {
            absolute(p, false);
        }
    }
}
