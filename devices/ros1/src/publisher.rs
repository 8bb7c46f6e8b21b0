//! A TCPROS publisher: its own port, a connection per subscriber after the header exchange (a
//! subscriber of another type or MD5 is refused with an `error` field, and remembered, so the
//! caller can name it), `TCP_NODELAY` when the subscriber asks for it, each message written to
//! every connection with a bounded wait (a stalled subscriber is dropped, never the caller stalled).

use crate::msgs::{Message, TypeInfo};
use crate::node::{Inner, Node, NodeError};
use crate::tcpros::{check_peer, decode_header, encode_header, read_frame, write_frame};
use std::io::Write;
use std::marker::PhantomData;
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How long a write to one subscriber may take before it is dropped.
const WRITE_TIMEOUT: Duration = Duration::from_millis(100);

pub(crate) struct PubShared {
    pub topic: String,
    pub ty: &'static str,
    pub info: TypeInfo,
    pub port: u16,
    pub latch: bool,
    conns: Mutex<Vec<(String, TcpStream)>>,
    last: Mutex<Option<Vec<u8>>>,
    refused: Mutex<Vec<String>>,
}

impl PubShared {
    pub fn open(
        node: &Arc<Inner>,
        topic: &str,
        ty: &'static str,
        info: TypeInfo,
        latch: bool,
    ) -> Result<Arc<PubShared>, NodeError> {
        let l = TcpListener::bind((node.host, 0))
            .map_err(|e| NodeError::Setup(format!("cannot open a TCPROS port on {}: {e}", node.host)))?;
        let port = l.local_addr().map_err(|e| NodeError::Setup(e.to_string()))?.port();
        let s = Arc::new(PubShared {
            topic: topic.into(),
            ty,
            info,
            port,
            latch,
            conns: Mutex::default(),
            last: Mutex::default(),
            refused: Mutex::default(),
        });
        let (weak, name) = (Arc::downgrade(&s), node.name.clone());
        std::thread::Builder::new()
            .name("ros1-pub-accept".into())
            .spawn(move || {
                for c in l.incoming().flatten() {
                    let Some(s) = weak.upgrade() else { break };
                    let _ = s.accept(c, &name);
                }
            })
            .map_err(|e| NodeError::Setup(e.to_string()))?;
        Ok(s)
    }

    fn accept(&self, mut c: TcpStream, name: &str) -> std::io::Result<()> {
        c.set_read_timeout(Some(Duration::from_secs(5)))?;
        let h = decode_header(&read_frame(&mut c)?).unwrap_or_default();
        let who = h.get("callerid").cloned().unwrap_or_else(|| "a subscriber".into());
        if let Err(why) = check_peer(&h, self.ty, &self.info.md5sum) {
            let msg = format!("{who} on {}: {why}", self.topic);
            c.write_all(&encode_header(&[("error", &msg)]))?;
            self.refused.lock().unwrap_or_else(|e| e.into_inner()).push(msg);
            return Ok(());
        }
        if h.get("tcp_nodelay").map(String::as_str) == Some("1") {
            c.set_nodelay(true)?;
        }
        c.write_all(&encode_header(&[
            ("callerid", name),
            ("topic", &self.topic),
            ("type", self.ty),
            ("md5sum", &self.info.md5sum),
            ("message_definition", &self.info.definition),
            ("latching", if self.latch { "1" } else { "0" }),
        ]))?;
        c.set_write_timeout(Some(WRITE_TIMEOUT))?;
        if self.latch {
            if let Some(b) = self.last.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
                write_frame(&mut c, b)?;
            }
        }
        self.conns.lock().unwrap_or_else(|e| e.into_inner()).push((who, c));
        Ok(())
    }

    fn send(&self, body: Vec<u8>) -> usize {
        let mut conns = self.conns.lock().unwrap_or_else(|e| e.into_inner());
        conns.retain_mut(|(_, c)| write_frame(c, &body).is_ok());
        let n = conns.len();
        drop(conns);
        if self.latch {
            *self.last.lock().unwrap_or_else(|e| e.into_inner()) = Some(body);
        }
        n
    }
}

/// A publisher of `M` on one topic.
pub struct Publisher<M> {
    /// Keeps the node — its slave API, which peers call to connect — alive as long as this publisher.
    _node: Node,
    shared: Arc<PubShared>,
    _m: PhantomData<fn(M)>,
}

impl<M: Message> Publisher<M> {
    pub(crate) fn new(node: Node, shared: Arc<PubShared>) -> Publisher<M> {
        Publisher { _node: node, shared, _m: PhantomData }
    }

    /// Sends `m` to every subscriber connected now; returns how many took it.
    pub fn publish(&self, m: &M) -> usize {
        self.shared.send(m.encode())
    }

    /// The subscribers connected now (their node names).
    pub fn subscribers(&self) -> Vec<String> {
        self.shared.conns.lock().unwrap_or_else(|e| e.into_inner()).iter().map(|(n, _)| n.clone()).collect()
    }

    /// The subscribers refused so far (another type or MD5), each in words.
    pub fn refused(&self) -> Vec<String> {
        self.shared.refused.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    pub fn topic(&self) -> &str {
        &self.shared.topic
    }

    /// Waits up to `timeout` for a subscriber (or a refused one); true if one is connected.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> bool {
        let t0 = std::time::Instant::now();
        while t0.elapsed() < timeout {
            if !self.subscribers().is_empty() {
                return true;
            }
            if !self.refused().is_empty() {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        !self.subscribers().is_empty()
    }
}
