//! The manifest reference (`cabwipe manifest-reference`, `docs/manifest.md`), generated from the
//! manifest's own types: every key with its type, its default and its doc comment (the types'
//! JSON Schema, by `schemars`), and the range the manifest's checks hold it to — recorded while
//! `validate` checks the manifests it is given (`cabwipe_params::record_bounds`), so the ranges
//! shown are the code's, not a copy of them.

use crate::manifest::{Manifest, RawManifest};
use cabwipe_params::Bound;
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One key of the manifest: its dotted path (`sensor.netft.address`; `launch.node[].name` for a
/// table of an array, `hosts.<name>.components` for a table per name), what it holds, its
/// default and its doc comment.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    pub path: String,
    /// The table it sits in (`sensor.netft`), for the reference's headings.
    pub table: String,
    pub ty: String,
    pub default: Option<String>,
    /// The manifest must give it (no default).
    pub required: bool,
    pub doc: String,
}

/// Each table's path and doc comment, in the order the types declare them (a table before the
/// tables inside it).
pub type Tables = Vec<(String, String)>;

/// Every key of the manifest's types, in the order the types declare them, and each table's doc.
pub fn keys() -> (Vec<Key>, Tables) {
    let schema = serde_json::to_value(schemars::schema_for!(RawManifest)).expect("a schema is JSON");
    let defs = schema.get("$defs").and_then(Value::as_object).cloned().unwrap_or_default();
    let mut w = Walk { defs, keys: Vec::new(), tables: Tables::new() };
    w.table(&schema, "");
    (w.keys, w.tables)
}

struct Walk {
    defs: Map<String, Value>,
    keys: Vec<Key>,
    tables: Tables,
}

impl Walk {
    /// `s` with its `$ref` followed (and an `Option`'s null dropped), its own description kept
    /// over the referred type's.
    fn resolve(&self, s: &Value) -> Value {
        let mut s = s.clone();
        for _ in 0..8 {
            let target = s.get("$ref").and_then(Value::as_str).and_then(|r| r.strip_prefix("#/$defs/"));
            if let Some(t) = target.and_then(|t| self.defs.get(t)) {
                let mut t = t.clone();
                if let (Some(d), Some(o)) = (s.get("description").cloned(), t.as_object_mut()) {
                    o.insert("description".into(), d);
                }
                if let (Some(d), Some(o)) = (s.get("default").cloned(), t.as_object_mut()) {
                    o.insert("default".into(), d);
                }
                s = t;
                continue;
            }
            // Option<T> as `anyOf: [T, null]`.
            let any = s.get("anyOf").and_then(Value::as_array).cloned();
            if let Some(v) = any.filter(|v| v.len() == 2 && v.iter().any(|x| x.get("type") == Some(&"null".into()))) {
                let inner = v.into_iter().find(|x| x.get("type") != Some(&"null".into())).unwrap_or_default();
                let mut inner = inner;
                for k in ["description", "default"] {
                    if let (Some(d), Some(o)) = (s.get(k).cloned(), inner.as_object_mut()) {
                        o.entry(k).or_insert(d);
                    }
                }
                if let Some(o) = inner.as_object_mut() {
                    o.insert("x-optional".into(), true.into());
                }
                s = inner;
                continue;
            }
            break;
        }
        s
    }

    /// The keys of the table `s` at `path` ("" for the manifest itself).
    fn table(&mut self, s: &Value, path: &str) {
        let s = self.resolve(s);
        if !path.is_empty() {
            self.note_table(path, doc(&s));
        }
        if let Some(props) = s.get("properties").and_then(Value::as_object) {
            for (name, p) in props {
                let p2 = self.resolve(p);
                let child = if path.is_empty() { name.clone() } else { format!("{path}.{name}") };
                self.key_or_table(&p2, &child, path, required(&s, name));
            }
        }
        // A tagged enum (`pattern = { type = "spiral", … }`): its tag, then each variant's keys.
        let variants = s.get("oneOf").and_then(Value::as_array).cloned().unwrap_or_default();
        let tags: Vec<String> = variants
            .iter()
            .filter_map(|v| {
                let v = self.resolve(v);
                let t = v.get("properties")?.get("type")?.clone();
                t.get("const").or_else(|| t.get("enum").and_then(|e| e.get(0))).map(default_text)
            })
            .collect();
        if !tags.is_empty() {
            self.keys.push(Key {
                path: format!("{path}.type"),
                table: path.to_string(),
                ty: tags.join(" | "),
                default: None,
                required: true,
                doc: "Which kind: the keys of each are listed below it.".into(),
            });
        }
        for v in &variants {
            let v = self.resolve(v);
            let tag = v
                .get("properties")
                .and_then(|p| p.get("type"))
                .and_then(|t| t.get("const").or_else(|| t.get("enum").and_then(|e| e.get(0))))
                .and_then(Value::as_str);
            let Some(tag) = tag else { continue };
            let vpath = format!("{path} (type = \"{tag}\")");
            self.note_table(&vpath, doc(&v));
            for (name, p) in v.get("properties").and_then(Value::as_object).into_iter().flatten() {
                if name == "type" {
                    continue;
                }
                let p2 = self.resolve(p);
                self.key_or_table(&p2, &format!("{path}.{name}"), &vpath, required(&v, name));
            }
        }
    }

