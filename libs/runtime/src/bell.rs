//! A doorbell another thread rings (a Linux eventfd): the ringing thread writes, the wait set
//! sleeps on its descriptor (wrap it in [`crate::FdWake`]); reset after each wake-up.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};

pub struct Bell(OwnedFd);

impl Bell {
    pub fn new() -> std::io::Result<Bell> {
        // SAFETY: a plain syscall; the descriptor is owned from here on.
        let fd = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: a fresh descriptor nobody else owns.
        Ok(Bell(unsafe { OwnedFd::from_raw_fd(fd) }))
    }

    /// Wakes whoever sleeps on it (a bell already rung stays rung).
    pub fn ring(&self) {
        let one: u64 = 1;
        // SAFETY: 8 bytes from a u64 we own to our eventfd; a full counter only means it rang.
        unsafe { libc::write(self.0.as_raw_fd(), (&one as *const u64).cast(), 8) };
    }

    /// Silences it until the next ring.
    pub fn reset(&self) {
        let mut n: u64 = 0;
        // SAFETY: 8 bytes into a u64 we own from our non-blocking eventfd.
        unsafe { libc::read(self.0.as_raw_fd(), (&mut n as *mut u64).cast(), 8) };
    }
}

impl AsRawFd for Bell {
    fn as_raw_fd(&self) -> RawFd {
        self.0.as_raw_fd()
    }
}
