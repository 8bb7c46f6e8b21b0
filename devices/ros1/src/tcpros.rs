//! TCPROS (the ROS wiki's "ROS/TCPROS" and "ROS/Connection Header"): a connection opens with
//! each side's header — a `uint32` length, then fields, each a `uint32` length and `key=value` —
//! and then carries messages, each a `uint32` length and the serialized message.

use std::collections::BTreeMap;
use std::io::{Read, Write};

/// The largest header or message taken from a peer (a longer length is a broken stream).
pub const MAX_FRAME: usize = 64 << 20;

pub type ConnHeader = BTreeMap<String, String>;

pub fn encode_header(fields: &[(&str, &str)]) -> Vec<u8> {
    let mut body = Vec::new();
    for (k, v) in fields {
        let f = format!("{k}={v}");
        body.extend_from_slice(&(f.len() as u32).to_le_bytes());
        body.extend_from_slice(f.as_bytes());
    }
    let mut out = (body.len() as u32).to_le_bytes().to_vec();
    out.extend_from_slice(&body);
    out
}

pub fn decode_header(b: &[u8]) -> Result<ConnHeader, String> {
    let mut h = ConnHeader::new();
    let mut at = 0;
    while at < b.len() {
        if b.len() - at < 4 {
            return Err("a header field's length is cut short".into());
        }
        let n = u32::from_le_bytes(b[at..at + 4].try_into().expect("4")) as usize;
        at += 4;
        if n > b.len() - at {
            return Err(format!("a header field of {n} bytes does not fit"));
        }
        let f = String::from_utf8_lossy(&b[at..at + n]);
        at += n;
        let (k, v) = f.split_once('=').ok_or_else(|| format!("a header field without `=`: `{f}`"))?;
        h.insert(k.to_string(), v.to_string());
    }
    Ok(h)
}

/// Reads one length-prefixed frame (a header or a message).
pub fn read_frame(r: &mut impl Read) -> std::io::Result<Vec<u8>> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len)?;
    let n = u32::from_le_bytes(len) as usize;
    if n > MAX_FRAME {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, format!("a frame of {n} bytes")));
    }
    let mut b = vec![0; n];
    r.read_exact(&mut b)?;
    Ok(b)
}

/// Writes one message frame.
pub fn write_frame(w: &mut impl Write, body: &[u8]) -> std::io::Result<()> {
    let mut b = Vec::with_capacity(body.len() + 4);
    b.extend_from_slice(&(body.len() as u32).to_le_bytes());
    b.extend_from_slice(body);
    w.write_all(&b)
}

/// Whether a peer's header agrees with ours on the type and its MD5 (`*` matches any), as
/// roscpp and rospy check; the reason in words if not.
pub fn check_peer(peer: &ConnHeader, ty: &str, md5: &str) -> Result<(), String> {
    if let Some(e) = peer.get("error") {
        return Err(e.clone());
    }
    let their_md5 = peer.get("md5sum").map(String::as_str).unwrap_or("");
    let their_type = peer.get("type").map(String::as_str).unwrap_or("");
    if their_md5 != "*" && md5 != "*" && their_md5 != md5 {
        return Err(format!(
            "message type mismatch: the peer has `{their_type}` (md5 {their_md5}), cabwipe `{ty}` (md5 {md5})"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A header is its total length, then each field's length and `key=value`.
    #[test]
    fn a_header_is_lengths_and_fields() {
        let b = encode_header(&[("topic", "/chatter")]);
        assert_eq!(&b[..], b"\x12\x00\x00\x00\x0e\x00\x00\x00topic=/chatter");
        let h = decode_header(&b[4..]).unwrap();
        assert_eq!(h["topic"], "/chatter");
        assert!(decode_header(b"\x40\x00\x00\x00ab").is_err());
    }

    #[test]
    fn a_wrong_md5_or_an_error_is_a_mismatch() {
        let mut h = ConnHeader::new();
        h.insert("md5sum".into(), "abc".into());
        assert!(check_peer(&h, "t", "abc").is_ok());
        assert!(check_peer(&h, "t", "*").is_ok());
        assert!(check_peer(&h, "t", "def").unwrap_err().contains("mismatch"));
        h.insert("error".into(), "no".into());
        assert_eq!(check_peer(&h, "t", "abc").unwrap_err(), "no");
    }
}
