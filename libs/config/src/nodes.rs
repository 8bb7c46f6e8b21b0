//! User nodes (`[[launch.node]]`) and the wiring of a manifest's graph: the built-in topology
//! (`crate::topology`) with the user's nodes inserted and the built-in stages' inputs remapped
//! (`[launch.components.<stage>] inputs = { <input> = "<producer>.<output>" }`). Checked when the
//! manifest is loaded, so `cabwipe validate` and `cabwipe graph` see the same errors as a launch:
//! every input names one existing output of its type, names are unique, no cycle without a delay
//! (the plant and the actuator bridge: the robot's clock), and every built-in stage's input still
//! descends from the producer it reads by default — the control chain from sensor to actuator is
//! still whole.
//!
//! A user node's output `<output>` of node `<name>` is the service `node/<name>/<output>` of the
//! launch's isolated graph. The node learns its ports from `CABWIPE_NODE` (JSON, [`NodeSpec`]).

use crate::manifest::{find_line, ManifestError, RawManifest, Restart};
use cabwipe_graph::topology::{Component, EDGES};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The message types a user node may publish (`cabwipe_interfaces`, type names `cabwipe/v1/<T>`).
pub use cabwipe_graph::MESSAGE_TYPES;

/// Environment variable carrying a user node's [`NodeSpec`] as JSON.
pub use cabwipe_graph::names::NODE_ENV;

/// One `[[launch.node]]` table as written.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NodeParams {
    /// The node's name: lower-case letters, digits and `_`, unique, not a built-in component's.
    pub name: String,
    /// Program and arguments (relative paths against the manifest's folder).
    #[serde(default)]
    pub command: Option<Vec<String>>,
    /// A Python script run by `python3` (relative to the manifest), with cabwipe's Python SDK
    /// on its `PYTHONPATH`.
    #[serde(default)]
    pub python: Option<String>,
    /// The interpreter that runs `python` (a virtual environment's `.venv/bin/python`, relative
    /// to the manifest, or a program on PATH); default `python3` on the launcher's PATH.
    #[serde(default)]
    pub interpreter: Option<String>,
    /// Input name → `<producer>.<output>` (`sensor.wrench`, `notch.wrench`).
    #[serde(default)]
    pub inputs: BTreeMap<String, String>,
    /// Output name → message type (`RawWrench`).
    #[serde(default)]
    pub outputs: BTreeMap<String, String>,
    /// Free parameters handed to the node (`NodeSpec::params`).
    #[serde(default)]
    #[schemars(with = "serde_json::Map<String, serde_json::Value>")]
    pub params: toml::Table,
    #[serde(default)]
    pub restart: Option<Restart>,
    /// Restarts allowed before the node has failed for good (default `[launch] max_restarts`).
    #[serde(default)]
    pub max_restarts: Option<u32>,
    /// First restart delay (ms), doubled at each restart (default `[launch] backoff_ms`).
    #[serde(default)]
    pub backoff_ms: Option<u64>,
}

pub use cabwipe_interfaces::node::{NodePort, NodeSpec};

/// A checked user node.
#[derive(Debug, Clone, PartialEq)]
pub struct UserNode {
    pub spec: NodeSpec,
    /// Program and arguments, the program's path resolved.
    pub command: Vec<String>,
    /// A Python node (its SDK is put on `PYTHONPATH`).
    pub python: bool,
    pub restart: Option<Restart>,
    pub max_restarts: Option<u32>,
    pub backoff_ms: Option<u64>,
}

impl UserNode {
    pub fn name(&self) -> &str {
        &self.spec.name
    }
}

/// `s` as a `&'static str`, for the launcher's tables keyed by service or component (the names of
/// one manifest's user nodes and their services: a few, kept for the process's life).
pub fn intern(s: &str) -> &'static str {
    static NAMES: std::sync::Mutex<Vec<&'static str>> = std::sync::Mutex::new(Vec::new());
    let mut names = NAMES.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(n) = names.iter().find(|n| **n == s) {
        return n;
    }
    let n: &'static str = Box::leak(s.to_string().into_boxed_str());
    names.push(n);
    n
}

