//! The large stream `cabwipe bench --payload-bytes B` adds beside the loop: B bytes per control
//! cycle from the sensor process to observer 0, as a camera or depth image for inspection of the
//! cleaned surface would be. The sensor writes a synthetic frame per published sample
//! (`cabwipe_runtime::frame`: one pass over the bytes, as a driver writing its image).
//!
//! Over iceoryx2 the frame is written into loaned shared memory and the observer reads it in
//! place (`bench/payload`, its own small-buffer QoS). Over Unix sockets — the socket variant —
//! a datagram cannot carry megabytes, so it is a stream socket (`observer0-payload.sock` in the
//! graph's socket directory) with a length prefix per frame, written blocking as a stream
//! middleware must (the kernel copies it in, the observer's reader thread copies it out).

use anyhow::{Context, Result};
use cabwipe_runtime::{frame, frame_seq, BytesInput, BytesOutput, Graph, GraphNode};
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

pub use cabwipe_graph::names::{payload_bytes, MAX_PAYLOAD_BYTES, PAYLOAD_ENV};

const SERVICE: &str = "bench/payload";

fn socket(dir: &Path) -> PathBuf {
    dir.join(format!("{}-payload.sock", cabwipe_graph::names::observer_name(0)))
}

/// The sensor's end.
pub enum PayloadOut {
    Iceoryx2(BytesOutput),
    /// Connected at the first frame the observer is there for; a frame it is not there for is
    /// not sent (as a datagram to a missing consumer is lost).
    Socket {
        path: PathBuf,
        stream: Option<UnixStream>,
        buf: Vec<u8>,
    },
}

impl PayloadOut {
    /// The stream of this graph, if it has one.
    pub fn open(node: &GraphNode, graph: &Graph, uds_dir: Option<&Path>) -> Result<Option<PayloadOut>> {
        let len = payload_bytes();
        if len == 0 {
            return Ok(None);
        }
        Ok(Some(match uds_dir {
            None => PayloadOut::Iceoryx2(BytesOutput::open(node, graph, SERVICE, len)?),
            Some(d) => PayloadOut::Socket { path: socket(d), stream: None, buf: vec![0; 4 + len] },
        }))
    }

    /// Frame `seq`, to the observer.
    pub fn send(&mut self, seq: u64) -> Result<()> {
        match self {
            PayloadOut::Iceoryx2(o) => Ok(o.send_frame(seq)?),
            PayloadOut::Socket { path, stream, buf } => {
                if stream.is_none() {
                    *stream = UnixStream::connect(&*path).ok();
                }
                let Some(s) = stream.as_mut() else { return Ok(()) };
                let len = buf.len() - 4;
                buf[..4].copy_from_slice(&(len as u32).to_le_bytes());
                frame(&mut buf[4..], seq);
                if s.write_all(buf).is_err() {
                    // The observer went away: connect again at a later frame.
                    *stream = None;
                }
                Ok(())
            }
        }
    }
}

/// Observer 0's end: counts the whole frames it read.
pub enum PayloadIn {
    /// Polled; the whole frames taken so far.
    Iceoryx2 { input: BytesInput, frames: std::cell::Cell<u64> },
    /// Read by a thread of its own, as fast as they come (a stream must be drained or the
    /// writer blocks).
    Socket { frames: Arc<AtomicU64>, path: PathBuf },
}

impl PayloadIn {
    pub fn open(node: &GraphNode, graph: &Graph, uds_dir: Option<&Path>) -> Result<Option<PayloadIn>> {
        let len = payload_bytes();
        if len == 0 {
            return Ok(None);
        }
        Ok(Some(match uds_dir {
            None => PayloadIn::Iceoryx2 { input: BytesInput::open(node, graph, SERVICE)?, frames: Default::default() },
            Some(d) => {
                let path = socket(d);
                let listener = UnixListener::bind(&path).with_context(|| format!("cannot bind {}", path.display()))?;
                let frames = Arc::new(AtomicU64::new(0));
                let counted = frames.clone();
                std::thread::spawn(move || read_frames(listener, len, &counted));
                PayloadIn::Socket { frames, path }
            }
        }))
    }

    /// Whole frames received so far (iceoryx2: takes the ones waiting first).
    pub fn frames(&self) -> Result<u64> {
        Ok(match self {
            PayloadIn::Iceoryx2 { input, frames } => {
                input.drain(|b| frames.set(frames.get() + frame_seq(b).is_some() as u64))?;
                frames.get()
            }
            PayloadIn::Socket { frames, .. } => frames.load(Ordering::Relaxed),
        })
    }
}

impl Drop for PayloadIn {
    fn drop(&mut self) {
        if let PayloadIn::Socket { path, .. } = self {
            let _ = std::fs::remove_file(path);
        }
    }
}

fn read_frames(listener: UnixListener, len: usize, frames: &AtomicU64) {
    let mut buf = vec![0u8; len];
    for mut s in listener.incoming().flatten() {
        let mut head = [0u8; 4];
        while s.read_exact(&mut head).is_ok() {
            if u32::from_le_bytes(head) as usize != len || s.read_exact(&mut buf).is_err() {
                break;
            }
            if frame_seq(&buf).is_some() {
                frames.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}
