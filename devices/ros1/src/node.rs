//! A ROS 1 node: registered with the master (the ROS wiki's "ROS/Master_API"), serving the slave
//! API (`requestTopic`, `publisherUpdate`, `getPid`, `shutdown`, … — "ROS/Slave_API") on its own
//! port, with publishers and subscribers over TCPROS. Blocking I/O on threads of its own; every
//! socket is bound to the node's own address (`ROS_IP`, else the local address that reaches the
//! master), never to every interface.

use crate::msgs::{info, Message};
use crate::publisher::{PubShared, Publisher};
use crate::subscriber::{SubShared, Subscriber};
use crate::xmlrpc::{self, RpcError, Value};
use std::collections::HashMap;
use std::net::{IpAddr, TcpListener, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("the ROS master at {uri} does not answer ({why}): is `roscore` running there, and ROS_MASTER_URI right?")]
    Master { uri: String, why: String },
    #[error("the ROS master at {uri} refused {method}: {why}")]
    Refused { uri: String, method: String, why: String },
    #[error("{0}")]
    Setup(String),
}

pub(crate) struct Inner {
    pub name: String,
    pub master: String,
    pub host: IpAddr,
    pub uri: String,
    pub timeout: Duration,
    pub pubs: Mutex<HashMap<String, Arc<PubShared>>>,
    pub subs: Mutex<HashMap<String, Arc<SubShared>>>,
    pub shutdown: AtomicBool,
    /// The slave API's `shutdown` was called (the master does when another node registers
    /// under this name).
    pub told_to_stop: Mutex<Option<String>>,
}

/// A node; cloning shares it.
#[derive(Clone)]
pub struct Node {
    pub(crate) inner: Arc<Inner>,
}

/// The address this host is reached at by the master's peers: `ROS_IP` (or `ROS_HOSTNAME`
/// resolved), else the local address of a route to the master.
fn own_address(master: &str) -> Result<IpAddr, String> {
    if let Ok(ip) = std::env::var("ROS_IP") {
        return ip.parse().map_err(|_| format!("ROS_IP `{ip}` is not an IP address"));
    }
    if let Ok(h) = std::env::var("ROS_HOSTNAME") {
        return std::net::ToSocketAddrs::to_socket_addrs(&(h.as_str(), 0))
            .ok()
            .and_then(|mut a| a.next())
            .map(|a| a.ip())
            .ok_or_else(|| format!("ROS_HOSTNAME `{h}` does not resolve"));
    }
    let hp = xmlrpc::host_port(master)?;
    let target = std::net::ToSocketAddrs::to_socket_addrs(&hp.as_str())
        .map_err(|e| format!("the master's host in `{master}`: {e}"))?
        .next()
        .ok_or_else(|| format!("the master's host in `{master}` does not resolve"))?;
    let probe = UdpSocket::bind((if target.is_ipv4() { "0.0.0.0" } else { "::" }, 0)).map_err(|e| e.to_string())?;
    probe.connect(target).map_err(|e| format!("no route to the master at {target}: {e}"))?;
    Ok(probe.local_addr().map_err(|e| e.to_string())?.ip())
}

/// `[code, statusMessage, value]` → the value, if code is 1.
pub(crate) fn ros_result(uri: &str, method: &str, v: Result<Value, RpcError>) -> Result<Value, NodeError> {
    let v = v.map_err(|e| NodeError::Master { uri: uri.into(), why: e.to_string() })?;
    match v.as_array() {
        Some([Value::Int(1), _, value]) => Ok(value.clone()),
        Some([Value::Int(_), Value::Str(why), _]) => {
            Err(NodeError::Refused { uri: uri.into(), method: method.into(), why: why.clone() })
        }
        _ => Err(NodeError::Refused { uri: uri.into(), method: method.into(), why: format!("answered {v:?}") }),
    }
}

impl Node {
    /// Registers nothing yet: opens the slave API and checks that the master answers.
    pub fn new(master_uri: &str, name: &str, timeout: Duration) -> Result<Node, NodeError> {
        let master = master_uri.trim_end_matches('/').to_string() + "/";
        let host = own_address(&master).map_err(|why| NodeError::Master { uri: master.clone(), why })?;
        let l =
            TcpListener::bind((host, 0)).map_err(|e| NodeError::Setup(format!("cannot open a port on {host}: {e}")))?;
        let port = l.local_addr().map_err(|e| NodeError::Setup(e.to_string()))?.port();
        let hostname = if host.is_ipv6() { format!("[{host}]") } else { host.to_string() };
        let name = if name.starts_with('/') { name.to_string() } else { format!("/{name}") };
        let inner = Arc::new(Inner {
            name,
            master,
            host,
            uri: format!("http://{hostname}:{port}/"),
            timeout,
            pubs: Mutex::default(),
            subs: Mutex::default(),
            shutdown: AtomicBool::new(false),
            told_to_stop: Mutex::default(),
        });
        let node = Node { inner };
        let weak = Arc::downgrade(&node.inner);
        xmlrpc::serve(
            l,
            Arc::new(move |m: &str, p: &[Value]| match weak.upgrade() {
                Some(i) => slave_api(&i, m, p),
                None => Value::Array(vec![Value::Int(0), "the node has ended".into(), Value::Int(0)]),
            }),
        );
        node.master_uri_check()?;
        Ok(node)
    }

    pub fn name(&self) -> &str {
        &self.inner.name
    }
    pub fn master(&self) -> &str {
        &self.inner.master
    }

