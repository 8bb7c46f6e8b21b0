//! A user node: a first-order low-pass on every axis of the F/T wrench,
//! y ← y + α (x − y) with α = 1 − exp(−2π f_c / f_s). Wired in the manifest as
//!
//! ```toml
//! [[launch.node]]
//! name = "lowpass"
//! command = ["../../target/release/cabwipe-lowpass-node"]
//! inputs = { wrench = "sensor.wrench" }
//! outputs = { wrench = "RawWrench" }
//! params = { cutoff_hz = 30.0 }
//! [launch.components.frame_transform]
//! inputs = { wrench = "lowpass.wrench" }
//! ```
use cabwipe_sdk::{Node, RawWrench};
use std::process::ExitCode;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lowpass: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> cabwipe_sdk::Result<()> {
    let node = Node::from_env()?;
    let cutoff = node.param_f64("cutoff_hz").unwrap_or(30.0);
    let alpha = 1.0 - (-2.0 * std::f64::consts::PI * cutoff / node.rate_hz()).exp();
    let (input, output) = (node.input::<RawWrench>("wrench")?, node.output::<RawWrench>("wrench")?);
    let mut y: Option<[f64; 6]> = None;
    node.run(
        &input,
        |w: RawWrench| {
            let state = y.get_or_insert(w.wrench);
            for (s, x) in state.iter_mut().zip(w.wrench) {
                *s += alpha * (x - *s);
            }
            Some(RawWrench { wrench: *state, ..w })
        },
        &output,
    )
}
