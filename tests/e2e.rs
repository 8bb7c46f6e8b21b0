//! The end-to-end tests: the built `cabwipe` run as a user would, one module per area.
//!
//! One binary, not one per file: `cargo test` runs test binaries one after another, so with one
//! per file a file of real-time tests left the second core idle while the next file's lockstep
//! runs waited. Here the two test threads take turns across the whole suite
//! ([`common::realtime_turn`], [`common::busy_turn`]): a real-time test runs alone, everything
//! else two at a time. Run one area with `cargo test --release --test e2e launch_cli::`.
mod common;

mod baxter_cli;
mod calibrate_cli;
mod coverage_cli;
mod dynamixel_cli;
mod golden_cli;
mod hardware_cli;
mod hosts_cli;
mod kin_cli;
mod launch_cli;
mod live_cli;
mod netft_cli;
mod plant_cli;
mod readme_cli;
mod record_cli;
mod reliability_cli;
mod ros2_cli;
mod sim_cli;
mod swap_cli;
mod tune_cli;
mod ur_cli;
mod user_nodes_cli;
