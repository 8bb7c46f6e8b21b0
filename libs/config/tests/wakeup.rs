//! What a graph's components sleep on (`Manifest::wakeup`), over the shipped manifests: futex
//! inboxes unless the manifest says otherwise, wait sets for a graph whose user nodes or
//! gateways would publish without ringing inboxes, and an explicit inbox there refused by name.

use cabwipe_config::derived::load_with_sets;
use cabwipe_config::manifest::WakeupMode;
use std::path::PathBuf;

fn shipped(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
}

fn wakeup(rel: &str, sets: &[&str]) -> Result<WakeupMode, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_with_sets(&shipped(rel), &sets).map(|(m, _dir)| m.wakeup()).map_err(|e| format!("{e:#}"))
}

#[test]
fn inboxes_unless_a_publisher_would_not_ring_them() {
    assert_eq!(wakeup("launch/baxter_spiral.toml", &[]), Ok(WakeupMode::Inbox));
    assert_eq!(wakeup("launch/baxter_spiral.toml", &["launch.wakeup=\"wait-set\""]), Ok(WakeupMode::WaitSet));
    // User nodes (the SDK's publishers) and two hosts (the gateways' imports): wait sets.
    assert_eq!(wakeup("launch/examples/baxter_spiral_lowpass.toml", &[]), Ok(WakeupMode::WaitSet));
    assert_eq!(wakeup("launch/examples/baxter_spiral_two_hosts.toml", &[]), Ok(WakeupMode::WaitSet));
    for (rel, names) in [
        ("launch/examples/baxter_spiral_lowpass.toml", "user nodes"),
        ("launch/examples/baxter_spiral_two_hosts.toml", "several hosts"),
    ] {
        let e = wakeup(rel, &["launch.wakeup=\"inbox\""]).unwrap_err();
        assert!(e.contains("launch.wakeup") && e.contains(names), "{rel}: {e}");
    }
}
