//! The cost of a Baxter command over TCPROS on this machine: a bridge-side node publishes
//! `JointCommand` at 100 Hz (as the bridge does, `tcp_nodelay` asked by the subscriber), a
//! robot-side node receives it; both on one master of cabwipe's own, on loopback, in one
//! process (one clock). Prints the one-way latency (publish → decoded at the subscriber) and
//! the robot-side command rate.
//!
//!     cargo run --release -p cabwipe-baxter --example command_latency [-- SECONDS]

use cabwipe_baxter::msgs::JointCommand;
use cabwipe_ros1::master::Master;
use cabwipe_ros1::{Message, Node};
use std::time::{Duration, Instant};

fn main() {
    let seconds: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let master = Master::start("127.0.0.1:0").expect("a master");
    let robot = Node::new(&master.uri, "robot", Duration::from_secs(2)).expect("robot node");
    let sub = robot.subscribe::<JointCommand>("/robot/limb/left/joint_command", 16).expect("subscribe");
    let bridge = Node::new(&master.uri, "bridge", Duration::from_secs(2)).expect("bridge node");
    let publisher = bridge.advertise::<JointCommand>("/robot/limb/left/joint_command", false).expect("advertise");
    assert!(publisher.wait_for_subscriber(Duration::from_secs(5)), "no subscriber");
    let t0 = Instant::now();
    let names: Vec<String> = cabwipe_baxter::limb::joint_names("left");
    let receiver = std::thread::spawn(move || {
        let (mut lat, mut arrivals) = (Vec::new(), Vec::new());
        while let Some(m) = sub.recv_timeout(Duration::from_secs(1)) {
            let now = t0.elapsed().as_secs_f64();
            let m = m.expect("decodes");
            lat.push((now - m.command[0]) * 1e6);
            arrivals.push(now);
        }
        (lat, arrivals)
    });
    let period = Duration::from_millis(10);
    let mut k = 0u32;
    while t0.elapsed().as_secs_f64() < seconds {
        let mut c = JointCommand { mode: JointCommand::VELOCITY_MODE, command: vec![0.0; 7], names: names.clone() };
        c.command[0] = t0.elapsed().as_secs_f64();
        publisher.publish(&c);
        k += 1;
        std::thread::sleep((t0 + period * k).saturating_duration_since(Instant::now()));
    }
    let (mut lat, arrivals) = receiver.join().expect("receiver");
    lat.sort_by(f64::total_cmp);
    let q = |p: f64| lat[((lat.len() - 1) as f64 * p).round() as usize];
    let rate = (arrivals.len() - 1) as f64 / (arrivals[arrivals.len() - 1] - arrivals[0]);
    println!(
        "{} commands of {} bytes: latency p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs; robot-side rate {:.2} Hz",
        lat.len(),
        JointCommand { mode: 2, command: vec![0.0; 7], names }.encode().len(),
        q(0.5),
        q(0.99),
        lat[lat.len() - 1],
        rate
    );
}