    /// A table's doc, the first one given kept and a second (the type's own, after the field's)
    /// appended.
    fn note_table(&mut self, path: &str, doc: String) {
        match self.tables.iter_mut().find(|(p, _)| p == path) {
            Some((_, d)) if !doc.is_empty() && !d.contains(&doc) => *d = format!("{d} {doc}").trim().to_string(),
            Some(_) => {}
            None => self.tables.push((path.to_string(), doc)),
        }
    }

    fn key_or_table(&mut self, p: &Value, path: &str, table: &str, required: bool) {
        if is_table(p) {
            self.table(p, path);
            return;
        }
        // A table per name (`[hosts.<name>]`) or an array of tables (`[[launch.node]]`).
        for (holds, suffix) in [("additionalProperties", ".<name>"), ("items", "[]")] {
            let Some(inner) = p.get(holds).filter(|a| a.is_object()).map(|a| self.resolve(a)) else { continue };
            if is_table(&inner) {
                let each = format!("{path}{suffix}");
                self.note_table(&each, doc(p));
                self.table(&inner, &each);
                return;
            }
        }
        let key = Key {
            path: path.to_string(),
            table: table.to_string(),
            ty: type_of(self, p),
            default: p.get("default").map(default_text),
            required,
            doc: doc(p),
        };
        // A key shared by a tagged enum's variants (the surface's `pose`) is listed once.
        if !self.keys.contains(&key) {
            self.keys.push(key);
        }
    }
}

/// Whether the table `s` lists `name` among the keys it must have.
fn required(s: &Value, name: &str) -> bool {
    s.get("required").and_then(Value::as_array).is_some_and(|r| r.iter().any(|x| x == name))
}

/// Whether a schema is a table of named keys (a struct or a tagged enum), not a value.
fn is_table(s: &Value) -> bool {
    s.get("properties").is_some_and(|p| p.as_object().is_some_and(|o| !o.is_empty()))
        || s.get("oneOf").and_then(Value::as_array).is_some_and(|v| v.iter().all(|x| x.get("properties").is_some()))
            && s.get("oneOf").is_some()
}

fn doc(s: &Value) -> String {
    let d = s.get("description").and_then(Value::as_str).unwrap_or("");
    // Rust doc links (`[`Law`]`) read as plain code here.
    let d = d.split_whitespace().collect::<Vec<_>>().join(" ");
    let mut out = String::new();
    let mut rest = d.as_str();
    while let Some(i) = rest.find("[`") {
        let Some(j) = rest[i..].find("`]").map(|j| i + j) else { break };
        out.push_str(&rest[..i]);
        out.push_str(&rest[i + 1..j + 1]);
        rest = &rest[j + 2..];
    }
    out.push_str(rest);
    out
}

/// What a value holds, as a TOML user reads it: `float`, `[float; 3]`, `"paper" | "damped"`, …
fn type_of(w: &Walk, s: &Value) -> String {
    let s = w.resolve(s);
    let optional = s.get("x-optional").is_some() || types(&s).contains(&"null".to_string());
    let base = if let Some(e) = s.get("enum").and_then(Value::as_array) {
        e.iter().filter(|v| !v.is_null()).map(default_text).collect::<Vec<_>>().join(" | ")
    } else if let Some(v) = s.get("oneOf").and_then(Value::as_array) {
        v.iter()
            .map(|x| w.resolve(x))
            .map(|x| match x.get("const").or_else(|| x.get("enum").and_then(|e| e.get(0))) {
                Some(c) => default_text(c),
                None => type_of(w, &x),
            })
            .collect::<Vec<_>>()
            .join(" | ")
    } else {
        let t: Vec<String> = types(&s).into_iter().filter(|t| t != "null").collect();
        match t.first().map(String::as_str) {
            Some("number") => "float".into(),
            Some("integer") => "integer".into(),
            Some("boolean") => "bool".into(),
            Some("string") => "string".into(),
            Some("array") => {
                let item = s.get("items").map(|i| type_of(w, i)).unwrap_or_else(|| "value".into());
                match (s.get("minItems"), s.get("maxItems")) {
                    (Some(a), Some(b)) if a == b => format!("[{item}; {a}]"),
                    _ => format!("[{item}, …]"),
                }
            }
            Some("object") => "table".into(),
            _ => "value".into(),
        }
    };
    if optional {
        format!("{base} (optional)")
    } else {
        base
    }
}

