//! `cabwipe emulate DEVICE`: a device's wire protocol served on this machine, to check a set-up
//! or a client without the device: `netft` (a Net F/T box on UDP/HTTP), `dynamixel` (a servo
//! bus on a pseudo-terminal, the sim plant's joints behind it), `ur` (a Universal Robots
//! controller: RTDE, secondary interface, dashboard), `baxter` (a Rethink Baxter on a ROS 1
//! graph), `ros2` (a ros2_control arm on DDS).

mod baxter;
mod dynamixel;
mod netft;
mod ros2;
mod ur;

use anyhow::Result;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(clap::Args)]
pub struct EmulateArgs {
    #[command(subcommand)]
    device: Device,
}

#[derive(clap::Subcommand)]
enum Device {
    /// An ATI Net F/T-class box (RDT over UDP, calibration page over HTTP).
    Netft(netft::NetFtArgs),
    /// A Dynamixel bus (Protocol 1.0 or 2.0) on a pseudo-terminal whose servos are the sim
    /// plant's joints; prints the pty's path on its first line.
    Dynamixel(dynamixel::DynamixelArgs),
    /// A Universal Robots controller (RTDE 30004, secondary 30002, dashboard 29999) whose arm
    /// is the manifest's robot in the sim plant.
    Ur(ur::UrArgs),
    /// A Rethink Baxter on a ROS 1 master (joint states, robot state, enable/stop/reset,
    /// velocity and position commands with the command timeout) whose limb is the manifest's
    /// arm; prints the master's URI on its first line.
    Baxter(baxter::BaxterArgs),
    /// A ros2_control arm on DDS (a joint_state_broadcaster and a forward velocity controller
    /// that holds its last command) whose joints are the manifest's arm.
    Ros2(ros2::Ros2Args),
}

pub fn run(a: &EmulateArgs) -> Result<ExitCode> {
    match &a.device {
        Device::Netft(a) => netft::run(a),
        Device::Dynamixel(a) => dynamixel::run(a),
        Device::Ur(a) => ur::run(a),
        Device::Baxter(a) => baxter::run(a),
        Device::Ros2(a) => ros2::run(a),
    }
}

/// An emulator's counters at exit: one JSON object (`--json`), else one line on stderr.
fn print_counters(device: &str, names: &[&str], values: &[u64], json: bool) {
    let named = names.iter().zip(values);
    if json {
        let obj: serde_json::Map<String, serde_json::Value> =
            named.map(|(k, v)| (k.to_string(), (*v).into())).collect();
        println!("{}", serde_json::Value::Object(obj));
    } else {
        let text: Vec<String> = named.map(|(k, v)| format!("{k} {v}")).collect();
        eprintln!("emulate {device}: {}", text.join(", "));
    }
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// SIGINT and SIGTERM end the serving loop (see [`stopped`]).
fn stop_on_signals() {
    // SAFETY: the handler only stores to an atomic.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

fn stopped() -> bool {
    STOP.load(Ordering::Relaxed)
}
