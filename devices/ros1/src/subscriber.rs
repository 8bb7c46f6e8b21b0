//! A TCPROS subscriber: for each publisher the master names (at registration, then in
//! `publisherUpdate`), `requestTopic` on its slave API, a TCP connection with `tcp_nodelay=1`, the
//! header exchange (another type or MD5 is refused and remembered), then messages into a bounded
//! queue (the oldest dropped when full, as a ROS subscriber's queue does).

use crate::msgs::{Message, TypeInfo};
use crate::node::{ros_result, Inner, Node};
use crate::tcpros::{check_peer, decode_header, encode_header, read_frame};
use crate::wire::WireError;
use crate::xmlrpc::{self, Value};
use std::collections::{HashSet, VecDeque};
use std::io::{Read, Write};
use std::marker::PhantomData;
use std::net::TcpStream;
use std::os::unix::net::UnixStream;
use std::sync::{Arc, Condvar, Mutex, Weak};
use std::time::{Duration, Instant};

#[derive(Default)]
struct State {
    queue: VecDeque<Vec<u8>>,
    /// Publishers' slave URIs with a live connection (or one being made).
    connected: HashSet<String>,
    errors: Vec<String>,
    /// Connections past the header exchange.
    live: usize,
    received: u64,
    dropped: u64,
}

pub(crate) struct SubShared {
    pub topic: String,
    pub ty: &'static str,
    info: TypeInfo,
    cap: usize,
    state: Mutex<State>,
    cv: Condvar,
    /// Readable while messages are queued (a byte per message, read back as they are taken).
    wake_rx: UnixStream,
    wake_tx: UnixStream,
}

