//! The full-fidelity channels: every interface type as a `cabwipe_msgs/msg/...` ros2msg schema
//! and its CDR encoding, carrying every field (sequence numbers, lineage, generation). These are
//! what replay and report read; decoding and re-encoding is lossless (f64 bit patterns kept).
//!
//! Joint arrays travel as sequences of their `count` valid entries; the unused tail of the fixed
//! arrays decodes as zeros. `_reserved` fields are not recorded (always zero).

use crate::cdr::{CdrError, CdrReader, CdrWriter};
pub use crate::schema::{schema_text, SEPARATOR};
use cabwipe_interfaces::*;

/// A message type that can be recorded.
pub trait Message: Copy + Sized + 'static {
    /// Schema name, `package/msg/Type`.
    const SCHEMA_NAME: &'static str;
    /// The `.msg` definition, without dependencies.
    const DEFINITION: &'static str;
    /// Dependencies (`package/Type`, definition).
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = &[(LINEAGE_NAME, LINEAGE)];
    fn encode(&self, w: &mut CdrWriter);
    fn decode(r: &mut CdrReader) -> Result<Self, CdrError>;
    /// The lineage header.
    fn header(&self) -> &Header;
    /// Every recorded field as a number, named as in the schema, with its index for array
    /// fields (`wrench`, `Some(2)`): for per-field differences between two runs.
    fn fields(&self, f: &mut dyn FnMut(&str, Option<usize>, f64));
}

fn header_fields(h: &Header, f: &mut dyn FnMut(&str, Option<usize>, f64)) {
    f("header.seq", None, h.seq as f64);
    f("header.source_seq", None, h.source_seq as f64);
    f("header.source_stamp_ns", None, h.source_stamp_ns as f64);
    f("header.origin_wall_ns", None, h.origin_wall_ns as f64);
    f("header.generation", None, h.generation as f64);
}

fn array_fields(name: &str, v: &[f64], f: &mut dyn FnMut(&str, Option<usize>, f64)) {
    for (i, x) in v.iter().enumerate() {
        f(name, Some(i), *x);
    }
}

pub fn schema_of<T: Message>() -> String {
    schema_text(T::DEFINITION, T::DEPENDENCIES)
}

/// Encodes one message (a fresh buffer; the recorder reuses one with [`Message::encode`]).
pub fn to_cdr<T: Message>(m: &T) -> Vec<u8> {
    let mut w = CdrWriter::new();
    m.encode(&mut w);
    w.bytes().to_vec()
}

pub fn from_cdr<T: Message>(data: &[u8]) -> Result<T, CdrError> {
    T::decode(&mut CdrReader::new(data)?)
}

pub const LINEAGE_NAME: &str = "cabwipe_msgs/Lineage";
pub const LINEAGE: &str = "\
# Header of every cabwipe message: its own number, and the sensor sample it descends from.
uint64 seq              # number of this message on its service, from 0 per publisher generation
uint64 source_seq       # sequence number of the sensor sample it descends from
uint64 source_stamp_ns  # time of that sample (simulated time in a simulation)
uint64 origin_wall_ns   # CLOCK_MONOTONIC when the sensor stage acquired it
uint32 generation       # generation of the publishing process (+1 per restart or swap)
";

fn put_header(w: &mut CdrWriter, h: &Header) {
    w.u64(h.seq);
    w.u64(h.source_seq);
    w.u64(h.source_stamp_ns);
    w.u64(h.origin_wall_ns);
    w.u32(h.generation);
}

fn get_header(r: &mut CdrReader) -> Result<Header, CdrError> {
    Ok(Header {
        seq: r.u64()?,
        source_seq: r.u64()?,
        source_stamp_ns: r.u64()?,
        origin_wall_ns: r.u64()?,
        generation: r.u32()?,
        _reserved: 0,
    })
}

fn arr<const N: usize>(r: &mut CdrReader) -> Result<[f64; N], CdrError> {
    let mut a = [0.0; N];
    r.f64s(&mut a)?;
    Ok(a)
}

