//! The message types cabwipe speaks, each from its vendored `.msg` file (`devices/ros1/msg`): its
//! MD5 sum and full definition come from that text ([`crate::spec`]), its fields are read and
//! written in the file's order.

use crate::spec::{self, Sources};
use crate::wire::{Reader, WireError, Writer};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// A ROS 1 message type.
pub trait Message: Sized + Send + 'static {
    /// `pkg/Name`.
    const TYPE: &'static str;
    /// The `.msg` texts of this type and of every type it embeds.
    fn sources() -> Sources;
    fn write(&self, w: &mut Writer);
    fn read(r: &mut Reader) -> Result<Self, WireError>;

    fn encode(&self) -> Vec<u8> {
        let mut w = Writer::default();
        self.write(&mut w);
        w.buf
    }
    fn decode(b: &[u8]) -> Result<Self, WireError> {
        let mut r = Reader::new(b, Self::TYPE);
        let m = Self::read(&mut r)?;
        r.end()?;
        Ok(m)
    }
}

/// A type's MD5 sum and full definition, computed once from its sources.
#[derive(Debug, Clone)]
pub struct TypeInfo {
    pub md5sum: String,
    pub definition: String,
}

pub fn info<M: Message>() -> TypeInfo {
    static CACHE: OnceLock<Mutex<HashMap<&'static str, TypeInfo>>> = OnceLock::new();
    let mut c = CACHE.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
    c.entry(M::TYPE)
        .or_insert_with(|| {
            let s = M::sources();
            // The vendored texts are part of the build: one that does not parse is a bug here.
            TypeInfo {
                md5sum: spec::md5sum(M::TYPE, &s).expect("vendored .msg parses"),
                definition: spec::full_text(M::TYPE, &s).expect("vendored .msg parses"),
            }
        })
        .clone()
}

macro_rules! msg_text {
    ($pkg:literal, $name:literal) => {
        (concat!($pkg, "/", $name), include_str!(concat!("../msg/", $pkg, "/", $name, ".msg")))
    };
}

pub const HEADER: (&str, &str) = msg_text!("std_msgs", "Header");

/// `time`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    pub fn from_ns(ns: u64) -> Time {
        Time { sec: (ns / 1_000_000_000) as u32, nsec: (ns % 1_000_000_000) as u32 }
    }
    pub fn ns(&self) -> u64 {
        self.sec as u64 * 1_000_000_000 + self.nsec as u64
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Header {
    pub seq: u32,
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    pub fn write(&self, w: &mut Writer) {
        w.u32(self.seq);
        w.u32(self.stamp.sec);
        w.u32(self.stamp.nsec);
        w.string(&self.frame_id);
    }
    pub fn read(r: &mut Reader) -> Result<Header, WireError> {
        Ok(Header { seq: r.u32()?, stamp: Time { sec: r.u32()?, nsec: r.u32()? }, frame_id: r.string()? })
    }
}

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

impl Message for JointState {
    const TYPE: &'static str = "sensor_msgs/JointState";
    fn sources() -> Sources {
        [msg_text!("sensor_msgs", "JointState"), HEADER].into_iter().collect()
    }
    fn write(&self, w: &mut Writer) {
        self.header.write(w);
        w.strings(&self.name);
        w.f64s(&self.position);
        w.f64s(&self.velocity);
        w.f64s(&self.effort);
    }
    fn read(r: &mut Reader) -> Result<Self, WireError> {
        Ok(JointState {
            header: Header::read(r)?,
            name: r.strings()?,
            position: r.f64s()?,
            velocity: r.f64s()?,
            effort: r.f64s()?,
        })
    }
}

/// `geometry_msgs/WrenchStamped` (force then torque, each x y z).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: [f64; 6],
}

impl Message for WrenchStamped {
    const TYPE: &'static str = "geometry_msgs/WrenchStamped";
    fn sources() -> Sources {
        [
            msg_text!("geometry_msgs", "WrenchStamped"),
            msg_text!("geometry_msgs", "Wrench"),
            msg_text!("geometry_msgs", "Vector3"),
            HEADER,
        ]
        .into_iter()
        .collect()
    }
    fn write(&self, w: &mut Writer) {
        self.header.write(w);
        self.wrench.iter().for_each(|v| w.f64(*v));
    }
    fn read(r: &mut Reader) -> Result<Self, WireError> {
        let header = Header::read(r)?;
        let mut wrench = [0.0; 6];
        for v in wrench.iter_mut() {
            *v = r.f64()?;
        }
        Ok(WrenchStamped { header, wrench })
    }
}