/// The service of a user node's output.
pub fn user_service(node: &str, output: &str) -> String {
    format!("node/{node}/{output}")
}

/// Names that a user node may not take: the built-in components and the launcher's own.
fn reserved(name: &str) -> bool {
    Component::from_name(name).is_some() || ["recorder", "launcher"].contains(&name) || name.starts_with("observer")
}

fn identifier(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 31
        && s.starts_with(|c: char| c.is_ascii_lowercase())
        && s.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

/// Line of `key` in the `index`-th `[[launch.node]]` table (or of its header).
fn node_line(text: &str, index: usize, key: &str) -> Option<usize> {
    let mut seen = 0usize;
    let mut header = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            if header.is_some() {
                break;
            }
            if line.replace(' ', "") == "[[launch.node]]" {
                if seen == index {
                    header = Some(i + 1);
                }
                seen += 1;
            }
            continue;
        }
        if header.is_some() && !key.is_empty() {
            if let Some(rest) = line.strip_prefix(key) {
                if rest.trim_start().starts_with('=') {
                    return Some(i + 1);
                }
            }
        }
    }
    header
}

/// A program named in a manifest, found: a path (relative to the manifest's folder) that is an
/// executable file, or a name on PATH.
pub fn resolve_program(dir: &Path, program: &str) -> Result<PathBuf, String> {
    if program.contains('/') {
        let exe = dir.join(program);
        if !exe.is_file() {
            return Err(format!("{} is not a file", exe.display()));
        }
        if !crate::plan::executable(&exe) {
            return Err(format!("{} is not executable (chmod +x it)", exe.display()));
        }
        return Ok(exe);
    }
    match crate::plan::on_path(program) {
        None => Err(format!("`{program}` is not a program on PATH")),
        Some(e) if !crate::plan::executable(&e) => Err(format!("{} is not executable (chmod +x it)", e.display())),
        Some(e) => Ok(e),
    }
}

/// Who produces what: `<producer>.<output>` → (service, type).
struct Outputs<'a> {
    users: &'a [UserNode],
}

impl Outputs<'_> {
    fn find(&self, reference: &str) -> Result<(String, String, String), String> {
        let Some((producer, port)) = reference.split_once('.') else {
            return Err(format!("`{reference}`: expected `<producer>.<output>` (e.g. `sensor.wrench`)"));
        };
        if let Some(c) = Component::from_name(producer) {
            return match c.output_port(port) {
                Some(e) => Ok((producer.to_string(), e.service.to_string(), e.ty.to_string())),
                None => {
                    let have: Vec<&str> = EDGES.iter().filter(|e| e.producer == c).map(|e| e.port).collect();
                    Err(format!("`{producer}` has no output `{port}` (its outputs: {})", have.join(", ")))
                }
            };
        }
        let Some(u) = self.users.iter().find(|u| u.name() == producer) else {
            return Err(format!("`{producer}` is neither a built-in component nor a node of this manifest"));
        };
        match u.spec.outputs.iter().find(|o| o.name == port) {
            Some(o) => Ok((producer.to_string(), o.service.clone(), o.ty.clone())),
            None => {
                let have: Vec<&str> = u.spec.outputs.iter().map(|o| o.name.as_str()).collect();
                Err(format!("node `{producer}` has no output `{port}` (its outputs: {})", have.join(", ")))
            }
        }
    }
}