    /// Why the master (or a node) told this node to stop, if it did: another node registered
    /// under the same name.
    pub fn told_to_stop(&self) -> Option<String> {
        self.inner.told_to_stop.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// A master API call (`caller_id` first).
    pub fn master_call(&self, method: &str, params: &[Value]) -> Result<Value, NodeError> {
        let mut p = vec![Value::Str(self.inner.name.clone())];
        p.extend_from_slice(params);
        let m = &self.inner.master;
        ros_result(m, method, xmlrpc::call(m, method, &p, self.inner.timeout))
    }

    /// `getUri`: the master answers.
    pub fn master_uri_check(&self) -> Result<(), NodeError> {
        self.master_call("getUri", &[]).map(|_| ())
    }

    /// Advertises `topic`; `latch` resends the last message to each new subscriber.
    pub fn advertise<M: Message>(&self, topic: &str, latch: bool) -> Result<Publisher<M>, NodeError> {
        let ti = info::<M>();
        let shared = PubShared::open(&self.inner, topic, M::TYPE, ti, latch)?;
        self.inner.pubs.lock().unwrap_or_else(|e| e.into_inner()).insert(topic.to_string(), shared.clone());
        self.master_call("registerPublisher", &[topic.into(), M::TYPE.into(), self.inner.uri.as_str().into()])?;
        Ok(Publisher::new(self.clone(), shared))
    }

    /// Subscribes to `topic`, connecting to each of its publishers as the master names them.
    pub fn subscribe<M: Message>(&self, topic: &str, queue: usize) -> Result<Subscriber<M>, NodeError> {
        let shared = SubShared::new(topic, M::TYPE, info::<M>(), queue.max(1));
        self.inner.subs.lock().unwrap_or_else(|e| e.into_inner()).insert(topic.to_string(), shared.clone());
        let v =
            self.master_call("registerSubscriber", &[topic.into(), M::TYPE.into(), self.inner.uri.as_str().into()])?;
        let uris: Vec<String> =
            v.as_array().unwrap_or(&[]).iter().filter_map(|u| u.as_str().map(String::from)).collect();
        shared.update(&self.inner, &uris);
        Ok(Subscriber::new(self.clone(), shared))
    }

    /// Unregisters everything (on the way out; each call bounded by the timeout).
    pub fn shutdown(&self) {
        if self.inner.shutdown.swap(true, Ordering::SeqCst) {
            return;
        }
        let pubs: Vec<String> = self.inner.pubs.lock().unwrap_or_else(|e| e.into_inner()).keys().cloned().collect();
        for t in pubs {
            let _ = self.master_call("unregisterPublisher", &[t.as_str().into(), self.inner.uri.as_str().into()]);
        }
        let subs: Vec<String> = self.inner.subs.lock().unwrap_or_else(|e| e.into_inner()).keys().cloned().collect();
        for t in subs {
            let _ = self.master_call("unregisterSubscriber", &[t.as_str().into(), self.inner.uri.as_str().into()]);
        }
    }
}

fn ok(v: Value) -> Value {
    Value::Array(vec![Value::Int(1), "".into(), v])
}

/// The slave API, as the master and other nodes call it.
fn slave_api(i: &Arc<Inner>, method: &str, p: &[Value]) -> Value {
    let topic = p.get(1).and_then(Value::as_str).unwrap_or("");
    match method {
        "requestTopic" => {
            let pubs = i.pubs.lock().unwrap_or_else(|e| e.into_inner());
            let tcpros = p
                .get(2)
                .and_then(Value::as_array)
                .is_some_and(|ps| ps.iter().any(|x| x.as_array().and_then(|a| a.first()?.as_str()) == Some("TCPROS")));
            match pubs.get(topic) {
                Some(s) if tcpros => {
                    ok(Value::Array(vec!["TCPROS".into(), Value::Str(i.host.to_string()), Value::Int(s.port as i32)]))
                }
                Some(_) => Value::Array(vec![Value::Int(0), "only TCPROS is supported".into(), Value::Array(vec![])]),
                None => Value::Array(vec![
                    Value::Int(-1),
                    Value::Str(format!("{} does not publish {topic}", i.name)),
                    Value::Array(vec![]),
                ]),
            }
        }
        "publisherUpdate" => {
            let uris: Vec<String> = p
                .get(2)
                .and_then(Value::as_array)
                .unwrap_or(&[])
                .iter()
                .filter_map(|u| u.as_str().map(String::from))
                .collect();
            let sub = i.subs.lock().unwrap_or_else(|e| e.into_inner()).get(topic).cloned();
            if let Some(s) = sub {
                s.update(i, &uris);
            }
            ok(Value::Int(0))
        }
        "getPid" => ok(Value::Int(std::process::id() as i32)),
        "getMasterUri" => ok(Value::Str(i.master.clone())),
        "getBusStats" | "getBusInfo" => ok(Value::Array(vec![])),
        "getSubscriptions" | "getPublications" => {
            let list: Vec<Value> = if method == "getPublications" {
                let m = i.pubs.lock().unwrap_or_else(|e| e.into_inner());
                m.iter().map(|(t, s)| Value::Array(vec![t.as_str().into(), s.ty.into()])).collect()
            } else {
                let m = i.subs.lock().unwrap_or_else(|e| e.into_inner());
                m.iter().map(|(t, s)| Value::Array(vec![t.as_str().into(), s.ty.into()])).collect()
            };
            ok(Value::Array(list))
        }
        "paramUpdate" => ok(Value::Int(0)),
        "shutdown" => {
            let why = p.get(1).and_then(Value::as_str).unwrap_or("").to_string();
            *i.told_to_stop.lock().unwrap_or_else(|e| e.into_inner()) = Some(why);
            ok(Value::Int(0))
        }
        other => Value::Array(vec![Value::Int(-1), Value::Str(format!("unknown method {other}")), Value::Int(0)]),
    }
}
