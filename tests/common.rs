//! Helpers shared by the end-to-end tests: run the built `cabwipe` binary as a user would.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn cabwipe(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cabwipe")).args(args).current_dir(root()).output().expect("run cabwipe")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cabwipe-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The example manifest with its URDF path made absolute, so that it can be written anywhere.
pub fn example_manifest_text() -> String {
    let text = std::fs::read_to_string(root().join("launch/examples/ur5_tilted_plane.toml")).unwrap();
    let urdf = root().join("robots/ur5.urdf");
    text.replace("\"../../robots/ur5.urdf\"", &format!("{:?}", urdf.display().to_string()))
}

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