fn types(s: &Value) -> Vec<String> {
    match s.get("type") {
        Some(Value::String(t)) => vec![t.clone()],
        Some(Value::Array(v)) => v.iter().filter_map(|t| t.as_str().map(String::from)).collect(),
        _ => Vec::new(),
    }
}

/// A default as TOML writes it (`0.05`, `"on-failure"`, `[0.0, 0.0, 1.0]`); `null` is no default.
fn default_text(v: &Value) -> String {
    match v {
        Value::Null => "none".into(),
        Value::String(s) => format!("\"{s}\""),
        Value::Array(a) => format!("[{}]", a.iter().map(default_text).collect::<Vec<_>>().join(", ")),
        Value::Object(o) if o.is_empty() => "{}".into(),
        Value::Object(o) => {
            format!(
                "{{ {} }}",
                o.iter().map(|(k, v)| format!("{k} = {}", default_text(v))).collect::<Vec<_>>().join(", ")
            )
        }
        Value::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() && f.fract() == 0.0 && f.abs() < 1e15 => format!("{f:.1}"),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// The ranges the manifest's checks held each key to while validating `manifests` (each must
/// validate), by key.
pub fn bounds_of(manifests: &[PathBuf]) -> anyhow::Result<BTreeMap<String, Vec<Bound>>> {
    let mut out: BTreeMap<String, Vec<Bound>> = BTreeMap::new();
    for m in manifests {
        let (r, got) = cabwipe_params::record_bounds(|| Manifest::load(m));
        r.map_err(|e| anyhow::anyhow!("{e}"))?;
        for b in got.into_iter().filter(|b| b.tagged) {
            let seen = out.entry(b.field.clone()).or_default();
            if !seen.contains(&b) {
                seen.push(b);
            }
        }
    }
    Ok(out)
}

fn range_text(bounds: &[Bound]) -> String {
    let one = |b: &Bound| {
        let unit = if b.unit.is_empty() { String::new() } else { format!(" {}", b.unit) };
        match (b.lo, b.hi) {
            (lo, hi) if lo == 0.0 && hi.is_infinite() => (if b.lo_open { "> 0" } else { "≥ 0" }).to_string(),
            (lo, hi) => format!("[{lo}, {hi}]{unit}"),
        }
    };
    // A `within` bound is tighter than the `positive` that often precedes it: show the tighter.
    let tight: Vec<&Bound> = bounds.iter().filter(|b| b.hi.is_finite()).collect();
    let shown: Vec<String> =
        if tight.is_empty() { bounds.iter().map(one).collect() } else { tight.into_iter().map(one).collect() };
    let mut shown = shown;
    shown.dedup();
    shown.join("; ")
}

/// The recorded bounds whose field is no key of the manifest (a nested check's field named
/// without its table): each is a range the reference would lose.
pub fn unmatched_bounds(manifests: &[PathBuf]) -> anyhow::Result<Vec<String>> {
    let (keys, _) = keys();
    let bounds = bounds_of(manifests)?;
    Ok(bounds.into_keys().filter(|f| !keys.iter().any(|k| &k.path == f)).collect())
}

/// The reference as Markdown: a heading per table with its doc, a row per key.
pub fn markdown(manifests: &[PathBuf]) -> anyhow::Result<String> {
    let (keys, tables) = keys();
    let bounds = bounds_of(manifests)?;
    let cell = |s: &str| s.replace('|', "\\|");
    let mut out = String::from(
        "# Manifest reference\n\n\
         Generated by `cabwipe manifest-reference launch/*.toml launch/*/*.toml > docs/manifest.md` from the\n\
         manifest's types (key, type, default, the doc comment) and from the checks `validate` made on the\n\
         shipped manifests (range); `tests/readme_cli.rs` fails when this file differs from what the code\n\
         generates. Units are SI (m, s, N, N·m, rad) unless a key says otherwise; frames as in the paper: G\n\
         (base), N (flange), F (sensor), S (contact), P (pattern plane) — see [frames](frames.md). Signs: a\n\
         pressing force reads f_z < 0 in S, so the force set-point and the admittance gains are negative.\n\
         A range of \"—\" means no numeric bound was checked on the shipped manifests (a string, a\n\
         table, or a value checked against another: the chain's joints, the sensor's range).\n",
    );
    let mut by_table: BTreeMap<&str, Vec<&Key>> = BTreeMap::new();
    for k in &keys {
        by_table.entry(&k.table).or_default().push(k);
    }
    let order = tables.iter().map(|(t, _)| t.as_str()).chain(std::iter::once(""));
    for t in order.filter(|t| by_table.contains_key(t)) {
        let heading = if t.is_empty() { "(top level)".to_string() } else { format!("`[{t}]`") };
        out.push_str(&format!("\n## {heading}\n\n"));
        if let Some((_, d)) = tables.iter().find(|(p, d)| p == t && !d.is_empty()) {
            out.push_str(&format!("{d}\n\n"));
        }
        out.push_str("| key | type | default | range | meaning |\n|---|---|---|---|---|\n");
        for k in &by_table[t] {
            let name = k.path.rsplit('.').next().unwrap_or(&k.path);
            let range = bounds.get(&k.path).map(|b| range_text(b)).filter(|r| !r.is_empty());
            out.push_str(&format!(
                "| `{name}` | {} | {} | {} | {} |\n",
                cell(&k.ty),
                match (&k.default, k.required, k.ty.ends_with("(optional)")) {
                    (Some(d), _, _) => format!("`{}`", cell(d)),
                    (None, true, _) => "required".into(),
                    (None, false, true) => "none".into(),
                    (None, false, false) => "see meaning".into(),
                },
                cell(range.as_deref().unwrap_or("—")),
                cell(&k.doc)
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Vec<PathBuf> {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut v = Vec::new();
        for dir in ["launch", "launch/examples", "launch/hardware"] {
            for e in std::fs::read_dir(root.join(dir)).unwrap().flatten() {
                if e.path().extension().is_some_and(|x| x == "toml") {
                    v.push(e.path());
                }
            }
        }
        v.sort();
        v
    }

    #[test]
    fn every_key_has_its_meaning_written() {
        let (keys, _) = keys();
        assert!(keys.len() > 250, "{} keys", keys.len());
        let bare: Vec<&str> = keys.iter().filter(|k| k.doc.is_empty()).map(|k| k.path.as_str()).collect();
        assert!(bare.is_empty(), "keys without a doc comment in their type: {bare:?}");
    }

    /// The paths of every key a TOML table sets, matched to the reference's keys (a name of a
    /// table per name as `<name>`, an array of tables as `[]`); the ones that match none.
    fn unknown_keys(t: &toml::Table, path: &str, keys: &[Key], tables: &Tables, out: &mut Vec<String>) {
        let is_key = |p: &str| keys.iter().any(|k| k.path == p);
        let is_table = |p: &str| {
            tables
                .iter()
                .any(|(t, _)| t == p || t.starts_with(&format!("{p} (type")) || t.starts_with(&format!("{p}.")))
        };
        for (k, v) in t {
            let here = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
            let named = format!("{path}.<name>");
            let p = [here.clone(), named].into_iter().find(|p| is_key(p) || is_table(p) || is_table(&format!("{p}[]")));
            let Some(p) = p else {
                out.push(here);
                continue;
            };
            match v {
                _ if is_key(&p) => {}
                toml::Value::Table(inner) => unknown_keys(inner, &p, keys, tables, out),
                toml::Value::Array(items) => {
                    for i in items.iter().filter_map(toml::Value::as_table) {
                        unknown_keys(i, &format!("{p}[]"), keys, tables, out);
                    }
                }
                _ => out.push(here),
            }
        }
    }

    #[test]
    fn every_key_of_the_shipped_manifests_is_in_the_reference() {
        let (keys, tables) = keys();
        let mut missing = Vec::new();
        for m in shipped() {
            let t: toml::Table = toml::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
            let mut here = Vec::new();
            unknown_keys(&t, "", &keys, &tables, &mut here);
            missing.extend(here.into_iter().map(|k| format!("{}: {k}", m.display())));
        }
        assert!(missing.is_empty(), "keys of shipped manifests the reference does not list: {missing:#?}");
        // And a key the types do not have is found (the check can fail).
        let t: toml::Table = toml::from_str("[admittance]\nkz = -0.03\nkzz = 1.0\n").unwrap();
        let mut out = Vec::new();
        unknown_keys(&t, "", &keys, &tables, &mut out);
        assert_eq!(out, ["admittance.kzz"]);
    }

    #[test]
    fn every_range_a_check_holds_is_shown_on_its_key() {
        let u = unmatched_bounds(&shipped()).unwrap();
        assert!(u.is_empty(), "ranges recorded for fields that are no key: {u:?}");
    }
}
