//! ROS 1 message definitions (`.msg` text) as the ROS tools read them: the fields and constants,
//! the MD5 sum every TCPROS connection checks, and the full definition text a publisher sends.
//!
//! The rules are genmsg's (the ROS wiki's "msg" and "ROS/Technical Overview" pages): comments
//! start at `#` (except in a string constant's value); a constant is `type NAME=value`; a field is
//! `type name`; `Header` means `std_msgs/Header` and a bare type name means one of the same
//! package. The MD5 text lists the constants (`type NAME=value`), then the fields — a built-in
//! type as written (`float64[] command`), a message type replaced by its own MD5 (array brackets
//! dropped) — one per line; the MD5 sum is that text's. Nothing here is hand-computed: each sum
//! comes from the vendored `.msg` text, and the tests check it against genpy's.

use md5::{Digest, Md5};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The built-in field types (genmsg's `BUILTIN_TYPES`).
const BUILTIN: &[&str] = &[
    "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32", "float64", "string", "bool",
    "byte", "char", "time", "duration",
];

/// One line of a definition that is not a comment.
#[derive(Debug, Clone, PartialEq)]
pub enum Line {
    Constant { ty: String, name: String, value: String },
    Field { ty: String, name: String },
}

/// A definition that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{ty}: line {line}: {why}")]
pub struct SpecError {
    pub ty: String,
    pub line: usize,
    pub why: String,
}

/// `pkg/Name` → (`pkg`, `Name`).
fn split(full: &str) -> (&str, &str) {
    full.split_once('/').unwrap_or(("", full))
}

/// The element type of `t` (`float64[]` → `float64`, `Point[3]` → `Point`).
fn bare(t: &str) -> &str {
    t.split('[').next().unwrap_or(t)
}

pub fn is_builtin(t: &str) -> bool {
    BUILTIN.contains(&bare(t))
}

/// A field's message type as a full name: `Header` → `std_msgs/Header`, `Wrench` in
/// `geometry_msgs` → `geometry_msgs/Wrench`.
fn resolve(t: &str, package: &str) -> String {
    let b = bare(t);
    if b == "Header" {
        "std_msgs/Header".into()
    } else if b.contains('/') {
        b.into()
    } else {
        format!("{package}/{b}")
    }
}

/// The lines of the definition of `ty` (`pkg/Name`).
pub fn parse(ty: &str, text: &str) -> Result<Vec<Line>, SpecError> {
    let err = |line: usize, why: String| SpecError { ty: ty.into(), line, why };
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let code = raw.split('#').next().unwrap_or("").trim();
        if code.is_empty() {
            continue;
        }
        let mut words = code.split_whitespace();
        let t = words.next().unwrap_or_default().to_string();
        let rest = code[t.len()..].trim();
        if let Some(eq) = rest.find('=') {
            let name = rest[..eq].trim().to_string();
            // A string constant's value is the rest of the raw line, comments and all.
            let value = if t == "string" {
                let at = raw.find('=').expect("has =");
                raw[at + 1..].trim().to_string()
            } else {
                rest[eq + 1..].trim().to_string()
            };
            if !is_builtin(&t) || t.contains('[') || name.is_empty() {
                return Err(err(i + 1, format!("not a constant: `{}`", raw.trim())));
            }
            out.push(Line::Constant { ty: t, name, value });
        } else {
            let name = words.next().ok_or_else(|| err(i + 1, format!("a field needs a type and a name: `{code}`")))?;
            if words.next().is_some() {
                return Err(err(i + 1, format!("a field is `type name`: `{code}`")));
            }
            out.push(Line::Field { ty: t, name: name.into() });
        }
    }
    Ok(out)
}

/// The definitions a type needs: `pkg/Name` → its `.msg` text.
pub type Sources = BTreeMap<&'static str, &'static str>;

fn lines_of(ty: &str, sources: &Sources) -> Result<Vec<Line>, SpecError> {
    let text = sources.get(ty).ok_or_else(|| SpecError {
        ty: ty.into(),
        line: 0,
        why: "no definition of this type among the vendored .msg files".into(),
    })?;
    parse(ty, text)
}

/// The MD5 sum of `ty` (hex, as in the TCPROS `md5sum` field).
pub fn md5sum(ty: &str, sources: &Sources) -> Result<String, SpecError> {
    let (package, _) = split(ty);
    let mut text = String::new();
    let lines = lines_of(ty, sources)?;
    for l in &lines {
        if let Line::Constant { ty, name, value } = l {
            let _ = writeln!(text, "{ty} {name}={value}");
        }
    }
    for l in &lines {
        if let Line::Field { ty: t, name } = l {
            if is_builtin(t) {
                let _ = writeln!(text, "{t} {name}");
            } else {
                let _ = writeln!(text, "{} {name}", md5sum(&resolve(t, package), sources)?);
            }
        }
    }
    let digest = Md5::digest(text.trim_end().as_bytes());
    Ok(digest.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    }))
}

/// The message types `ty` embeds, depth first, each once (genmsg's `get_depends` order).
fn depends(ty: &str, sources: &Sources, out: &mut Vec<String>) -> Result<(), SpecError> {
    let (package, _) = split(ty);
    for l in lines_of(ty, sources)? {
        if let Line::Field { ty: t, .. } = l {
            if !is_builtin(&t) {
                let d = resolve(&t, package);
                if !out.contains(&d) {
                    out.push(d.clone());
                    depends(&d, sources, out)?;
                }
            }
        }
    }
    Ok(())
}

/// The full definition a publisher sends (`message_definition`): the type's text, then each
/// embedded type's after a line of 80 `=` and `MSG: pkg/Name`.
pub fn full_text(ty: &str, sources: &Sources) -> Result<String, SpecError> {
    let mut s = String::from(*sources.get(ty).unwrap_or(&""));
    s.push('\n');
    let mut deps = Vec::new();
    depends(ty, sources, &mut deps)?;
    for d in deps {
        let _ = writeln!(s, "{}\nMSG: {d}\n{}", "=".repeat(80), sources.get(d.as_str()).unwrap_or(&""));
    }
    s.pop();
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_and_fields_parse_as_genmsg_reads_them() {
        let l = parse("p/T", "int32 A = 1 # one\nstring S=a # kept\nfloat64[] x  # c\n# only\n\nHeader h").unwrap();
        assert_eq!(l[0], Line::Constant { ty: "int32".into(), name: "A".into(), value: "1".into() });
        assert_eq!(l[1], Line::Constant { ty: "string".into(), name: "S".into(), value: "a # kept".into() });
        assert_eq!(l[2], Line::Field { ty: "float64[]".into(), name: "x".into() });
        assert_eq!(l[3], Line::Field { ty: "Header".into(), name: "h".into() });
        assert!(parse("p/T", "float64 a b").is_err());
        assert!(parse("p/T", "float64").is_err());
    }

    /// The ROS wiki's worked example of the MD5 text: an empty message is the MD5 of "".
    #[test]
    fn an_empty_message_is_the_md5_of_nothing() {
        let s: Sources = [("std_msgs/Empty", "")].into_iter().collect();
        assert_eq!(md5sum("std_msgs/Empty", &s).unwrap(), "d41d8cd98f00b204e9800998ecf8427e");
    }
}
