//! A launch's log folder: every process it starts (components, user nodes, the live
//! and ROS 2 views) writes its stdout and stderr, line by line, to `<name>.log` there, each
//! generation after a header line — so a user node's prints and a component's warnings are
//! kept, and the launcher still knows each one's last stderr line for its errors. `--verbose`
//! also streams every line to the launcher's stderr as `[name] line`.
//!
//! Where: `--log-dir DIR`, else `$CABWIPE_LOG_DIR`, else `$XDG_STATE_HOME/cabwipe/log` (by default
//! `~/.local/state/cabwipe/log`, as the XDG base directories put logs), in a folder of its own per
//! run: `<UTC date>T<time>-<run name>-<pid>`. Old folders are not pruned (as `~/.ros/log`).

use anyhow::{Context, Result};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};

/// The environment variable that moves every launch's log folders (`--log-dir` wins over it).
pub const LOG_DIR_ENV: &str = "CABWIPE_LOG_DIR";

/// A log file stops growing past this many bytes (a node printing every cycle at 1 kHz would fill
/// a disk in a long run); its last line then says so.
pub const MAX_LOG_BYTES: u64 = 64 << 20;

/// One launch's log folder.
#[derive(Debug)]
pub struct RunLogs {
    dir: PathBuf,
    verbose: bool,
}

/// Where log folders go when neither `--log-dir` nor [`LOG_DIR_ENV`] says.
pub fn default_root() -> Option<PathBuf> {
    let absolute = |v: std::ffi::OsString| Some(PathBuf::from(v)).filter(|p| p.is_absolute());
    match std::env::var_os("XDG_STATE_HOME").and_then(absolute) {
        Some(d) => Some(d.join("cabwipe/log")),
        None => std::env::var_os("HOME").and_then(absolute).map(|h| h.join(".local/state/cabwipe/log")),
    }
}

impl RunLogs {
    /// A new folder for the run `name` under `root` (else [`LOG_DIR_ENV`], else [`default_root`]).
    pub fn create(name: &str, root: Option<&Path>, verbose: bool) -> Result<RunLogs> {
        let root = match root {
            Some(r) => r.to_path_buf(),
            None => match std::env::var_os(LOG_DIR_ENV).filter(|v| !v.is_empty()) {
                Some(v) => PathBuf::from(v),
                None => default_root().context(
                    "no folder for the run's logs: neither HOME nor XDG_STATE_HOME is set (give --log-dir DIR)",
                )?,
            },
        };
        let safe: String =
            name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect();
        let dir = root.join(format!("{}-{safe}-{}", utc_stamp(), std::process::id()));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create the run's log folder {} (give --log-dir DIR)", dir.display()))?;
        Ok(RunLogs { dir, verbose })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The log file of the process `name`.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(format!("{name}.log"))
    }

    /// Copies a started process's `stdout` and `stderr` into its log (after a header naming the
    /// generation and pid), keeping its last non-empty stderr line in `last`, sending each stderr
    /// line to `forward` if given (a view's start-up waits for its `ready` line) and streaming
    /// each line to this process's stderr when verbose. Reader threads end with the pipes.
    pub fn follow(
        &self,
        name: &str,
        header: &str,
        stdout: Option<impl std::io::Read + Send + 'static>,
        stderr: Option<impl std::io::Read + Send + 'static>,
        last: Arc<Mutex<String>>,
        forward: Option<Sender<String>>,
    ) -> Result<()> {
        let path = self.file(name);
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        let log = Arc::new(Log { file: Mutex::new(file), written: AtomicU64::new(0) });
        log.line(&format!("--- {header}"));
        if let Some(out) = stdout {
            let sink = Sink { name: name.to_string(), verbose: self.verbose, last: None, forward: None };
            let log = log.clone();
            std::thread::spawn(move || copy(out, Some(&log), &sink));
        }
        if let Some(err) = stderr {
            let sink = Sink { name: name.to_string(), verbose: self.verbose, last: Some(last), forward };
            std::thread::spawn(move || copy(err, Some(&log), &sink));
        }
        Ok(())
    }
}

/// A process started with no log folder (a replayed stage, calibrate's bridge): only its last
/// stderr line is kept, and its lines streamed when [`verbose_env`] says so.
pub fn keep_last(name: &str, stderr: impl std::io::Read + Send + 'static, last: Arc<Mutex<String>>) {
    let sink = Sink { name: name.to_string(), verbose: verbose_env(), last: Some(last), forward: None };
    std::thread::spawn(move || copy(stderr, None, &sink));
}

/// `CABWIPE_VERBOSE` set: stream children's output as `--verbose` does (for commands without the flag).
pub fn verbose_env() -> bool {
    std::env::var_os("CABWIPE_VERBOSE").is_some()
}

