//! ROBOTIS Dynamixel servos on a half-duplex serial bus: the paper's prototype arm is six AX-12
//! (Protocol 1.0); today's arms of that class use the X-series (Protocol 2.0). Knowing nothing
//! of the graph: [`p1`] and [`p2`] build and parse packets, [`model`] says where each register
//! is and what its units are, [`servo`] and [`emulator`] are an emulated bus (pure: bytes in,
//! status packets out), [`serial`] the line (a tty opened raw; the emulator's pseudo-terminal),
//! [`client`] the controller's side.
//!
//! Written from the ROBOTIS e-Manual: "Protocol 1.0" and "Protocol 2.0" (packet layouts,
//! checksum, CRC, byte stuffing, instructions, status packets and their error fields) and the
//! AX-12A and XM430-W350 pages (control tables, units, Bus Watchdog(98)).

pub mod client;
pub mod emulator;
pub mod model;
pub mod p1;
pub mod p2;
pub mod serial;
pub mod servo;

/// What is wrong with bytes read from the bus.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PacketError {
    /// Not enough bytes yet for a whole packet.
    Incomplete,
    /// No header where one must be.
    Header,
    Checksum {
        expected: u16,
        got: u16,
    },
    /// A length field that cannot be.
    Length(usize),
    /// A status packet answered for another servo, or an instruction where a status was expected.
    Unexpected(String),
}

impl std::fmt::Display for PacketError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PacketError::Incomplete => write!(f, "incomplete packet"),
            PacketError::Header => write!(f, "no packet header"),
            PacketError::Checksum { expected, got } => write!(f, "checksum 0x{got:04x}, expected 0x{expected:04x}"),
            PacketError::Length(n) => write!(f, "impossible length {n}"),
            PacketError::Unexpected(what) => write!(f, "unexpected packet: {what}"),
        }
    }
}

impl std::error::Error for PacketError {}

/// Instructions both protocols share (the e-Manual's instruction tables).
pub mod inst {
    pub const PING: u8 = 0x01;
    pub const READ: u8 = 0x02;
    pub const WRITE: u8 = 0x03;
    pub const REG_WRITE: u8 = 0x04;
    pub const ACTION: u8 = 0x05;
    pub const SYNC_READ: u8 = 0x82;
    pub const SYNC_WRITE: u8 = 0x83;
    /// Protocol 2.0: a status packet's instruction byte.
    pub const STATUS: u8 = 0x55;
}

/// The broadcast ID: every servo acts, none answers (except to SYNC_READ in Protocol 2.0).
pub const BROADCAST: u8 = 0xFE;