/// Each node as declared: its name, its program found, its outputs typed (inputs not yet wired).
fn declared(path: &Path, text: &str, raw: &RawManifest) -> Result<Vec<UserNode>, ManifestError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let err = |i: usize, key: &str, reason: String| node_error(path, text, i, key, reason);
    let mut users: Vec<UserNode> = Vec::new();
    for (i, n) in raw.launch.node.iter().enumerate() {
        if !identifier(&n.name) {
            return Err(err(i, "name", format!("`{}`: lower-case letters, digits and `_`, at most 31", n.name)));
        }
        if reserved(&n.name) {
            return Err(err(i, "name", format!("`{}` is the name of a built-in component", n.name)));
        }
        if users.iter().any(|u| u.name() == n.name) {
            return Err(err(i, "name", format!("a second node named `{}`", n.name)));
        }
        if n.interpreter.is_some() && n.python.is_none() {
            return Err(err(i, "interpreter", "runs a `python` script: give `python`, or drop `interpreter`".into()));
        }
        let (command, python) = match (&n.command, &n.python) {
            (Some(_), Some(_)) | (None, None) => {
                return Err(err(i, "", format!("node `{}`: give exactly one of `command` and `python`", n.name)))
            }
            (Some(c), None) => {
                let Some(program) = c.first() else { return Err(err(i, "command", "is empty".into())) };
                let exe = resolve_program(dir, program).map_err(|why| err(i, "command", why))?;
                (std::iter::once(exe.display().to_string()).chain(c[1..].iter().cloned()).collect(), false)
            }
            (None, Some(script)) => {
                let file = dir.join(script);
                if !file.is_file() {
                    return Err(err(i, "python", format!("{} is not a file", file.display())));
                }
                let (key, program) = match &n.interpreter {
                    Some(p) => ("interpreter", p.as_str()),
                    None => ("python", "python3"),
                };
                let py = resolve_program(dir, program).map_err(|why| err(i, key, why))?;
                (vec![py.display().to_string(), file.display().to_string()], true)
            }
        };
        if n.outputs.is_empty() && n.inputs.is_empty() {
            return Err(err(i, "", format!("node `{}` has neither inputs nor outputs", n.name)));
        }
        let mut outputs = Vec::new();
        for (o, ty) in &n.outputs {
            if !identifier(o) {
                return Err(err(i, "outputs", format!("output `{o}`: lower-case letters, digits and `_`")));
            }
            if !MESSAGE_TYPES.contains(&ty.as_str()) {
                return Err(err(
                    i,
                    "outputs",
                    format!("output `{o}`: unknown type `{ty}` (types: {})", MESSAGE_TYPES.join(", ")),
                ));
            }
            outputs.push(NodePort { name: o.clone(), service: user_service(&n.name, o), ty: ty.clone() });
        }
        let params = serde_json::to_value(&n.params).map_err(|e| err(i, "params", e.to_string()))?;
        users.push(UserNode {
            spec: NodeSpec {
                name: n.name.clone(),
                rate_hz: raw.run.rate_hz,
                inputs: Vec::new(),
                outputs,
                params,
                qos: BTreeMap::new(),
            },
            command,
            python,
            restart: n.restart,
            max_restarts: n.max_restarts,
            backoff_ms: n.backoff_ms,
        });
    }
    Ok(users)
}

/// A node table's error: file, line, `launch.node[i].key`.
fn node_error(path: &Path, text: &str, i: usize, key: &str, reason: String) -> ManifestError {
    ManifestError {
        file: path.to_path_buf(),
        line: node_line(text, i, key),
        field: Some(if key.is_empty() { format!("launch.node[{i}]") } else { format!("launch.node[{i}].{key}") }),
        reason,
    }
}

