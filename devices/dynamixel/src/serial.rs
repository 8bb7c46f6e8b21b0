//! The serial line: a tty opened raw at a baud rate (a USB adapter such as the U2D2, or the
//! emulator's pseudo-terminal), and the pseudo-terminal the emulator serves. termios(3) through
//! libc: a dozen calls do not justify a serial-port crate and its udev dependency.

use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The rates termios names (Linux `B*` constants): Dynamixel's usual 57,600 and 1,000,000 among
/// them. (4.5 Mbps, which X-series servos also take, has no constant.)
const RATES: [(u32, libc::speed_t); 18] = [
    (9600, libc::B9600),
    (19200, libc::B19200),
    (38400, libc::B38400),
    (57600, libc::B57600),
    (115200, libc::B115200),
    (230400, libc::B230400),
    (460800, libc::B460800),
    (500000, libc::B500000),
    (576000, libc::B576000),
    (921600, libc::B921600),
    (1000000, libc::B1000000),
    (1152000, libc::B1152000),
    (1500000, libc::B1500000),
    (2000000, libc::B2000000),
    (2500000, libc::B2500000),
    (3000000, libc::B3000000),
    (3500000, libc::B3500000),
    (4000000, libc::B4000000),
];

/// Whether a serial line can be set to `baud`.
pub fn supported_baud(baud: u32) -> bool {
    RATES.iter().any(|(b, _)| *b == baud)
}

fn speed_of(baud: u32) -> io::Result<libc::speed_t> {
    RATES.iter().find(|(b, _)| *b == baud).map(|(_, s)| *s).ok_or_else(|| {
        io::Error::new(io::ErrorKind::InvalidInput, format!("{baud} baud is not a rate this serial driver takes"))
    })
}

fn baud_of(speed: libc::speed_t) -> u32 {
    RATES.iter().find(|(_, s)| *s == speed).map(|(b, _)| *b).unwrap_or(0)
}

fn check(r: libc::c_int) -> io::Result<()> {
    if r < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(())
    }
}

/// Raw 8N1 at `baud`, reads returning at once (the caller polls).
fn make_raw(fd: RawFd, baud: Option<u32>) -> io::Result<()> {
    // SAFETY: termios calls on a descriptor the caller owns, into a termios we own.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        check(libc::tcgetattr(fd, &mut t))?;
        libc::cfmakeraw(&mut t);
        t.c_cflag |= libc::CLOCAL | libc::CREAD;
        t.c_cflag &= !(libc::CSTOPB | libc::PARENB | libc::CRTSCTS);
        t.c_cc[libc::VMIN] = 0;
        t.c_cc[libc::VTIME] = 0;
        if let Some(b) = baud {
            check(libc::cfsetspeed(&mut t, speed_of(b)?))?;
        }
        check(libc::tcsetattr(fd, libc::TCSANOW, &t))
    }
}

fn line_baud(fd: RawFd) -> u32 {
    // SAFETY: as in make_raw.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(fd, &mut t) < 0 {
            return 0;
        }
        baud_of(libc::cfgetospeed(&t))
    }
}

fn read_some(fd: RawFd, buf: &mut [u8]) -> io::Result<usize> {
    // SAFETY: reading into a buffer we own from a descriptor we own.
    let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
    if n < 0 {
        let e = io::Error::last_os_error();
        return if e.kind() == io::ErrorKind::WouldBlock { Ok(0) } else { Err(e) };
    }
    Ok(n as usize)
}

fn write_all(fd: RawFd, mut bytes: &[u8]) -> io::Result<()> {
    while !bytes.is_empty() {
        // SAFETY: writing from a buffer we own to a descriptor we own.
        let n = unsafe { libc::write(fd, bytes.as_ptr().cast(), bytes.len()) };
        if n < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::WouldBlock || e.kind() == io::ErrorKind::Interrupted {
                poll(fd, libc::POLLOUT, 10);
                continue;
            }
            return Err(e);
        }
        bytes = &bytes[n as usize..];
    }
    Ok(())
}

/// poll(2) one descriptor for `events`, at most `timeout_ms`; whether it is ready.
fn poll(fd: RawFd, events: libc::c_short, timeout_ms: i32) -> bool {
    let mut p = libc::pollfd { fd, events, revents: 0 };
    // SAFETY: one valid pollfd.
    unsafe { libc::poll(&mut p, 1, timeout_ms) > 0 && p.revents & events != 0 }
}

/// A serial line opened raw.
#[derive(Debug)]
pub struct Serial {
    fd: OwnedFd,
    pub path: PathBuf,
    pub baud: u32,
}

