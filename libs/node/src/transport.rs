//! The data plane under the component wrappers: iceoryx2 zero-copy shared memory (the default),
//! or — for `cabwipe bench`, to measure what the usual alternative costs — Unix-domain datagram
//! sockets carrying each message serialized as CDR, as ROS 2 middlewares do. Same wrappers, same
//! step functions, same wait loop: only how a message travels differs. The control plane (stats,
//! swap requests) stays on iceoryx2.
//!
//! With `launch.wakeup = "inbox"` the data still travel on iceoryx2, but a component sleeps on
//! its one futex inbox (`cabwipe_runtime::Inbox`) instead of a wait set over a listener per
//! input: each output rings the inboxes of the components that wait on its service
//! ([`Component::wakes_on`]), with the index of that input in the consumer's
//! [`Component::inputs`]. The plant keeps its wait set (it also waits on devices' descriptors).
//!
//! Unix-socket layout: every input of every component is its own bound socket
//! `DIR/<component>-<service>.sock`; a publisher sends one datagram to each consumer of its
//! service (the stages whose inputs list it, the launcher's monitor, and any observers of
//! `launch --observers`), best effort: a consumer not there yet, or whose receive buffer is full,
//! loses the message.

use anyhow::{Context, Result};
use cabwipe_graph::Component;
use cabwipe_recording::cdr::{CdrReader, CdrWriter};
use cabwipe_recording::Message;
use cabwipe_runtime::{DatagramSocket as Socket, Doorbell, Inbox, Input, Output};
use cabwipe_runtime::{Wakeup, ZeroCopySend};
use std::cell::RefCell;
use std::fmt::Debug;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// How messages travel between the components of a graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Transport {
    Iceoryx2,
    /// iceoryx2 data, futex-inbox wake-ups (`launch.wakeup = "inbox"`).
    Iceoryx2Inbox,
    UnixSockets(PathBuf),
}

/// Component `me`'s inbox with [`Transport::Iceoryx2Inbox`] (none for the plant, which keeps
/// its wait set); `spin`: how long it is watched before sleeping (`launch.spin_us`).
pub fn open_inbox(
    graph: &cabwipe_runtime::Graph,
    transport: &Transport,
    me: Component,
    spin: std::time::Duration,
) -> Result<Option<Rc<Inbox>>> {
    if *transport != Transport::Iceoryx2Inbox || me == Component::Sim {
        return Ok(None);
    }
    Ok(Some(Rc::new(Inbox::open(graph, me.name())?.with_spin(spin))))
}

fn socket_path(dir: &Path, consumer: &str, service: &str) -> PathBuf {
    dir.join(format!("{consumer}-{}.sock", service.replace('/', "_")))
}

/// Where a component opens its ports.
pub struct Ports<'a> {
    pub node: &'a cabwipe_runtime::GraphNode,
    pub graph: &'a cabwipe_runtime::Graph,
    pub transport: &'a Transport,
    /// The component's name (its sockets' prefix).
    pub me: &'a str,
    /// The component's inbox ([`open_inbox`]), which its inputs are woken by.
    pub inbox: Option<&'a Rc<Inbox>>,
    /// Inputs read from another service than the topology's (the manifest's
    /// `[launch.components.<stage>] inputs`): (topology's service, service read).
    pub remap: Vec<(&'static str, String)>,
}

impl Ports<'_> {
    /// The service actually read for the topology's `service`.
    fn source<'s>(&'s self, service: &'s str) -> &'s str {
        self.remap.iter().find(|(s, _)| *s == service).map(|(_, to)| to.as_str()).unwrap_or(service)
    }
}

/// An input.
pub enum In<T: Message + Debug + ZeroCopySend> {
    Iceoryx2(Box<Input<T>>),
    /// Polled, woken by the component's inbox as input number `id`.
    Inboxed {
        input: Box<Input<T>>,
        inbox: Rc<Inbox>,
        id: usize,
    },
    Socket {
        service: String,
        socket: Socket,
        buf: RefCell<Vec<u8>>,
    },
}

impl<T: Message + Debug + ZeroCopySend> In<T> {
    pub fn open(p: &Ports, service: &str) -> Result<Self> {
        Self::open_as(p, service, false)
    }

    /// Without a wake-up (the launcher polls).
    pub fn open_polled(p: &Ports, service: &str) -> Result<Self> {
        Self::open_as(p, service, true)
    }

