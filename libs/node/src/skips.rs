//! A component's words to the lockstep plant ([`SampleSkipped`]): "my ports are open" once at
//! start, and "this sample gets nothing from me" whenever it consumes a sample and publishes
//! nothing for it. With them the plant of a `launch --lockstep` graph never needs a wall-clock
//! give-up: it starts once every component is listening, and advances on an answer or on a
//! skip, so a lockstep run depends on the data only (see ARCHITECTURE.md, "Lockstep").
//! Outside lockstep graphs (and on the Unix-socket transport) nothing is opened or sent.

use crate::transport::{Out, Ports, Transport};
use anyhow::Result;
use cabwipe_interfaces::services::LOCKSTEP_SKIP;
use cabwipe_interfaces::{text_field, Header, SampleSkipped, SKIP_NO_OUTPUT, SKIP_READY};
use std::cell::Cell;

pub struct Skips {
    out: Option<Out<SampleSkipped>>,
    component: [u8; 32],
    generation: u32,
    seq: Cell<u64>,
    announced: Cell<bool>,
}

impl Skips {
    pub fn open(p: &Ports, generation: u32) -> Result<Skips> {
        let out = match p.transport {
            Transport::Iceoryx2 | Transport::Iceoryx2Inbox if p.graph.lossless() => Some(Out::open(p, LOCKSTEP_SKIP)?),
            _ => None,
        };
        Ok(Skips { out, component: text_field(p.me), generation, seq: Cell::new(0), announced: Cell::new(false) })
    }

    fn send(&self, reason: u32, source_seq: u64) -> Result<()> {
        let Some(out) = &self.out else { return Ok(()) };
        let seq = self.seq.get();
        self.seq.set(seq + 1);
        let from = Header { source_seq, ..Default::default() };
        out.send(SampleSkipped {
            header: Header::descend(seq, self.generation, &from),
            component: self.component,
            reason,
            _reserved: 0,
        })
    }

    /// The sample `from` descends from gets no output from this component.
    pub fn skip(&self, from: &Header) -> Result<()> {
        self.send(SKIP_NO_OUTPUT, from.source_seq)
    }

    /// Every port is open: the plant may publish (once; later calls do nothing). From a
    /// restarted component this also says that the sample it held, if any, is lost.
    pub fn ready(&self) -> Result<()> {
        if self.announced.replace(true) {
            return Ok(());
        }
        self.send(SKIP_READY, u64::MAX)
    }
}
