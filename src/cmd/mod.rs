//! The command line: one subcommand per command, each over the library modules.

pub mod bench;
mod calibrate;
pub mod emulate;
mod graph;
pub mod kin;
pub mod launch;
pub mod live;
mod reference;
pub mod replay;
pub mod report;
mod ros2_guard;
mod ros2_views;
pub mod sdk;
pub mod sim;
pub mod swap;
mod tune;
mod validate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cabwipe",
    version,
    about = "Force-controlled wiping of unknown curved surfaces with a velocity-controlled arm"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Identify the tool's mass, centre of mass and the sensor's bias by moving the arm through
    /// static poses (`calibrate tool MANIFEST`).
    Calibrate(calibrate::CalibrateArgs),
    /// Search the controller's gains on the manifest's plant and perturbed ones (full simulated
    /// runs per candidate) and write a tuned manifest.
    Tune(tune::TuneArgs),
    /// Forward kinematics and Jacobian of a URDF chain, to check a robot and tool set-up.
    Kin(kin::KinArgs),
    /// Run a manifest's whole control loop against the simulated plant, in one process.
    Sim(sim::SimArgs),
    /// Launch the manifest's graph: every stage its own process over iceoryx2, supervised.
    Launch(launch::LaunchArgs),
    /// Check a manifest (everything `launch` checks) without starting anything.
    Validate(validate::ValidateArgs),
    /// Show the graph: components, services, message types (`--dot` for Graphviz).
    Graph(graph::GraphArgs),
    /// Every manifest key with its type, default, range and meaning, as Markdown (docs/manifest.md).
    #[command(name = "manifest-reference")]
    ManifestReference(reference::ReferenceArgs),
    /// Every command's and subcommand's `--help`, as Markdown (docs/cli.md).
    #[command(name = "cli-reference", hide = true)]
    CliReference,
    /// Re-run one stage alone on a recording's inputs and compare its outputs with the recorded.
    Replay(replay::ReplayArgs),
    /// The Table I row and the paper's figures of a recorded run (PNG, SVG, Markdown).
    Report(report::ReportArgs),
    /// Serve a running launch to Foxglove (WebSocket): its channels live, its gains as parameters.
    Live(live::LiveArgs),
    /// Replace a component of a running launch (make-before-break), e.g. the simulated sensor.
    Swap(swap::SwapArgs),
    /// What the process graph costs: the stages in one process, over iceoryx2, over Unix sockets.
    Bench(bench::BenchArgs),
    /// Serve a device's wire protocol on this machine (`netft`: a Net F/T box; `dynamixel`: a
    /// Dynamixel bus on a pseudo-terminal; `ur`: a UR controller's RTDE, secondary and dashboard
    /// ports; `baxter`: a Baxter on a ROS 1 master; `ros2`: a ros2_control arm on DDS), with the
    /// simulated plant behind it, for checking a set-up or a client without the device.
    Emulate(emulate::EmulateArgs),
    /// The Python SDK module for user nodes (`cabwipe sdk python --out DIR`).
    Sdk(sdk::SdkArgs),
    /// Run one built-in component of a launched graph (started by `cabwipe launch`).
    Component(crate::component::ComponentArgs),
    /// A passive observer of every service of a launched graph (`launch --observers N`).
    #[command(hide = true)]
    Observe(crate::observe::ObserveArgs),
    /// Offer a running launch's standard ROS 2 views (/joint_states, /tf, /viz/*,
    /// /robot_description) on DDS, for ros2 topic, RViz and Foxglove on a stock ROS 2 install.
    #[command(name = "ros2-views")]
    Ros2Views(ros2_views::Ros2ViewsArgs),
    /// The ros2 bridge's zero-velocity guard (started by the bridge).
    #[command(name = "ros2-guard", hide = true)]
    Ros2Guard(ros2_guard::GuardArgs),
}

/// Parses the command line and runs the command.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Kin(a) => kin::run(&a),
        Command::Calibrate(a) => calibrate::run(&a),
        Command::Tune(a) => tune::run(&a),
        Command::Sim(a) => sim::run(&a),
        Command::Component(a) => crate::component::run(&a),
        Command::Launch(a) => launch::run(&a),
        Command::Validate(a) => validate::run(&a),
        Command::Graph(a) => graph::run(&a),
        Command::ManifestReference(a) => reference::run(&a),
        Command::CliReference => {
            print!("{}", cli_reference());
            Ok(ExitCode::SUCCESS)
        }
        Command::Replay(a) => replay::run(&a),
        Command::Report(a) => report::run(&a),
        Command::Swap(a) => swap::run(&a),
        Command::Live(a) => live::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Emulate(a) => emulate::run(&a),
        Command::Observe(a) => crate::observe::run(&a),
        Command::Sdk(a) => sdk::run(&a),
        Command::Ros2Guard(a) => ros2_guard::run(&a),
        Command::Ros2Views(a) => ros2_views::run(&a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// The CLI reference: each command's long help, as clap renders it for `--help`, under a heading
/// per command (hidden ones left out: the launcher starts them).
pub fn cli_reference() -> String {
    use clap::CommandFactory;
    let mut out = String::from(
        "# Command-line reference\n\nGenerated by `cabwipe cli-reference > docs/cli.md` from the CLI's own definitions (each \
         block is the command's `--help`); `tests/readme_cli.rs` fails when it drifts. Exit codes: 0 done, 1 the run did \
         not complete (or a check failed), 2 bad input, 3 the run completed but its recording is incomplete.\n",
    );
    fn walk(c: &mut clap::Command, path: &str, out: &mut String) {
        let name = if path.is_empty() { c.get_name().to_string() } else { format!("{path} {}", c.get_name()) };
        let help = c.render_long_help().to_string();
        out.push_str(&format!("\n## `{name}`\n\n```text\n{}\n```\n", help.trim_end()));
        let subs: Vec<String> = c
            .get_subcommands()
            .filter(|s| !s.is_hide_set() && s.get_name() != "help")
            .map(|s| s.get_name().to_string())
            .collect();
        for s in subs {
            if let Some(sc) = c.find_subcommand_mut(&s) {
                walk(sc, &name, out);
            }
        }
    }
    let mut c = Cli::command().term_width(100);
    c.build();
    walk(&mut c, "", &mut out);
    out
}