impl Serial {
    pub fn open(path: &Path, baud: u32) -> io::Result<Serial> {
        let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a NUL in the path"))?;
        // SAFETY: a valid C string; the descriptor is owned from here on.
        let raw = unsafe { libc::open(c.as_ptr(), libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC) };
        if raw < 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: just opened, owned by nobody else.
        let fd = unsafe { OwnedFd::from_raw_fd(raw) };
        if unsafe { libc::isatty(raw) } != 1 {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, "not a serial port (not a tty)"));
        }
        make_raw(raw, Some(baud))?;
        // SAFETY: our descriptor.
        unsafe { libc::tcflush(raw, libc::TCIOFLUSH) };
        Ok(Serial { fd, path: path.to_path_buf(), baud })
    }

    /// Sends `bytes` (blocking until the driver took them).
    pub fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        write_all(self.fd.as_raw_fd(), bytes)
    }

    /// What has arrived, into `buf`, waiting until `deadline` for the first byte; 0 at the
    /// deadline.
    pub fn recv(&mut self, buf: &mut [u8], deadline: Instant) -> io::Result<usize> {
        loop {
            let n = read_some(self.fd.as_raw_fd(), buf)?;
            if n > 0 {
                return Ok(n);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(0);
            }
            poll(self.fd.as_raw_fd(), libc::POLLIN, (left.as_micros().div_ceil(1000)) as i32);
        }
    }

    /// Drops whatever is waiting (a late answer must not be taken for the next one).
    pub fn discard_input(&mut self) {
        let mut b = [0u8; 256];
        while matches!(read_some(self.fd.as_raw_fd(), &mut b), Ok(n) if n > 0) {}
    }
}

impl AsRawFd for Serial {
    fn as_raw_fd(&self) -> RawFd {
        self.fd.as_raw_fd()
    }
}

/// A pseudo-terminal: the emulator holds the master; a client opens [`Pty::path`] as its serial
/// port. The emulator also keeps the slave open, so that a client closing it (a bridge that
/// exits or is killed) does not hang the master up, and to read the line's baud rate as the
/// client set it.
#[derive(Debug)]
pub struct Pty {
    master: OwnedFd,
    slave: OwnedFd,
    pub path: PathBuf,
}

impl Pty {
    pub fn open() -> io::Result<Pty> {
        // SAFETY: posix_openpt/grantpt/unlockpt/ptsname_r on the descriptor we own; ptsname_r
        // writes a NUL-terminated path into our buffer.
        unsafe {
            let raw = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC);
            if raw < 0 {
                return Err(io::Error::last_os_error());
            }
            let master = OwnedFd::from_raw_fd(raw);
            check(libc::grantpt(raw))?;
            check(libc::unlockpt(raw))?;
            let mut name = [0 as libc::c_char; 128];
            let r = libc::ptsname_r(raw, name.as_mut_ptr(), name.len());
            if r != 0 {
                return Err(io::Error::from_raw_os_error(r));
            }
            let cpath = std::ffi::CStr::from_ptr(name.as_ptr());
            let path = PathBuf::from(cpath.to_string_lossy().into_owned());
            let s = libc::open(cpath.as_ptr(), libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC);
            if s < 0 {
                return Err(io::Error::last_os_error());
            }
            let slave = OwnedFd::from_raw_fd(s);
            make_raw(s, Some(1_000_000))?;
            Ok(Pty { master, slave, path })
        }
    }

    /// The baud rate the client set on the line (what the servos would have to be set to).
    pub fn line_baud(&self) -> u32 {
        line_baud(self.slave.as_raw_fd())
    }

    /// What the client sent (non-blocking; 0 if nothing).
    pub fn read(&self, buf: &mut [u8]) -> io::Result<usize> {
        match read_some(self.master.as_raw_fd(), buf) {
            // No client has the line open and nothing is buffered.
            Err(e) if e.raw_os_error() == Some(libc::EIO) => Ok(0),
            r => r,
        }
    }

    pub fn write(&self, bytes: &[u8]) -> io::Result<()> {
        write_all(self.master.as_raw_fd(), bytes)
    }

    /// Drops whatever the emulator wrote that no client has read (a bridge that died leaves
    /// answers behind).
    pub fn discard_output(&self) {
        // SAFETY: our descriptor.
        unsafe { libc::tcflush(self.slave.as_raw_fd(), libc::TCIFLUSH) };
    }
}

impl AsRawFd for Pty {
    fn as_raw_fd(&self) -> RawFd {
        self.master.as_raw_fd()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn bytes_cross_the_pty_both_ways_unaltered_and_the_line_rate_is_seen() {
        let pty = Pty::open().unwrap();
        let mut s = Serial::open(&pty.path, 57600).unwrap();
        assert_eq!(pty.line_baud(), 57600);
        // Every byte value, including the ones a cooked tty would turn (CR, XON/XOFF, ^C).
        let all: Vec<u8> = (0..=255).collect();
        s.send(&all).unwrap();
        let mut got = Vec::new();
        let t0 = Instant::now();
        while got.len() < all.len() && t0.elapsed() < Duration::from_secs(2) {
            let mut b = [0u8; 512];
            let n = pty.read(&mut b).unwrap();
            got.extend_from_slice(&b[..n]);
        }
        assert_eq!(got, all);
        pty.write(&all).unwrap();
        let mut back = Vec::new();
        while back.len() < all.len() {
            let mut b = [0u8; 512];
            let n = s.recv(&mut b, Instant::now() + Duration::from_secs(2)).unwrap();
            assert!(n > 0, "timed out after {} bytes", back.len());
            back.extend_from_slice(&b[..n]);
        }
        assert_eq!(back, all);
        let mut b = [0u8; 4];
        assert_eq!(s.recv(&mut b, Instant::now() + Duration::from_millis(20)).unwrap(), 0, "nothing more");
        assert!(Serial::open(Path::new("/dev/null"), 57600).is_err(), "not a tty");
        assert!(Serial::open(&pty.path, 4_500_000).is_err(), "no termios constant");
    }
}