/// The checked user nodes of a manifest; errors name the file, the line and the field.
pub fn check(path: &Path, text: &str, raw: &RawManifest) -> Result<Vec<UserNode>, ManifestError> {
    let nodes = &raw.launch.node;
    let err = |i: usize, key: &str, reason: String| node_error(path, text, i, key, reason);
    // An input may name a later node's output: first every node as declared, then the inputs.
    let mut users = declared(path, text, raw)?;
    // Every input names one output; the input takes its type.
    for (i, n) in nodes.iter().enumerate() {
        let mut inputs = Vec::new();
        for (name, reference) in &n.inputs {
            if !identifier(name) {
                return Err(err(i, "inputs", format!("input `{name}`: lower-case letters, digits and `_`")));
            }
            let (producer, service, ty) = Outputs { users: &users }
                .find(reference)
                .map_err(|why| err(i, "inputs", format!("input `{name}`: {why}")))?;
            if producer == n.name {
                return Err(err(i, "inputs", format!("input `{name}` reads the node's own output: a cycle")));
            }
            inputs.push(NodePort { name: name.clone(), service, ty });
        }
        users[i].spec.inputs = inputs;
    }
    check_remaps(path, text, raw, &users)?;
    let chain = Wiring::new(raw, &users);
    if let Some(cycle) = chain.cycle() {
        return Err(ManifestError {
            file: path.to_path_buf(),
            line: node_line(text, 0, "inputs"),
            field: Some("launch.node".into()),
            reason: format!("the nodes form a cycle without a delay: {}", cycle.join(" → ")),
        });
    }
    for s in Component::ALL {
        for e in EDGES.iter().filter(|e| e.consumers.contains(&s)) {
            let producer = chain.producer_of(s, e.port);
            if !chain.descends(&producer, e.producer.name()) {
                return Err(ManifestError {
                    file: path.to_path_buf(),
                    line: find_line(text, &format!("launch.components.{}", s.name()), "inputs"),
                    field: Some(format!("launch.components.{}.inputs.{}", s.name(), e.port)),
                    reason: format!(
                        "`{}`'s input `{}` no longer descends from `{}.{}`: the control chain is broken",
                        s.name(),
                        e.port,
                        e.producer.name(),
                        e.port
                    ),
                });
            }
        }
    }
    Ok(users)
}

/// `[launch.components.<stage>] inputs`: each key one of the stage's inputs, each value an output
/// of the input's type.
fn check_remaps(path: &Path, text: &str, raw: &RawManifest, users: &[UserNode]) -> Result<(), ManifestError> {
    for (stage_name, p) in &raw.launch.components {
        let section = format!("launch.components.{stage_name}");
        let at = |reason: String| ManifestError {
            file: path.to_path_buf(),
            line: find_line(text, &section, "inputs"),
            field: Some(format!("{section}.inputs")),
            reason,
        };
        let Some(stage) = Component::from_name(stage_name) else { continue };
        for (input, reference) in &p.inputs {
            let Some(e) = stage.input_port(input) else {
                let have: Vec<&str> = EDGES.iter().filter(|e| e.consumers.contains(&stage)).map(|e| e.port).collect();
                return Err(at(format!("`{stage_name}` has no input `{input}` (its inputs: {})", have.join(", "))));
            };
            let (_, _, ty) = Outputs { users }.find(reference).map_err(|why| at(format!("input `{input}`: {why}")))?;
            if ty != e.ty {
                return Err(at(format!("input `{input}` of `{stage_name}` takes {} but `{reference}` is {ty}", e.ty)));
            }
        }
    }
    Ok(())
}

/// The graph as wired by a manifest: who feeds whom.
pub struct Wiring<'a> {
    raw: &'a RawManifest,
    users: &'a [UserNode],
}

impl<'a> Wiring<'a> {
    pub fn new(raw: &'a RawManifest, users: &'a [UserNode]) -> Self {
        Wiring { raw, users }
    }

    /// The node that feeds `stage`'s input `port` (its remap, else the built-in producer).
    fn producer_of(&self, stage: Component, port: &str) -> String {
        match self.raw.launch.components.get(stage.name()).and_then(|p| p.inputs.get(port)) {
            Some(r) => r.split_once('.').map(|(p, _)| p.to_string()).unwrap_or_default(),
            None => stage.input_port(port).map(|e| e.producer.name().to_string()).unwrap_or_default(),
        }
    }

    /// The nodes `name` reads from.
    fn feeders(&self, name: &str) -> Vec<String> {
        if let Some(s) = Component::from_name(name) {
            return EDGES.iter().filter(|e| e.consumers.contains(&s)).map(|e| self.producer_of(s, e.port)).collect();
        }
        self.users
            .iter()
            .find(|u| u.name() == name)
            .map(|u| u.spec.inputs.iter().filter_map(|i| self.producer_of_service(&i.service)).collect())
            .unwrap_or_default()
    }