    fn open_as(p: &Ports, topology_service: &str, polled: bool) -> Result<Self> {
        // Woken by the component's inbox: the input's index among the component's inputs.
        let id = Component::from_name(p.me).and_then(|c| c.input_index(topology_service));
        let service = p.source(topology_service);
        if let (Transport::Iceoryx2Inbox, Some(inbox), Some(id), false) = (p.transport, p.inbox, id, polled) {
            let input = Box::new(Input::open_polled(p.node, p.graph, service)?);
            return Ok(In::Inboxed { input, inbox: inbox.clone(), id });
        }
        Ok(match p.transport {
            Transport::Iceoryx2 | Transport::Iceoryx2Inbox if polled => {
                In::Iceoryx2(Box::new(Input::open_polled(p.node, p.graph, service)?))
            }
            Transport::Iceoryx2 | Transport::Iceoryx2Inbox => {
                In::Iceoryx2(Box::new(Input::open(p.node, p.graph, service)?))
            }
            Transport::UnixSockets(dir) => In::Socket {
                service: service.to_string(),
                socket: Socket::bind(&socket_path(dir, p.me, service))?,
                buf: RefCell::new(vec![0u8; 65536]),
            },
        })
    }

    pub fn wakeup(&self) -> Wakeup<'_> {
        match self {
            In::Iceoryx2(i) => Wakeup::Listener(i.listener()),
            In::Inboxed { inbox, id, .. } => Wakeup::Inbox(inbox, *id),
            In::Socket { socket, .. } => Wakeup::Socket(socket),
        }
    }

    /// Every message received since the last call, oldest first.
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize> {
        match self {
            In::Iceoryx2(i) | In::Inboxed { input: i, .. } => Ok(i.drain(f)?),
            In::Socket { service, socket, buf } => {
                let mut buf = buf.borrow_mut();
                let mut n = 0;
                loop {
                    match socket.recv(&mut buf) {
                        Ok(len) => {
                            let m = T::decode(&mut CdrReader::new(&buf[..len])?)
                                .with_context(|| format!("{service}: a message that does not decode"))?;
                            f(m);
                            n += 1;
                        }
                        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(n),
                        Err(e) => return Err(e).with_context(|| format!("{service}: receive")),
                    }
                }
            }
        }
    }
}

/// An output.
pub enum Out<T: Message + Debug + ZeroCopySend> {
    Iceoryx2(Box<Output<T>>),
    Socket { sock: UnixDatagram, consumers: Vec<PathBuf>, buf: RefCell<CdrWriter> },
}

impl<T: Message + Debug + ZeroCopySend> Out<T> {
    pub fn open(p: &Ports, service: &str) -> Result<Self> {
        Ok(match p.transport {
            Transport::Iceoryx2 => Out::Iceoryx2(Box::new(Output::open(p.node, p.graph, service)?)),
            Transport::Iceoryx2Inbox => {
                let mut bells = Vec::new();
                for c in Component::ALL.iter().filter(|c| c.wakes_on(service)) {
                    if let Some(id) = c.input_index(service) {
                        bells.push(Doorbell::new(p.graph, c.name(), id)?);
                    }
                }
                Out::Iceoryx2(Box::new(Output::open(p.node, p.graph, service)?.ringing(bells)))
            }
            Transport::UnixSockets(dir) => {
                let mut consumers: Vec<PathBuf> = Component::ALL
                    .iter()
                    .filter(|s| s.inputs().iter().any(|(i, _)| *i == service))
                    .map(|s| socket_path(dir, s.name(), service))
                    .collect();
                if cabwipe_graph::topology::monitored().any(|s| s == service) {
                    consumers.push(socket_path(dir, "launcher", service));
                }
                // Passive observers (`launch --observers N`): one more datagram each.
                consumers.extend(
                    (0..cabwipe_graph::names::observers())
                        .map(|i| socket_path(dir, &cabwipe_graph::names::observer_name(i), service)),
                );
                let sock = UnixDatagram::unbound()?;
                sock.set_nonblocking(true)?;
                Out::Socket { sock, consumers, buf: RefCell::new(CdrWriter::new()) }
            }
        })
    }

    pub fn send(&self, v: T) -> Result<()> {
        match self {
            Out::Iceoryx2(o) => Ok(o.send(v)?),
            Out::Socket { sock, consumers, buf } => {
                let mut w = buf.borrow_mut();
                w.reset();
                v.encode(&mut w);
                for c in consumers {
                    // Best effort, as a datagram middleware: a consumer not there (yet), or
                    // whose buffer is full, loses this message.
                    let _ = sock.send_to(w.bytes(), c);
                }
                Ok(())
            }
        }
    }
}