/// The ros2msg type of a field kind.
macro_rules! ros_type {
    (u64) => {
        "uint64"
    };
    (u32) => {
        "uint32"
    };
    (f64) => {
        "float64"
    };
    (text) => {
        "string"
    };
    ([2]) => {
        "float64[2]"
    };
    ([3]) => {
        "float64[3]"
    };
    ([4]) => {
        "float64[4]"
    };
    ([6]) => {
        "float64[6]"
    };
    ({seq $c:ident}) => {
        "float64[]"
    };
    ({points $c:ident}) => {
        "geometry_msgs/Point[]"
    };
}

macro_rules! put {
    ($w:ident, $m:ident, $f:ident, u64) => {
        $w.u64($m.$f)
    };
    ($w:ident, $m:ident, $f:ident, u32) => {
        $w.u32($m.$f)
    };
    ($w:ident, $m:ident, $f:ident, f64) => {
        $w.f64($m.$f)
    };
    ($w:ident, $m:ident, $f:ident, text) => {
        $w.string(&field_text(&$m.$f))
    };
    ($w:ident, $m:ident, $f:ident, [$n:literal]) => {
        $w.f64s(&$m.$f)
    };
    ($w:ident, $m:ident, $f:ident, {seq $c:ident}) => {
        $w.f64_seq(&$m.$f[..($m.$c as usize).min($m.$f.len())])
    };
    ($w:ident, $m:ident, $f:ident, {points $c:ident}) => {{
        let n = ($m.$c as usize).min($m.$f.len());
        $w.u32(n as u32);
        for p in &$m.$f[..n] {
            $w.f64s(p);
        }
    }};
}

/// Reads field `$f` into `$m`. A sequence's length sets its count field; all the sequences of
/// a message must agree on it (`$seen`: one was read).
macro_rules! get {
    ($r:ident, $m:ident, $seen:ident, $f:ident, u64) => {
        $m.$f = $r.u64()?
    };
    ($r:ident, $m:ident, $seen:ident, $f:ident, u32) => {
        $m.$f = $r.u32()?
    };
    ($r:ident, $m:ident, $seen:ident, $f:ident, f64) => {
        $m.$f = $r.f64()?
    };
    ($r:ident, $m:ident, $seen:ident, $f:ident, text) => {
        $m.$f = text_field(&$r.string()?)
    };
    ($r:ident, $m:ident, $seen:ident, $f:ident, [$n:literal]) => {
        $m.$f = arr($r)?
    };
    ($r:ident, $m:ident, $seen:ident, $f:ident, {seq $c:ident}) => {{
        let n = $r.f64_seq(&mut $m.$f)? as u32;
        counted(&mut $m.$c, n, &mut $seen, stringify!($f))?;
    }};
    ($r:ident, $m:ident, $seen:ident, $f:ident, {points $c:ident}) => {{
        let n = $r.u32()? as usize;
        if n > $m.$f.len() {
            return Err(CdrError::TooLong { len: n, max: $m.$f.len() });
        }
        for p in &mut $m.$f[..n] {
            $r.f64s(p)?;
        }
        counted(&mut $m.$c, n as u32, &mut $seen, stringify!($f))?;
    }};
}

/// A sequence of `n` entries: its count, checked against the message's other sequences.
fn counted(count: &mut u32, n: u32, seen: &mut bool, field: &str) -> Result<(), CdrError> {
    if *seen && *count != n {
        return Err(CdrError::Invalid(format!("{field} has {n} entries, the message's other sequences {count}")));
    }
    *count = n;
    *seen = true;
    Ok(())
}