    fn producer_of_service(&self, service: &str) -> Option<String> {
        if let Some(e) = cabwipe_graph::topology::edge(service) {
            return Some(e.producer.name().to_string());
        }
        self.users.iter().find(|u| u.spec.outputs.iter().any(|o| o.service == service)).map(|u| u.name().to_string())
    }

    /// Whether `node` is `ancestor` or reads from it, through user nodes only.
    fn descends(&self, node: &str, ancestor: &str) -> bool {
        let mut todo = vec![node.to_string()];
        let mut seen = Vec::new();
        while let Some(n) = todo.pop() {
            if n == ancestor {
                return true;
            }
            if Component::from_name(&n).is_some() || seen.contains(&n) {
                continue;
            }
            seen.push(n.clone());
            todo.extend(self.feeders(&n));
        }
        false
    }

    /// A cycle of nodes none of which is a delay (the plant, the actuator bridge), if any.
    fn cycle(&self) -> Option<Vec<String>> {
        let delay = |n: &str| n == Component::Sim.name() || n == Component::ActuatorBridge.name();
        let all: Vec<String> = Component::ALL
            .iter()
            .map(|c| c.name().to_string())
            .chain(self.users.iter().map(|u| u.name().to_string()))
            .collect();
        // Depth-first search over "reads from", delays cut.
        fn visit(
            w: &Wiring,
            n: &str,
            path: &mut Vec<String>,
            done: &mut Vec<String>,
            delay: &dyn Fn(&str) -> bool,
        ) -> Option<Vec<String>> {
            if let Some(at) = path.iter().position(|p| p == n) {
                let mut c: Vec<String> = path[at..].to_vec();
                c.push(n.to_string());
                c.reverse();
                return Some(c);
            }
            if done.iter().any(|d| d == n) || delay(n) {
                return None;
            }
            path.push(n.to_string());
            for f in w.feeders(n) {
                if let Some(c) = visit(w, &f, path, done, delay) {
                    return Some(c);
                }
            }
            path.pop();
            done.push(n.to_string());
            None
        }
        let mut done = Vec::new();
        all.iter().find_map(|n| visit(self, n, &mut Vec::new(), &mut done, &delay))
    }
}

/// (service, message type) pairs.
pub type Services = Vec<(String, String)>;

/// (service, type) of the inputs and of the outputs of a planned process, as wired.
pub fn ports(m: &crate::manifest::Manifest, p: &crate::plan::Planned) -> (Services, Services) {
    let pairs = |v: Vec<Port>| v.into_iter().map(|p| (p.service, p.ty)).collect();
    let (ins, outs) = named_ports(m, p);
    (pairs(ins), pairs(outs))
}

/// A planned process's port as wired: its name (an output is wired from as `<producer>.<name>`,
/// a stage's input remapped by `[launch.components.<stage>] inputs = { <name> = … }`), the service
/// it reads or writes, and the message type.
#[derive(Debug, Clone, PartialEq)]
pub struct Port {
    pub name: String,
    pub service: String,
    pub ty: String,
}

/// The inputs and the outputs of a planned process, named, as wired.
pub fn named_ports(m: &crate::manifest::Manifest, p: &crate::plan::Planned) -> (Vec<Port>, Vec<Port>) {
    let port = |name: &str, service: String, ty: &str| Port { name: name.to_string(), service, ty: ty.to_string() };
    let node = |v: &[NodePort]| v.iter().map(|p| port(&p.name, p.service.clone(), &p.ty)).collect();
    let edges = EDGES.iter();
    match (p.stage(), p.user()) {
        (Some(s), _) => (
            edges
                .clone()
                .filter(|e| e.consumers.contains(&s))
                .map(|e| port(e.port, m.input_service(s, e.service), e.ty))
                .collect(),
            edges.filter(|e| e.producer == s).map(|e| port(e.port, e.service.to_string(), e.ty)).collect(),
        ),
        (None, Some(u)) => (node(&u.spec.inputs), node(&u.spec.outputs)),
        (None, None) => (Vec::new(), Vec::new()),
    }
}

