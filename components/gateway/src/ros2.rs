//! rmw_zenoh's conventions, so that ROS 2 tools on a machine with `RMW_IMPLEMENTATION =
//! rmw_zenoh_cpp` see the cell's standard views (`/joint_states`, `/tf`, `/viz/wrench_s`, …):
//!
//! - a topic's key is `<domain>/<topic>/<DDS type name>/<type hash>`, e.g.
//!   `0/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e…`;
//! - the type hash is REP 2011's RIHS01: SHA-256 of the type description (the type and every
//!   type it refers to, fields with their type ids, capacities and nested names; no default values)
//!   as JSON with `", "` and `": "` separators;
//! - every publisher declares a liveliness token
//!   `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/MP/<enclave>/<namespace>/<node>/<topic>/<type>/<hash>/<qos>`
//!   (a `/` inside a name becomes `%`; `%` is an empty namespace or enclave), its node one ending at
//!   `NN/<enclave>/<namespace>/<node>`;
//! - each sample carries an attachment: its sequence number and source timestamp (i64, little
//!   endian) and the publisher's 16-byte GID (a sequence: its length as a LEB128 varint, then the
//!   bytes), in zenoh-ext's serialization.
//!
//! Written from rmw_zenoh's design document and sources (github.com/ros2/rmw_zenoh) and REP 2011;
//! the attachment is the keyless layout of rmw_zenoh since 2025 (Rolling, Kilted and the Humble
//! backport). Not checked against a ROS 2 installation here (none on this machine).

use sha2::{Digest, Sha256};

/// One field of a message definition as the type description has it.
#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    type_id: u32,
    capacity: u64,
    string_capacity: u64,
    nested: String,
}

/// REP 2011's field type ids (type_description_interfaces/msg/FieldType).
fn primitive_id(t: &str) -> Option<u32> {
    Some(match t {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "char" => 13,
        "wchar" => 14,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

/// `pkg/Type` or `pkg/msg/Type` → `pkg/msg/Type`.
fn full_name(t: &str) -> String {
    match t.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, ty] => format!("{pkg}/msg/{ty}"),
        _ => t.to_string(),
    }
}

/// The fields of one `.msg` definition (comments and constants skipped).
fn fields(definition: &str) -> Result<Vec<Field>, String> {
    let mut out = Vec::new();
    for line in definition.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name)) = (parts.next(), parts.next()) else {
            return Err(format!("`{line}`: no field name"));
        };
        if name.contains('=') || parts.next().is_some_and(|p| p.starts_with('=')) {
            continue; // a constant
        }
        let (base, array) = match ty.find('[') {
            Some(i) => (&ty[..i], Some(&ty[i + 1..ty.len() - 1])),
            None => (ty, None),
        };
        let (base, string_capacity) = match base.split_once("<=") {
            Some((b, n)) => (b, n.parse::<u64>().map_err(|_| format!("`{ty}`: bad bound"))?),
            None => (base, 0),
        };
        let (mut type_id, nested) = match primitive_id(base) {
            Some(id) if string_capacity > 0 => (if id == 17 { 21 } else { 22 }, String::new()),
            Some(id) => (id, String::new()),
            None => (1, full_name(base)),
        };
        let mut capacity = 0;
        match array {
            None => {}
            Some("") => type_id += 144,
            Some(a) => match a.strip_prefix("<=") {
                Some(n) => {
                    type_id += 96;
                    capacity = n.parse().map_err(|_| format!("`{ty}`: bad bound"))?;
                }
                None => {
                    type_id += 48;
                    capacity = a.parse().map_err(|_| format!("`{ty}`: bad array size"))?;
                }
            },
        }
        out.push(Field { name: name.to_string(), type_id, capacity, string_capacity, nested });
    }
    Ok(out)
}

fn json_string(s: &str) -> String {
    serde_json::to_string(s).expect("a string serializes")
}

fn description_json(name: &str, fields: &[Field]) -> String {
    let f: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
                json_string(&f.name),
                f.type_id,
                f.capacity,
                f.string_capacity,
                json_string(&f.nested)
            )
        })
        .collect();
    format!("{{\"type_name\": {}, \"fields\": [{}]}}", json_string(name), f.join(", "))
}

/// The RIHS01 hash of the type `name` (`sensor_msgs/msg/JointState`) whose ros2msg schema text
/// (definition, then `MSG: pkg/Type` sections, as in an MCAP file) is `schema`.
pub fn type_hash(name: &str, schema: &str) -> Result<String, String> {
    let mut sections = schema.split(cabwipe_recording::schema::SEPARATOR);
    let main = fields(sections.next().unwrap_or(""))?;
    let mut refs: Vec<(String, Vec<Field>)> = Vec::new();
    for s in sections {
        let s = s.trim_start_matches('\n');
        let (header, def) = s.split_once('\n').unwrap_or((s, ""));
        let Some(dep) = header.strip_prefix("MSG: ") else { return Err(format!("`{header}`: expected MSG: pkg/Type")) };
        refs.push((full_name(dep.trim()), fields(def)?));
    }
    refs.sort_by(|a, b| a.0.cmp(&b.0));
    refs.dedup_by(|a, b| a.0 == b.0);
    let r: Vec<String> = refs.iter().map(|(n, f)| description_json(n, f)).collect();
    let json = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        description_json(&full_name(name), &main),
        r.join(", ")
    );
    let digest = Sha256::digest(json.as_bytes());
    Ok(format!("RIHS01_{}", digest.iter().map(|b| format!("{b:02x}")).collect::<String>()))
}

