//! The live view's parameters: the manifest's values of the swappable components, named
//! `<component>.<key>` as `cabwipe swap --set` takes them (`admittance.kz`,
//! `sensor.netft.host`; a user node's `lowpass.params.cutoff_hz`). Setting one asks the launch for
//! a make-before-break swap of its owner with that override; the parameter takes the new value
//! only when the swap succeeded, and the answer (generation and gap, or why not) comes back as a
//! status message.

use cabwipe_graph::Component;
use foxglove::websocket::{
    AnyClient, GetParametersResponder, Parameter, ParameterHandler, ParameterValue, SetParametersResponder, Status,
};
use foxglove::WebSocketServerHandle;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// Where the parameters come from: the manifest as written, and each user node's name and
/// `params`.
pub struct Source {
    pub manifest_text: String,
    pub user_nodes: Vec<(String, serde_json::Value)>,
}

/// The stages whose sections are parameters (the plant is not swapped).
const SECTIONS: [Component; 6] = Component::STAGES;

/// A parameter's value as Foxglove shows it, from a TOML value (`None`: not shown, e.g. a table
/// of tables or a mixed array).
pub fn to_parameter(v: &toml::Value) -> Option<ParameterValue> {
    Some(match v {
        toml::Value::Integer(i) => ParameterValue::Integer(*i),
        toml::Value::Float(x) => ParameterValue::Float64(*x),
        toml::Value::Boolean(b) => ParameterValue::Bool(*b),
        toml::Value::String(s) => ParameterValue::String(s.clone()),
        toml::Value::Array(a) => ParameterValue::Array(a.iter().map(to_parameter).collect::<Option<Vec<_>>>()?),
        toml::Value::Datetime(_) | toml::Value::Table(_) => return None,
    })
}

/// The TOML literal of a value set from Foxglove, in the type of the manifest's value `was`
/// (a JSON number `150` for a float key is `150.0`; `2.0` for an integer key is `2`).
pub fn to_toml(v: &ParameterValue, was: Option<&ParameterValue>) -> Result<String, String> {
    Ok(match (v, was) {
        (ParameterValue::Float64(x), Some(ParameterValue::Integer(_))) if x.fract() == 0.0 && x.abs() < 9e15 => {
            format!("{}", *x as i64)
        }
        (ParameterValue::Integer(i), Some(ParameterValue::Float64(_))) => format!("{:?}", *i as f64),
        (ParameterValue::Float64(x), _) if x.is_finite() => format!("{x:?}"),
        (ParameterValue::Float64(x), _) => return Err(format!("{x} is not a finite number")),
        (ParameterValue::Integer(i), _) => i.to_string(),
        (ParameterValue::Bool(b), _) => b.to_string(),
        (ParameterValue::String(s), _) => toml::Value::String(s.clone()).to_string(),
        (ParameterValue::Array(a), w) => {
            let inner = match w {
                Some(ParameterValue::Array(wa)) => wa.first(),
                _ => None,
            };
            let items: Result<Vec<String>, String> = a.iter().map(|x| to_toml(x, inner)).collect();
            format!("[{}]", items?.join(", "))
        }
        (ParameterValue::Dict(_), _) => return Err("a dictionary is not a manifest value".into()),
    })
}

/// Adds the scalars and arrays under `t` as `prefix.key`, descending into tables.
fn flatten(prefix: &str, t: &toml::Table, out: &mut BTreeMap<String, ParameterValue>) {
    for (k, v) in t {
        let name = format!("{prefix}.{k}");
        match v {
            toml::Value::Table(sub) => flatten(&name, sub, out),
            v => {
                if let Some(p) = to_parameter(v) {
                    out.insert(name, p);
                }
            }
        }
    }
}

/// The manifest's parameters: each swappable stage's section and each user node's `params`.
pub fn from_manifest(m: &Source) -> BTreeMap<String, ParameterValue> {
    let mut out = BTreeMap::new();
    let Ok(doc) = m.manifest_text.parse::<toml::Table>() else { return out };
    for s in SECTIONS {
        if let Some(toml::Value::Table(t)) = doc.get(s.name()) {
            flatten(s.name(), t, &mut out);
        }
    }
    for (name, params) in &m.user_nodes {
        if let Ok(toml::Value::Table(t)) = serde_json::from_value::<toml::Value>(params.clone()) {
            flatten(&format!("{name}.params"), &t, &mut out);
        }
    }
    out
}

