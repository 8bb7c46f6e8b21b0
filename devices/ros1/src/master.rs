//! A small ROS 1 master (the ROS wiki's "ROS/Master_API"), for a simulation with no ROS install:
//! the emulated Baxter's plant starts one on a free loopback port when the manifest names none.
//! Registration and lookup (`register`/`unregister` Publisher and Subscriber, `getSystemState`,
//! `getTopicTypes`, `getPublishedTopics`, `lookupNode`, `getUri`, `getPid`), `publisherUpdate`
//! to subscribers when a topic's publishers change, and a flat parameter server (`setParam`,
//! `getParam`, `hasParam`, `deleteParam`, `getParamNames`; no namespace dictionaries, no
//! `subscribeParam` callbacks). Services are not registered. The tests run against Debian's
//! `rosmaster` instead, which is the real one.

use crate::xmlrpc::{self, Value};
use std::collections::{BTreeMap, HashMap};
use std::net::{SocketAddr, TcpListener};
use std::sync::{Arc, Mutex};
use std::time::Duration;

#[derive(Default)]
struct Registry {
    /// topic → [(caller_id, caller_api)].
    pubs: BTreeMap<String, Vec<(String, String)>>,
    subs: BTreeMap<String, Vec<(String, String)>>,
    types: HashMap<String, String>,
    nodes: HashMap<String, String>,
    params: BTreeMap<String, Value>,
}

pub struct Master {
    pub uri: String,
    pub address: SocketAddr,
}

fn ok(v: Value) -> Value {
    Value::Array(vec![Value::Int(1), "".into(), v])
}
fn fail(why: String) -> Value {
    Value::Array(vec![Value::Int(-1), Value::Str(why), Value::Int(0)])
}

fn apis(list: Option<&Vec<(String, String)>>) -> Value {
    Value::Array(list.map(|l| l.iter().map(|(_, a)| Value::Str(a.clone())).collect()).unwrap_or_default())
}

impl Master {
    /// Listens on `at` (e.g. `127.0.0.1:0`) until the process ends.
    pub fn start(at: &str) -> std::io::Result<Master> {
        let l = TcpListener::bind(at)?;
        let address = l.local_addr()?;
        let uri = format!("http://{address}/");
        let reg = Arc::new(Mutex::new(Registry::default()));
        let me = uri.clone();
        xmlrpc::serve(l, Arc::new(move |m: &str, p: &[Value]| handle(&reg, &me, m, p)));
        Ok(Master { uri, address })
    }
}

/// Tells each subscriber of `topic` its publishers now (on a thread: a slow node must not hold
/// the master).
fn notify(subs: Vec<String>, topic: String, pubs: Value) {
    std::thread::spawn(move || {
        for s in subs {
            let p = [Value::Str("/master".into()), Value::Str(topic.clone()), pubs.clone()];
            let _ = xmlrpc::call(&s, "publisherUpdate", &p, Duration::from_secs(2));
        }
    });
}

fn sub_apis(r: &Registry, topic: &str) -> Vec<String> {
    r.subs.get(topic).map(|l| l.iter().map(|(_, a)| a.clone()).collect()).unwrap_or_default()
}

fn handle(reg: &Mutex<Registry>, me: &str, method: &str, p: &[Value]) -> Value {
    let s = |i: usize| p.get(i).and_then(Value::as_str).unwrap_or("").to_string();
    let mut r = reg.lock().unwrap_or_else(|e| e.into_inner());
    let (caller, topic) = (s(0), s(1));
    match method {
        "registerPublisher" | "registerSubscriber" => {
            let (ty, api) = (s(2), s(3));
            r.nodes.insert(caller.clone(), api.clone());
            let publisher = method == "registerPublisher";
            if publisher || !r.types.contains_key(&topic) {
                r.types.insert(topic.clone(), ty);
            }
            let list = if publisher { &mut r.pubs } else { &mut r.subs }.entry(topic.clone()).or_default();
            list.retain(|(c, _)| *c != caller);
            list.push((caller, api));
            if publisher {
                let pubs = apis(r.pubs.get(&topic));
                let subs = sub_apis(&r, &topic);
                let answer = apis(r.subs.get(&topic));
                notify(subs, topic, pubs);
                ok(answer)
            } else {
                ok(apis(r.pubs.get(&topic)))
            }
        }
        "unregisterPublisher" | "unregisterSubscriber" => {
            let api = s(2);
            let publisher = method == "unregisterPublisher";
            let list = if publisher { &mut r.pubs } else { &mut r.subs }.entry(topic.clone()).or_default();
            let before = list.len();
            list.retain(|(_, a)| *a != api);
            let removed = (before - list.len()) as i32;
            if publisher {
                let pubs = apis(r.pubs.get(&topic));
                let subs = sub_apis(&r, &topic);
                notify(subs, topic, pubs);
            }
            ok(Value::Int(removed))
        }
        "getSystemState" => {
            let side = |m: &BTreeMap<String, Vec<(String, String)>>| {
                Value::Array(
                    m.iter()
                        .filter(|(_, l)| !l.is_empty())
                        .map(|(t, l)| {
                            let names = l.iter().map(|(c, _)| Value::Str(c.clone())).collect();
                            Value::Array(vec![Value::Str(t.clone()), Value::Array(names)])
                        })
                        .collect(),
                )
            };
            ok(Value::Array(vec![side(&r.pubs), side(&r.subs), Value::Array(vec![])]))
        }
        "getTopicTypes" => {
            let mut t: Vec<_> = r.types.iter().collect();
            t.sort();
            ok(Value::Array(
                t.into_iter().map(|(k, v)| Value::Array(vec![Value::Str(k.clone()), Value::Str(v.clone())])).collect(),
            ))
        }
        "getPublishedTopics" => ok(Value::Array(
            r.pubs
                .iter()
                .filter(|(_, l)| !l.is_empty())
                .map(|(t, _)| {
                    let ty = r.types.get(t).cloned().unwrap_or_default();
                    Value::Array(vec![Value::Str(t.clone()), Value::Str(ty)])
                })
                .collect(),
        )),
        "lookupNode" => match r.nodes.get(&topic) {
            Some(api) => ok(Value::Str(api.clone())),
            None => fail(format!("unknown node [{topic}]")),
        },
        "getUri" => ok(Value::Str(me.into())),
        "getPid" => ok(Value::Int(std::process::id() as i32)),
        "setParam" => {
            r.params.insert(topic, p.get(2).cloned().unwrap_or(Value::Int(0)));
            ok(Value::Int(0))
        }
        "getParam" => match r.params.get(&topic) {
            Some(v) => ok(v.clone()),
            None => fail(format!("Parameter [{topic}] is not set")),
        },
        "hasParam" => ok(Value::Bool(r.params.contains_key(&topic))),
        "deleteParam" => match r.params.remove(&topic) {
            Some(_) => ok(Value::Int(0)),
            None => fail(format!("Parameter [{topic}] is not set")),
        },
        "getParamNames" => ok(Value::Array(r.params.keys().map(|k| Value::Str(k.clone())).collect())),
        other => fail(format!("the master does not implement {other}")),
    }
}