/// The service a built-in stage reads for its input on `service` (the topology's), after the
/// manifest's remap.
pub fn input_service(raw: &RawManifest, users: &[UserNode], stage: Component, service: &str) -> String {
    let remapped = cabwipe_graph::topology::edge(service)
        .filter(|e| e.consumers.contains(&stage))
        .and_then(|e| raw.launch.components.get(stage.name()).and_then(|p| p.inputs.get(e.port)));
    match remapped.and_then(|r| Outputs { users }.find(r).ok()) {
        Some((_, s, _)) => s,
        None => service.to_string(),
    }
}

/// `params.KEY=VALUE` overrides of a user node's parameters (a swap's `--set`); VALUE is TOML.
pub fn set_params(u: &mut UserNode, sets: &[String]) -> Result<(), String> {
    for kv in sets {
        let Some((k, v)) = kv.split_once('=') else { return Err(format!("--set `{kv}`: expected KEY=VALUE")) };
        let Some(key) = k.trim().strip_prefix("params.") else {
            return Err(format!("--set `{kv}`: a user node takes `params.<key>=<value>` only"));
        };
        let value =
            crate::sets::toml_value(v).ok_or_else(|| format!("--set `{kv}`: `{}` is not a TOML value", v.trim()))?;
        let json = serde_json::to_value(value).map_err(|e| format!("--set `{kv}`: {e}"))?;
        match &mut u.spec.params {
            serde_json::Value::Object(m) => {
                m.insert(key.to_string(), json);
            }
            other => *other = serde_json::json!({ key: json }),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(params: serde_json::Value) -> UserNode {
        UserNode {
            spec: NodeSpec {
                name: "n".into(),
                rate_hz: 100.0,
                inputs: Vec::new(),
                outputs: Vec::new(),
                params,
                qos: BTreeMap::new(),
            },
            command: vec!["x".into()],
            python: false,
            restart: None,
            max_restarts: None,
            backoff_ms: None,
        }
    }

    #[test]
    fn swap_sets_change_only_params_with_toml_values() {
        let mut u = node(serde_json::json!({ "cutoff_hz": 30.0, "axes": "xyz" }));
        set_params(&mut u, &["params.cutoff_hz=10".into(), "params.on = true".into()]).unwrap();
        assert_eq!(u.spec.params, serde_json::json!({ "cutoff_hz": 10, "axes": "xyz", "on": true }));
        assert!(set_params(&mut u, &["admittance.kz=-0.01".into()]).unwrap_err().contains("params.<key>"));
        assert!(set_params(&mut u, &["params.x=not toml".into()]).unwrap_err().contains("not a TOML value"));
        assert!(set_params(&mut u, &["params.x".into()]).unwrap_err().contains("KEY=VALUE"));
    }

    #[test]
    fn node_lines_are_found_per_table() {
        let text = "[run]\nx = 1\n[[launch.node]]\nname = \"a\"\ninputs = {}\n[[launch.node]]\nname = \"b\"\n\ninputs = {}\n[sim]\n";
        assert_eq!(node_line(text, 0, "inputs"), Some(5));
        assert_eq!(node_line(text, 1, "inputs"), Some(9));
        assert_eq!(node_line(text, 1, "outputs"), Some(6), "a key not written: the table's header");
        assert_eq!(node_line(text, 2, "name"), None);
    }

    #[test]
    fn names_are_identifiers_and_not_built_ins() {
        assert!(identifier("notch_2") && !identifier("Notch") && !identifier("2x") && !identifier(""));
        assert!(reserved("sensor") && reserved("recorder") && reserved("observer3") && !reserved("notch"));
    }
}
