//! The bridge's zero-velocity guard. A forward_command_controller has no command timeout: it
//! writes the last command it took for as long as it runs, so a bridge that dies between two
//! commands (SIGKILL, a crash, the OOM killer) would leave the arm moving. The guard is a small
//! process of its own (`cabwipe ros2-guard`, started by the bridge with a pipe on its stdin):
//! it joins the domain, publishes nothing while the bridge lives, and when the pipe closes —
//! the bridge exited or died, the kernel closes it either way — commands zero velocity on the
//! controller's topic a few times and exits. The bridge starts driving only after the guard has
//! said it is matched with the controller's subscriber.

use crate::dds::{Participant, Qos, Range, Ros2Error};
use crate::msgs::{Float64MultiArray, RosMessage};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant};

/// The CLI's hidden subcommand that runs [`run`].
pub const COMMAND: &str = "ros2-guard";
/// The line the guard prints when it is ready.
pub const READY: &str = "ros2-guard ready";
/// Zero commands sent when the bridge is gone, 10 ms apart.
pub const ZEROS: usize = 5;

/// What the guard guards.
#[derive(Debug, Clone)]
pub struct GuardConfig {
    pub domain_id: u16,
    pub range: Range,
    pub qos: Qos,
    pub topic: String,
    pub joints: usize,
    /// How long to wait for the controller's subscriber.
    pub timeout: Duration,
}

impl GuardConfig {
    /// The guard's arguments after [`COMMAND`].
    pub fn args(&self) -> Vec<String> {
        [
            ("--domain", self.domain_id.to_string()),
            ("--range", self.range.name().into()),
            ("--qos", self.qos.name().into()),
            ("--topic", self.topic.clone()),
            ("--joints", self.joints.to_string()),
            ("--timeout-s", self.timeout.as_secs_f64().to_string()),
        ]
        .into_iter()
        .flat_map(|(k, v)| [k.to_string(), v])
        .collect()
    }
}

/// The guard's process: ready once matched, then zero when `stdin` closes.
pub fn run(c: &GuardConfig, mut stdin: impl Read, mut stdout: impl Write) -> Result<(), Ros2Error> {
    let mut p = Participant::new("cabwipe_zero_guard", c.domain_id, c.range)?;
    let publisher = p.publisher::<Float64MultiArray>(&c.topic, c.qos)?;
    let t0 = Instant::now();
    while !p.readers_of(&c.topic).contains(&Float64MultiArray::dds_type()) {
        if t0.elapsed() > c.timeout {
            return Err(Ros2Error::Setup(format!(
                "no subscriber of {} after {:.1} s",
                c.topic,
                c.timeout.as_secs_f64()
            )));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // Discovery has told of the reader; let the writer's match settle before saying so.
    std::thread::sleep(Duration::from_millis(100));
    let _ = writeln!(stdout, "{READY}");
    let _ = stdout.flush();
    // Blocks until the bridge's end of the pipe closes.
    let _ = std::io::copy(&mut stdin, &mut std::io::sink());
    for _ in 0..ZEROS {
        let _ = publisher.publish(Float64MultiArray::of(vec![0.0; c.joints]));
        std::thread::sleep(Duration::from_millis(10));
    }
    // Reliable delivery: time for a resend before the participant goes.
    std::thread::sleep(Duration::from_millis(200));
    Ok(())
}

/// The bridge's side: the guard's process and the pipe that keeps it waiting.
pub struct Guard {
    child: Child,
    pipe: Option<ChildStdin>,
}

impl Guard {
    /// Starts `exe ros2-guard …` and waits until it is matched.
    pub fn spawn(exe: &std::path::Path, c: &GuardConfig) -> Result<Guard, Ros2Error> {
        let mut child = Command::new(exe)
            .arg(COMMAND)
            .args(c.args())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .map_err(|e| Ros2Error::Setup(format!("cannot start the zero-velocity guard ({}): {e}", exe.display())))?;
        let pipe = child.stdin.take();
        let out = child.stdout.take().expect("piped");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = BufReader::new(out).read_line(&mut line);
            let _ = tx.send(line);
        });
        match rx.recv_timeout(c.timeout + Duration::from_secs(2)) {
            Ok(l) if l.trim() == READY => Ok(Guard { child, pipe }),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                Err(Ros2Error::Setup(format!(
                    "the zero-velocity guard found no subscriber of {} (it would have no one to stop)",
                    c.topic
                )))
            }
        }
    }

    /// Closes the pipe (the guard commands zero) and waits for it, up to 2 s.
    pub fn release(mut self) {
        self.pipe.take();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(2) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