macro_rules! named {
    ($f:ident, $m:ident, $fl:ident, u64) => {
        $f(stringify!($fl), None, $m.$fl as f64)
    };
    ($f:ident, $m:ident, $fl:ident, u32) => {
        $f(stringify!($fl), None, $m.$fl as f64)
    };
    ($f:ident, $m:ident, $fl:ident, f64) => {
        $f(stringify!($fl), None, $m.$fl)
    };
    // Text is not a number: not in the field list.
    ($f:ident, $m:ident, $fl:ident, text) => {
        ()
    };
    ($f:ident, $m:ident, $fl:ident, [$n:literal]) => {
        array_fields(stringify!($fl), &$m.$fl, $f)
    };
    ($f:ident, $m:ident, $fl:ident, {seq $c:ident}) => {
        array_fields(stringify!($fl), &$m.$fl[..($m.$c as usize).min($m.$fl.len())], $f)
    };
    // Points are compared by their count.
    ($f:ident, $m:ident, $fl:ident, {points $c:ident}) => {
        $f(stringify!($c), None, $m.$c as f64)
    };
}

/// One declaration per message: its ros2msg definition, CDR codec and field list all follow
/// from the field list (the lineage header first, then the fields in order). `{seq count}` is a
/// `float64[]` of the array's first `count` entries, `{points count}` a `geometry_msgs/Point[]`;
/// fields not listed (`count`, `_reserved`) are not on the wire and decode as zero or from the
/// sequences' lengths.
macro_rules! message {
    (
        $ty:ident, $about:literal,
        { $( $field:ident : $kind:tt $( # $doc:literal )? ),* $(,)? }
        $( depends $deps:expr )?
    ) => {
        impl Message for $ty {
            const SCHEMA_NAME: &'static str = concat!("cabwipe_msgs/msg/", stringify!($ty));
            const DEFINITION: &'static str = concat!(
                "# ", $about, "\ncabwipe_msgs/Lineage header\n",
                $( ros_type!($kind), " ", stringify!($field), $( "  # ", $doc, )? "\n", )*
            );
            $( const DEPENDENCIES: &'static [(&'static str, &'static str)] = $deps; )?
            fn encode(&self, w: &mut CdrWriter) {
                put_header(w, &self.header);
                $( put!(w, self, $field, $kind); )*
            }
            #[allow(unused_mut, unused_variables)]
            fn decode(r: &mut CdrReader) -> Result<Self, CdrError> {
                let mut m = $ty { header: get_header(r)?, ..Default::default() };
                let mut seen = false;
                $( get!(r, m, seen, $field, $kind); )*
                Ok(m)
            }
            fn header(&self) -> &Header {
                &self.header
            }
            fn fields(&self, f: &mut dyn FnMut(&str, Option<usize>, f64)) {
                header_fields(&self.header, f);
                $( named!(f, self, $field, $kind); )*
            }
        }
    };
}

message!(RawWrench, "F/T sample in the sensor frame F: [fx fy fz tx ty tz] (N, N*m).", { wrench: [6] });

message!(ContactState, "Wrench at the contact frame S (tool weight and bias compensated) and the pose of S in G.", {
    wrench_seq: u64,
    joint_state_seq: u64,
    wrench_s: [6],
    position_g: [3],
    orientation_g: [4] # "quaternion x y z w",
    bias_f: [6] # "the tared sensor bias, in F",
    flags: u32 # "1 = tared",
});

message!(ForceTwist, "Admittance twist in S: [vx vy vz wx wy wz].", { contact_seq: u64, twist: [6] });

message!(MotionTwist, "Path-tracking twist in S, the task selection it wants, and the tracker phase.", {
    contact_seq: u64,
    twist: [6],
    selection: [6],
    phase: u32 # "0 approach, 1 wiping, 2 retract, 3 done, 4 paused, 5 aborted",
});

message!(TrackingStatus, "Path tracker status, in the pattern plane P.", {
    contact_seq: u64,
    phase: u32,
    fault: u32,
    theta_hat: f64 # "arc length of the closest path point (m)",
    path_length: f64 # "(m)",
    tracking_error: f64 # "epsilon (m)",
    projected: [2] # "projected contact point in P (m)",
    closest: [2] # "closest path point in P (m)",
});

message!(ActuatorStatus, "What the actuator bridge did with a command.", {
    command_seq: u64,
    latency_ns: u64 # "sensor sample -> command at the bridge",
    rejected: u64,
    clamped: u64,
    watchdog_cycles: u64,
});

message!(SampleSkipped, "Lockstep only: a component publishes nothing for plant sample header.source_seq, or is ready.", {
    component: text,
    reason: u32 # "0 no output for the sample, 1 ports open (started or restarted)",
});

message!(JointState, "Joint positions (rad or m) and velocities, in chain order.", {
    stamp_ns: u64 # "when the joints were read",
    position: {seq count},
    velocity: {seq count},
});

message!(JointVelocityCommand, "Joint velocity command (rad/s or m/s), in chain order, and the inputs it was computed from.", {
    joint_state_seq: u64,
    force_twist_seq: u64,
    motion_twist_seq: u64,
    limited: u32 # "1 velocity-scaled, 2 held at a position limit, 4 watchdog stop, 8 deadline stop",
    velocity: {seq count},
});

message!(SimTruth, "Ground truth of the simulated plant (metrics only).", {
    normal_force: f64 # "N",
    surface_normal: [3] # "outward, at the centre of pressure, in G",
    tool_axis: [3] # "S z in G",
    limit_hits: u64,
    max_velocity_ratio: f64,
    missed_cycles: u64,
    contact_points: {points contact_count} # "the pad's points in contact, in G",
} depends &[(LINEAGE_NAME, LINEAGE), ("geometry_msgs/Point", crate::schema::POINT)]);

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip<T: Message + PartialEq + std::fmt::Debug>(m: T) {
        let b = to_cdr(&m);
        let back: T = from_cdr(&b).unwrap();
        assert_eq!(back, m);
        assert_eq!(to_cdr(&back), b);
        // Every truncation is an error, never a panic or a silently short message.
        for cut in 0..b.len().saturating_sub(7) {
            assert!(from_cdr::<T>(&b[..cut]).is_err(), "{} cut at {cut}", T::SCHEMA_NAME);
        }
    }

    fn h() -> Header {
        Header { seq: 7, source_seq: 9, source_stamp_ns: 11, origin_wall_ns: 13, generation: 2, _reserved: 0 }
    }

    #[test]
    fn every_type_roundtrips_bit_exactly() {
        roundtrip(RawWrench { header: h(), wrench: [1.0, -2.0, f64::MIN_POSITIVE, 0.1, -0.0, 1e300] });
        let mut js = JointState { header: h(), stamp_ns: 5, count: 3, ..Default::default() };
        js.position[..3].copy_from_slice(&[0.1, 0.2, 0.3]);
        js.velocity[..3].copy_from_slice(&[-0.1, -0.2, -0.3]);
        roundtrip(js);
        let mut c = JointVelocityCommand {
            header: h(),
            joint_state_seq: 1,
            force_twist_seq: 2,
            motion_twist_seq: 3,
            count: 7,
            limited: 5,
            ..Default::default()
        };
        c.velocity[6] = 0.5;
        roundtrip(c);
        roundtrip(ContactState {
            header: h(),
            wrench_seq: 1,
            joint_state_seq: 2,
            wrench_s: [1.0; 6],
            position_g: [2.0; 3],
            orientation_g: [0.0, 0.0, 0.0, 1.0],
            bias_f: [3.0; 6],
            flags: 1,
            _reserved: 0,
        });
        roundtrip(ForceTwist { header: h(), contact_seq: 4, twist: [0.5; 6] });
        roundtrip(MotionTwist {
            header: h(),
            contact_seq: 4,
            twist: [0.5; 6],
            selection: [1.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            phase: 1,
            _reserved: 0,
        });
        roundtrip(TrackingStatus {
            header: h(),
            contact_seq: 1,
            phase: 1,
            fault: 0,
            theta_hat: 0.3,
            path_length: 2.0,
            tracking_error: 1e-4,
            projected: [0.1, 0.2],
            closest: [0.1, 0.25],
        });
        let mut t = SimTruth { header: h(), normal_force: 10.0, contact_count: 2, ..Default::default() };
        t.contact_points[1] = [1.0, 2.0, 3.0];
        roundtrip(t);
        roundtrip(ActuatorStatus {
            header: h(),
            command_seq: 3,
            latency_ns: 150_000,
            rejected: 1,
            clamped: 2,
            watchdog_cycles: 3,
        });
        roundtrip(SampleSkipped { header: h(), component: text_field("ik_solver"), reason: SKIP_READY, _reserved: 0 });
    }

    #[test]
    fn sequences_of_one_count_must_agree_and_fit() {
        // A JointState written by hand: 3 positions, 2 velocities.
        let mut w = CdrWriter::new();
        put_header(&mut w, &h());
        w.u64(5);
        w.f64_seq(&[0.1, 0.2, 0.3]);
        w.f64_seq(&[0.1, 0.2]);
        match from_cdr::<JointState>(w.bytes()) {
            Err(CdrError::Invalid(why)) => assert_eq!(why, "velocity has 2 entries, the message's other sequences 3"),
            other => panic!("{other:?}"),
        }
        // More contact points than the message holds.
        let mut w = CdrWriter::new();
        put_header(&mut w, &h());
        for _ in 0..(1 + 3 + 3 + 1 + 1 + 1) {
            w.u64(0);
        }
        w.u32(MAX_CONTACT_POINTS as u32 + 1);
        assert!(matches!(from_cdr::<SimTruth>(w.bytes()), Err(CdrError::TooLong { .. })));
        // The definitions the macro writes are the schema's.
        assert!(JointState::DEFINITION.contains("float64[] position\nfloat64[] velocity\n"));
        assert!(SimTruth::DEFINITION.contains("geometry_msgs/Point[] contact_points"));
        assert_eq!(SimTruth::DEPENDENCIES.len(), 2);
    }

    #[test]
    fn schemas_name_their_dependencies() {
        let s = schema_of::<SimTruth>();
        assert!(s.contains("\nMSG: cabwipe_msgs/Lineage\n") && s.contains("\nMSG: geometry_msgs/Point\n"));
        assert_eq!(s.matches(SEPARATOR).count(), 2);
    }
}

#[cfg(test)]
mod declared {
    use super::*;

    #[test]
    fn a_declared_message_defines_what_it_encodes() {
        // The definition, field by field: the lineage header, then each field with its type.
        assert_eq!(
            ForceTwist::DEFINITION,
            "# Admittance twist in S: [vx vy vz wx wy wz].\ncabwipe_msgs/Lineage header\nuint64 contact_seq\nfloat64[6] twist\n"
        );
        assert!(
            TrackingStatus::DEFINITION.contains("\nfloat64 theta_hat  # arc length of the closest path point (m)\n")
        );
        assert_eq!(ContactState::SCHEMA_NAME, "cabwipe_msgs/msg/ContactState");
        // The wire: the header (36 bytes), then contact_seq and six doubles, as written by hand.
        let m = ForceTwist {
            header: Header {
                seq: 1,
                source_seq: 2,
                source_stamp_ns: 3,
                origin_wall_ns: 4,
                generation: 5,
                _reserved: 0,
            },
            contact_seq: 7,
            twist: [0.5, -1.0, 2.0, 0.0, 0.25, 8.0],
        };
        let mut w = CdrWriter::new();
        put_header(&mut w, &m.header);
        w.u64(7);
        w.f64s(&m.twist);
        let by_hand = w.bytes().to_vec();
        let mut w2 = CdrWriter::new();
        m.encode(&mut w2);
        assert_eq!(w2.bytes(), &by_hand[..]);
        // The field list names every numeric field, arrays element by element.
        let mut names = Vec::new();
        m.fields(&mut |n, i, _| names.push(format!("{n}{}", i.map(|i| format!("[{i}]")).unwrap_or_default())));
        assert_eq!(names.len(), 5 + 1 + 6);
        assert!(names.contains(&"contact_seq".to_string()) && names.contains(&"twist[5]".to_string()));
    }
}
