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
