//! The node run by hand, outside `cabwipe launch`: one line saying how it is meant to be run, and
//! a failing exit — not a panic, not a wait for a graph that is not there.
//!
//! Having an integration test also makes `cargo test --workspace` build the node's binary with the
//! workspace's features, before any test runs: the root package's tests launch manifests that name
//! `target/release/cabwipe-lowpass-node`, and building it there with `cargo build -p` alone
//! resolved other features and rebuilt a third of the dependencies (~75 s on a clean CI clone).
use std::process::Command;

#[test]
fn run_by_hand_it_says_it_needs_a_launcher() {
    let o = Command::new(env!("CARGO_BIN_EXE_cabwipe-lowpass-node")).env_remove("CABWIPE_NODE").output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("lowpass: not started by `cabwipe launch`"), "{err}");
    assert!(err.contains("CABWIPE_NODE"), "{err}");
    assert!(o.stdout.is_empty(), "{o:?}");
}