/// Which component owns `name`, and the override its swap takes: `admittance.kz` →
/// (`admittance`, `admittance.kz`); `lowpass.params.cutoff_hz` → (`lowpass`, `params.cutoff_hz`).
pub fn owner(m: &Source, name: &str) -> Result<(String, String), String> {
    let (head, rest) = name.split_once('.').ok_or_else(|| format!("`{name}`: not `<component>.<key>`"))?;
    if SECTIONS.iter().any(|s| s.name() == head) {
        return Ok((head.to_string(), name.to_string()));
    }
    if m.user_nodes.iter().any(|(n, _)| n == head) {
        return Ok((head.to_string(), rest.to_string()));
    }
    Err(format!("`{name}`: no swappable component `{head}` in this graph"))
}

/// The parameter handler: the current values, and swaps on set.
pub struct Params {
    manifest: Source,
    graph: String,
    values: Mutex<BTreeMap<String, ParameterValue>>,
    /// The server, to broadcast new values and the swaps' answers (set once it started).
    pub server: Mutex<Option<WebSocketServerHandle>>,
}

impl Params {
    pub fn new(manifest: Source, graph: &str) -> Arc<Params> {
        let values = Mutex::new(from_manifest(&manifest));
        Arc::new(Params { manifest, graph: graph.to_string(), values, server: Mutex::new(None) })
    }

    fn status(&self, s: Status) {
        if let Some(h) = self.server.lock().ok().as_ref().and_then(|h| h.as_ref()) {
            h.publish_status(s);
        }
    }

    /// One parameter set: the swap it asks for, and the value it then has.
    fn set_one(&self, p: &Parameter) -> Parameter {
        let was = self.values.lock().ok().and_then(|v| v.get(&p.name).cloned());
        let keep = || Parameter { name: p.name.clone(), r#type: None, value: was.clone() };
        let Some(value) = &p.value else {
            self.status(Status::error(format!("{}: a manifest value cannot be unset", p.name)));
            return keep();
        };
        let request = owner(&self.manifest, &p.name)
            .and_then(|(c, key)| Ok((c, format!("{key}={}", to_toml(value, was.as_ref())?))));
        let (component, set) = match request {
            Ok(r) => r,
            Err(e) => {
                self.status(Status::error(e));
                return keep();
            }
        };
        match cabwipe_launcher::registry::request(&self.graph, &component, "", std::slice::from_ref(&set), 5.0) {
            Ok(r) if r.ok == 1 => {
                if let Ok(mut v) = self.values.lock() {
                    v.insert(p.name.clone(), value.clone());
                }
                self.status(Status::info(format!(
                    "{component}: --set {set}: generation {} replaced {} in {:.0} ms; {} control cycles without a fresh sample",
                    r.new_generation,
                    r.old_generation,
                    r.duration_us as f64 / 1e3,
                    r.gap_cycles
                )));
                Parameter { name: p.name.clone(), r#type: None, value: Some(value.clone()) }
            }
            Ok(r) => {
                self.status(Status::error(format!(
                    "{component}: --set {set}: swap failed: {}",
                    cabwipe_interfaces::field_text(&r.message)
                )));
                keep()
            }
            Err(e) => {
                self.status(Status::error(format!("{component}: --set {set}: {e:#}")));
                keep()
            }
        }
    }
}

/// The handler the server calls: answers from the shared [`Params`].
pub struct Handler(pub Arc<Params>);

impl ParameterHandler for Handler {
    fn get(&self, _c: AnyClient, names: Vec<String>, _id: Option<String>, responder: GetParametersResponder) {
        let values = self.0.values.lock().map(|v| v.clone()).unwrap_or_default();
        let out = values
            .into_iter()
            .filter(|(k, _)| names.is_empty() || names.contains(k))
            .map(|(name, value)| Parameter { name, r#type: None, value: Some(value) })
            .collect();
        responder.respond(out);
    }

    fn set(&self, _c: AnyClient, params: Vec<Parameter>, _id: Option<String>, responder: SetParametersResponder) {
        // A swap takes up to seconds: answered from a thread of its own, not the server's.
        let me = self.0.clone();
        std::thread::spawn(move || {
            let out: Vec<Parameter> = params.iter().map(|p| me.set_one(p)).collect();
            if let Some(h) = me.server.lock().ok().as_ref().and_then(|h| h.as_ref()) {
                h.publish_parameter_values(out.clone());
            }
            responder.respond(out);
        });
    }
}
