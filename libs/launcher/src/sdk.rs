//! The software kits for user nodes that ship inside the binary: the Python module
//! (`sdk/python/cabwipe_node.py`), written out where a Python node finds it, so that a node always
//! speaks the message layouts of the cabwipe that launched it. The Rust kit is the crate
//! `cabwipe-sdk` (`sdk/rust`).

use anyhow::{Context, Result};
use std::path::PathBuf;

/// The Python SDK module's source.
pub const PYTHON_SDK: &str = include_str!("../../../sdk/python/cabwipe_node.py");

/// A folder holding `cabwipe_node.py` (this binary's), for a Python node's `PYTHONPATH`: under
/// the temporary directory, named by the module's content, written once.
pub fn python_dir() -> Result<PathBuf> {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    PYTHON_SDK.hash(&mut h);
    let dir = std::env::temp_dir().join(format!("cabwipe-sdk-{:016x}", h.finish()));
    let file = dir.join("cabwipe_node.py");
    if std::fs::read_to_string(&file).ok().as_deref() != Some(PYTHON_SDK) {
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        // Written beside and renamed: a node starting meanwhile never reads half a module.
        let tmp = dir.join(format!(".cabwipe_node.{}.py", std::process::id()));
        std::fs::write(&tmp, PYTHON_SDK).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &file).with_context(|| format!("cannot write {}", file.display()))?;
    }
    Ok(dir)
}

/// The `PYTHONPATH` of a Python node: this binary's SDK folder, then the caller's `PYTHONPATH`.
pub fn python_path() -> Result<std::ffi::OsString> {
    let mut path = python_dir()?.into_os_string();
    if let Some(old) = std::env::var_os("PYTHONPATH").filter(|p| !p.is_empty()) {
        path.push(":");
        path.push(old);
    }
    Ok(path)
}

/// The install line for the Python packages a Python node imports through the SDK.
pub const PYTHON_INSTALL: &str = "python3 -m pip install iceoryx2==0.10.0";

/// Every Python node's interpreter imports the SDK and the `iceoryx2` package it speaks through,
/// with the `PYTHONPATH` the node will run with — checked before anything starts (by `validate`
/// and `launch`), not found at the first start and five restarts later.
pub fn check_python_nodes<'a>(
    m: &cabwipe_config::manifest::Manifest,
    nodes: impl IntoIterator<Item = &'a cabwipe_config::nodes::UserNode>,
) -> Result<()> {
    let nodes: Vec<_> = nodes.into_iter().filter(|u| u.python).collect();
    if nodes.is_empty() {
        return Ok(());
    }
    let path = python_path()?;
    for u in nodes {
        let python = &u.command[0];
        let o = std::process::Command::new(python)
            .args(["-c", "import iceoryx2, cabwipe_node"])
            .env("PYTHONPATH", &path)
            .stdin(std::process::Stdio::null())
            .output()
            .with_context(|| format!("{}: [[launch.node]] `{}`: cannot run {python}", m.path.display(), u.name()))?;
        if !o.status.success() {
            let err = String::from_utf8_lossy(&o.stderr);
            let why = err.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("it exited with an error");
            anyhow::bail!(
                "{}: [[launch.node]] `{}` is a Python node, but {python} cannot import what it needs ({why}); \
                 install it for that interpreter: {PYTHON_INSTALL} (where pip refuses, PEP 668: \
                 `python3 -m venv .venv && .venv/bin/pip install iceoryx2==0.10.0`, then \
                 `interpreter = \".venv/bin/python\"` in the node's table)",
                m.path.display(),
                u.name()
            );
        }
    }
    Ok(())
}