impl SubShared {
    pub fn new(topic: &str, ty: &'static str, info: TypeInfo, cap: usize) -> Arc<SubShared> {
        let (wake_rx, wake_tx) = UnixStream::pair().expect("a socket pair");
        let _ = wake_rx.set_nonblocking(true);
        let _ = wake_tx.set_nonblocking(true);
        Arc::new(SubShared {
            topic: topic.into(),
            ty,
            info,
            cap,
            state: Mutex::default(),
            cv: Condvar::new(),
            wake_rx,
            wake_tx,
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The master's list of publishers now: connects to the new ones.
    pub fn update(self: &Arc<SubShared>, node: &Arc<Inner>, uris: &[String]) {
        for u in uris {
            if !self.lock().connected.insert(u.clone()) {
                continue;
            }
            let (me, node, u) = (Arc::downgrade(self), Arc::downgrade(node), u.clone());
            let _ = std::thread::Builder::new().name("ros1-sub".into()).spawn(move || connect(me, node, u));
        }
    }

    fn push(&self, b: Vec<u8>) {
        let mut s = self.lock();
        if s.queue.len() >= self.cap {
            s.queue.pop_front();
            s.dropped += 1;
        }
        s.queue.push_back(b);
        s.received += 1;
        drop(s);
        self.cv.notify_all();
        // A full pipe is readable already: the byte is not needed.
        let _ = (&self.wake_tx).write(&[1]);
    }
}

/// `requestTopic` on the publisher's slave API, the TCP connection and the header exchange: the
/// stream and the publisher's name.
fn handshake(s: &SubShared, n: &Inner, uri: &str) -> Result<(TcpStream, String), String> {
    let protocols = Value::Array(vec![Value::Array(vec!["TCPROS".into()])]);
    let params = [Value::Str(n.name.clone()), Value::Str(s.topic.clone()), protocols];
    let v = ros_result(uri, "requestTopic", xmlrpc::call(uri, "requestTopic", &params, n.timeout))
        .map_err(|e| e.to_string())?;
    let (host, port) = match v.as_array() {
        Some([Value::Str(p), Value::Str(h), Value::Int(port)]) if p == "TCPROS" => (h.clone(), *port as u16),
        _ => return Err(format!("{uri} offered no TCPROS connection for {}: {v:?}", s.topic)),
    };
    let mut c = TcpStream::connect((host.as_str(), port)).map_err(|e| format!("{host}:{port}: {e}"))?;
    c.set_nodelay(true).map_err(|e| e.to_string())?;
    c.write_all(&encode_header(&[
        ("callerid", &n.name),
        ("topic", &s.topic),
        ("type", s.ty),
        ("md5sum", &s.info.md5sum),
        ("message_definition", &s.info.definition),
        ("tcp_nodelay", "1"),
    ]))
    .map_err(|e| e.to_string())?;
    c.set_read_timeout(Some(n.timeout)).map_err(|e| e.to_string())?;
    let h = decode_header(&read_frame(&mut c).map_err(|e| format!("the header from {host}:{port}: {e}"))?)?;
    let who = h.get("callerid").cloned().unwrap_or_else(|| uri.to_string());
    check_peer(&h, s.ty, &s.info.md5sum).map_err(|why| format!("{who} on {}: {why}", s.topic))?;
    c.set_read_timeout(None).map_err(|e| e.to_string())?;
    Ok((c, who))
}

/// One publisher's connection, until it ends (or the subscriber is dropped): what ended it is
/// kept for [`Subscriber::take_errors`].
fn connect(me: Weak<SubShared>, node: Weak<Inner>, uri: String) {
    let (Some(s), Some(n)) = (me.upgrade(), node.upgrade()) else { return };
    let connected = handshake(&s, &n, &uri);
    drop(n);
    let (s, why) = match connected {
        Err(e) => (s, e),
        Ok((mut c, who)) => {
            s.lock().live += 1;
            // Not held while reading: a dropped subscriber ends the connection.
            drop(s);
            let ended = loop {
                match read_frame(&mut c) {
                    Ok(b) => match me.upgrade() {
                        Some(s) => s.push(b),
                        None => return,
                    },
                    Err(e) => break format!("{who} on the topic: connection ended ({e})"),
                }
            };
            let Some(s) = me.upgrade() else { return };
            s.lock().live -= 1;
            (s, ended)
        }
    };
    let mut st = s.lock();
    st.connected.remove(&uri);
    st.errors.push(why);
    drop(st);
    s.cv.notify_all();
}

/// A subscriber of `M` on one topic.
pub struct Subscriber<M> {
    /// Keeps the node — its slave API, which peers call to connect — alive as long as this subscriber.
    _node: Node,
    shared: Arc<SubShared>,
    _m: PhantomData<fn() -> M>,
}

impl<M: Message> Subscriber<M> {
    pub(crate) fn new(node: Node, shared: Arc<SubShared>) -> Subscriber<M> {
        Subscriber { _node: node, shared, _m: PhantomData }
    }

    /// The oldest queued message, waiting up to `timeout` for one.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Result<M, WireError>> {
        let deadline = Instant::now() + timeout;
        let mut s = self.shared.lock();
        loop {
            if let Some(b) = s.queue.pop_front() {
                return Some(M::decode(&b));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return None;
            }
            s = self.shared.cv.wait_timeout(s, left).unwrap_or_else(|e| e.into_inner()).0;
        }
    }

    /// The first message within `timeout`, or why none came in words: one that does not read,
    /// the publishers' errors (another type or MD5, a lost connection), or silence — then with
    /// `hint`, what the user should check.
    pub fn first(&self, timeout: Duration, hint: &str) -> Result<M, String> {
        let topic = &self.shared.topic;
        match self.recv_timeout(timeout) {
            Some(Ok(m)) => Ok(m),
            Some(Err(e)) => Err(format!("{topic}: {e}")),
            None => match self.take_errors() {
                errors if errors.is_empty() => {
                    Err(format!("nothing on {topic} in {:.1} s: {hint}", timeout.as_secs_f64()))
                }
                errors => Err(format!("{topic}: {}", errors.join("; "))),
            },
        }
    }

    /// Every queued message, oldest first.
    pub fn drain(&self) -> Vec<Result<M, WireError>> {
        let mut sink = [0u8; 256];
        while matches!((&self.shared.wake_rx).read(&mut sink), Ok(n) if n > 0) {}
        let q: Vec<Vec<u8>> = self.shared.lock().queue.drain(..).collect();
        q.iter().map(|b| M::decode(b)).collect()
    }

    /// Readable when messages have arrived since the last [`Subscriber::drain`] (to wait on).
    pub fn wake(&self) -> &UnixStream {
        &self.shared.wake_rx
    }

    /// Publishers connected now (past the header exchange).
    pub fn connected(&self) -> usize {
        self.shared.lock().live
    }

    /// Waits up to `timeout` for a connected publisher; whether there is one.
    pub fn wait_connected(&self, timeout: Duration) -> bool {
        let t0 = Instant::now();
        while self.connected() == 0 {
            if t0.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        true
    }

    /// What went wrong with publishers so far (refused types, lost connections), and clears it.
    pub fn take_errors(&self) -> Vec<String> {
        std::mem::take(&mut self.shared.lock().errors)
    }

    /// Messages received, and dropped from a full queue, so far.
    pub fn counts(&self) -> (u64, u64) {
        let s = self.shared.lock();
        (s.received, s.dropped)
    }

    pub fn topic(&self) -> &str {
        &self.shared.topic
    }
}