/// One process's log file, shared by its two pipes' readers.
struct Log {
    file: Mutex<File>,
    written: AtomicU64,
}

impl Log {
    /// Appends `line` (one write, so two pipes' lines do not interleave inside a line), until
    /// the file holds [`MAX_LOG_BYTES`].
    fn line(&self, line: &str) {
        let n = line.len() as u64 + 1;
        let before = self.written.fetch_add(n, Ordering::Relaxed);
        let Ok(mut f) = self.file.lock() else { return };
        if before + n <= MAX_LOG_BYTES {
            let _ = f.write_all(format!("{line}\n").as_bytes());
        } else if before <= MAX_LOG_BYTES {
            let _ = writeln!(f, "--- log cut here: it reached {} MiB (MAX_LOG_BYTES)", MAX_LOG_BYTES >> 20);
        }
    }
}

/// What else a pipe's lines go to: the launcher's stderr (verbose), the last stderr line, a channel.
struct Sink {
    name: String,
    verbose: bool,
    last: Option<Arc<Mutex<String>>>,
    forward: Option<Sender<String>>,
}

fn copy(pipe: impl std::io::Read, log: Option<&Log>, sink: &Sink) {
    for line in std::io::BufReader::new(pipe).lines().map_while(|l| l.ok()) {
        if let Some(log) = log {
            log.line(&line);
        }
        if let Some(tx) = &sink.forward {
            let _ = tx.send(line.clone());
        }
        if line.trim().is_empty() {
            continue;
        }
        if let Some(Ok(mut l)) = sink.last.as_ref().map(|l| l.lock()) {
            *l = line.trim().to_string();
        }
        if sink.verbose {
            eprintln!("[{}] {line}", sink.name);
        }
    }
}

/// Now in UTC as `YYYYMMDDTHHMMSS` (a folder name that sorts by time).
fn utc_stamp() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rest) = ((secs / 86_400) as i64, secs % 86_400);
    let (y, m, d) = civil_from_days(days);
    format!("{y:04}{m:02}{d:02}T{:02}{:02}{:02}", rest / 3600, rest % 3600 / 60, rest % 60)
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn days_since_the_epoch_give_the_calendar_date() {
        // Known dates (from `date -u -d @<secs>`), a leap day and the turn of a century among them.
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(10_957), (2000, 1, 1));
        assert_eq!(civil_from_days(20_808), (2026, 12, 21));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
    }

    #[test]
    fn both_pipes_land_in_the_log_and_stderr_keeps_its_last_line() {
        let root = std::env::temp_dir().join(format!("cabwipe-logs-test-{}", std::process::id()));
        let logs = RunLogs::create("a run/with odd name", Some(&root), false).unwrap();
        assert!(logs.dir().file_name().unwrap().to_str().unwrap().contains("-a_run_with_odd_name-"));
        let last = Arc::new(Mutex::new(String::new()));
        let mut child = std::process::Command::new("sh")
            .args(["-c", "echo out1; echo err1 >&2; echo out2; echo err2 >&2"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        logs.follow("node", "generation 0, pid 1", child.stdout.take(), child.stderr.take(), last.clone(), None)
            .unwrap();
        child.wait().unwrap();
        let text = (0..200)
            .map(|_| {
                std::thread::sleep(std::time::Duration::from_millis(5));
                std::fs::read_to_string(logs.file("node")).unwrap()
            })
            .find(|t| t.lines().count() == 5)
            .expect("five lines");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "--- generation 0, pid 1");
        for l in ["out1", "out2", "err1", "err2"] {
            assert!(lines.contains(&l), "{text}");
        }
        assert!(lines.iter().position(|l| *l == "out1") < lines.iter().position(|l| *l == "out2"));
        // The stderr reader may still be storing its last line after the file has it.
        let got = (0..200)
            .map(|_| {
                std::thread::sleep(std::time::Duration::from_millis(5));
                last.lock().unwrap().clone()
            })
            .find(|l| l == "err2");
        assert_eq!(got.as_deref(), Some("err2"));
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_log_stops_at_its_cap_and_says_so() {
        let root = std::env::temp_dir().join(format!("cabwipe-logs-cap-{}", std::process::id()));
        std::fs::create_dir_all(&root).unwrap();
        let path = root.join("x.log");
        let log = Log { file: Mutex::new(File::create(&path).unwrap()), written: AtomicU64::new(MAX_LOG_BYTES - 6) };
        log.line("12345"); // 6 bytes with the newline: fits exactly
        log.line("next");
        log.line("dropped");
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, format!("12345\n--- log cut here: it reached {} MiB (MAX_LOG_BYTES)\n", MAX_LOG_BYTES >> 20));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