/// `std_msgs/Bool`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Bool(pub bool);

impl Message for Bool {
    const TYPE: &'static str = "std_msgs/Bool";
    fn sources() -> Sources {
        [msg_text!("std_msgs", "Bool")].into_iter().collect()
    }
    fn write(&self, w: &mut Writer) {
        w.bool(self.0);
    }
    fn read(r: &mut Reader) -> Result<Self, WireError> {
        Ok(Bool(r.bool()?))
    }
}

/// `std_msgs/Empty`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Empty;

impl Message for Empty {
    const TYPE: &'static str = "std_msgs/Empty";
    fn sources() -> Sources {
        [msg_text!("std_msgs", "Empty")].into_iter().collect()
    }
    fn write(&self, _: &mut Writer) {}
    fn read(_: &mut Reader) -> Result<Self, WireError> {
        Ok(Empty)
    }
}

/// `std_msgs/Float64`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Float64(pub f64);

impl Message for Float64 {
    const TYPE: &'static str = "std_msgs/Float64";
    fn sources() -> Sources {
        [msg_text!("std_msgs", "Float64")].into_iter().collect()
    }
    fn write(&self, w: &mut Writer) {
        w.f64(self.0);
    }
    fn read(r: &mut Reader) -> Result<Self, WireError> {
        Ok(Float64(r.f64()?))
    }
}

/// `std_msgs/UInt16`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UInt16(pub u16);

impl Message for UInt16 {
    const TYPE: &'static str = "std_msgs/UInt16";
    fn sources() -> Sources {
        [msg_text!("std_msgs", "UInt16")].into_iter().collect()
    }
    fn write(&self, w: &mut Writer) {
        w.u16(self.0);
    }
    fn read(r: &mut Reader) -> Result<Self, WireError> {
        Ok(UInt16(r.u16()?))
    }
}

/// Re-exported for the crates that vendor their own packages' texts.
#[macro_export]
macro_rules! vendored_msg {
    ($dir:literal, $pkg:literal, $name:literal) => {
        (concat!($pkg, "/", $name), include_str!(concat!($dir, "/", $pkg, "/", $name, ".msg")))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_state_reads_back_what_was_written_and_rejects_a_short_one() {
        let js = JointState {
            header: Header { seq: 7, stamp: Time { sec: 3, nsec: 5 }, frame_id: "base".into() },
            name: vec!["a".into(), "b".into()],
            position: vec![1.0, -2.0],
            velocity: vec![0.5, 0.25],
            effort: vec![],
        };
        let b = js.encode();
        // 4+8+(4+4) header, 4+(4+1)*2 names, 4+16, 4+16, 4.
        assert_eq!(b.len(), 20 + 14 + 20 + 20 + 4);
        assert_eq!(JointState::decode(&b).unwrap(), js);
        assert!(JointState::decode(&b[..b.len() - 1]).is_err());
        let mut longer = b.clone();
        longer.push(0);
        assert!(JointState::decode(&longer).is_err());
    }

    /// The sums genpy prints for Debian's std_msgs, sensor_msgs and geometry_msgs (`Type._md5sum`).
    #[test]
    fn md5_sums_of_the_common_types_are_the_published_ones() {
        assert_eq!(info::<Bool>().md5sum, "8b94c1b53db61fb6aed406028ad6332a");
        assert_eq!(info::<Empty>().md5sum, "d41d8cd98f00b204e9800998ecf8427e");
        assert_eq!(info::<Float64>().md5sum, "fdb28210bfa9d7c91146260178d9a584");
        assert_eq!(info::<JointState>().md5sum, "3066dcd76a6cfaef579bd0f34173e9fd");
        assert_eq!(info::<WrenchStamped>().md5sum, "d78d3cb249ce23087ade7e7d0c40cfa7");
    }
}