/// `sensor_msgs/msg/JointState` → `sensor_msgs::msg::dds_::JointState_`.
pub fn dds_type(name: &str) -> String {
    let n = full_name(name);
    let parts: Vec<&str> = n.split('/').collect();
    match parts.as_slice() {
        [pkg, kind, ty] => format!("{pkg}::{kind}::dds_::{ty}_"),
        _ => n.clone(),
    }
}

/// The data key of `topic` (`/joint_states`).
pub fn topic_key(domain: u32, topic: &str, dds_type: &str, hash: &str) -> String {
    format!("{domain}/{}/{dds_type}/{hash}", topic.trim_matches('/'))
}

/// A name inside a liveliness token: `/` → `%`; empty → `%`.
fn mangle(s: &str) -> String {
    if s.is_empty() {
        "%".into()
    } else {
        s.replace('/', "%")
    }
}

/// The QoS part of a token for the default publisher profile (reliable, volatile, keep last 10).
pub const DEFAULT_QOS: &str = "::,10:,:,:,,";

/// What identifies the process's node in the ROS 2 graph.
#[derive(Debug, Clone)]
pub struct NodeId {
    pub domain: u32,
    /// The zenoh session's id (hex).
    pub zid: String,
    pub node: String,
}

impl NodeId {
    fn prefix(&self, entity: u32, kind: &str) -> String {
        format!("@ros2_lv/{}/{}/0/{entity}/{kind}/%/%/{}", self.domain, self.zid, mangle(&self.node))
    }

    /// The node's token (entity id 0).
    pub fn node_token(&self) -> String {
        self.prefix(0, "NN")
    }

    /// Publisher `entity`'s token.
    pub fn publisher_token(&self, entity: u32, topic: &str, dds_type: &str, hash: &str) -> String {
        format!("{}/{}/{dds_type}/{hash}/{DEFAULT_QOS}", self.prefix(entity, "MP"), mangle(topic))
    }
}

/// A sample's attachment (zenoh-ext serialization): sequence number, source timestamp (ns of
/// the wall clock), the publisher's GID.
pub fn attachment(sequence: i64, timestamp_ns: i64, gid: &[u8; 16]) -> Vec<u8> {
    let mut v = Vec::with_capacity(33);
    v.extend_from_slice(&sequence.to_le_bytes());
    v.extend_from_slice(&timestamp_ns.to_le_bytes());
    v.push(16); // the sequence's length, a one-byte LEB128 varint
    v.extend_from_slice(gid);
    v
}

/// A publisher's GID: 16 bytes of the SHA-256 of its liveliness token (unique per token; rmw_zenoh
/// itself hashes the token too, with another hash — the value only has to be stable and unique).
pub fn gid_of(token: &str) -> [u8; 16] {
    let d = Sha256::digest(token.as_bytes());
    let mut g = [0u8; 16];
    g.copy_from_slice(&d[..16]);
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use cabwipe_recording::views;

    #[test]
    fn type_hashes_match_the_published_ones() {
        // std_msgs/msg/String: the hash in rmw_zenoh's README (`ros2 topic echo /chatter`).
        assert_eq!(
            type_hash("std_msgs/msg/String", &views::STRING.schema()).unwrap(),
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
        // The three views the gateway offers to ROS 2: the hashes ROS 2 Jazzy installs
        // (share/<package>/msg/<Name>.json, `type_hashes[0].hash_string`), which `ros2 topic
        // info -v` prints as the topic type hash — all 64 hex digits.
        for (view, published) in [
            (&views::JOINT_STATE, "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"),
            (&views::WRENCH_STAMPED, "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77"),
            (&views::TF_MESSAGE, "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"),
        ] {
            assert_eq!(type_hash(view.name, &view.schema()).unwrap(), published, "{}", view.name);
        }
    }

    #[test]
    fn fields_get_rep_2011_type_ids() {
        let f =
            fields("string[] name\nfloat64[3] p\nint32[<=4] b\nstring<=8 s\npkg/Foo f\npkg/Foo[] fs\nint32 K=3\n# c\n")
                .unwrap();
        let ids: Vec<(u32, u64, u64)> = f.iter().map(|f| (f.type_id, f.capacity, f.string_capacity)).collect();
        assert_eq!(ids, [(161, 0, 0), (59, 3, 0), (102, 4, 0), (21, 0, 8), (1, 0, 0), (145, 0, 0)]);
        assert_eq!(f[4].nested, "pkg/msg/Foo");
    }

    #[test]
    fn keys_tokens_and_attachments_follow_rmw_zenoh() {
        let t = dds_type("sensor_msgs/msg/JointState");
        assert_eq!(t, "sensor_msgs::msg::dds_::JointState_");
        assert_eq!(
            topic_key(0, "/joint_states", &t, "RIHS01_ab"),
            "0/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_ab"
        );
        let n = NodeId { domain: 0, zid: "1f2e".into(), node: "cabwipe_cell".into() };
        assert_eq!(n.node_token(), "@ros2_lv/0/1f2e/0/0/NN/%/%/cabwipe_cell");
        assert_eq!(
            n.publisher_token(3, "/viz/wrench_s", "geometry_msgs::msg::dds_::WrenchStamped_", "RIHS01_ab"),
            "@ros2_lv/0/1f2e/0/3/MP/%/%/cabwipe_cell/%viz%wrench_s/geometry_msgs::msg::dds_::WrenchStamped_/RIHS01_ab/::,10:,:,:,,"
        );
        let a = attachment(7, -2, &[9; 16]);
        assert_eq!(a.len(), 33);
        assert_eq!(&a[..8], &7i64.to_le_bytes());
        assert_eq!(&a[8..16], &(-2i64).to_le_bytes());
        assert_eq!(a[16], 16);
        assert!(a[17..].iter().all(|b| *b == 9));
    }
}
