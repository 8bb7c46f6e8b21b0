//! MCAP recordings of a cabwipe graph.
//!
//! A recording holds, for every service of the graph, a channel `/<service>` of the
//! full-fidelity `cabwipe_msgs/msg/...` type ([`messages`]), standard ROS 2 views under `/viz/`,
//! `/joint_states` and `/tf` ([`views`]), the manifest and the URDF as attachments, and metadata
//! `cabwipe` (what was run) and — written when the recorder stops cleanly — `cabwipe.recorder`
//! (per-channel counts). All channels are `cdr` with `ros2msg` schemas, so Foxglove and the ROS 2
//! tooling read them without cabwipe.
//!
//! Message times: `log_time` is when the recorder received the message (CLOCK_REALTIME, ns since
//! the epoch); `publish_time` is the time of the sensor sample the message descends from
//! (`header.source_stamp_ns`: simulated time in a simulation).
//!
//! The writer closes a chunk (zstd) at every [`Writer::flush`]; a recorder killed between two
//! flushes loses only the open chunk, and [`Recording::open`] reads everything before it, saying
//! that the file was not closed cleanly.

pub mod cdr;
pub mod messages;
pub mod schema;
pub mod views;

pub use messages::{from_cdr, schema_of, to_cdr, Message};

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Metadata record describing the run.
pub const META_RUN: &str = "cabwipe";
/// Metadata record the recorder writes when it stops cleanly: per-channel counts.
pub const META_RECORDER: &str = "cabwipe.recorder";
/// Attachment names.
pub const ATTACH_MANIFEST: &str = "manifest.toml";
pub const ATTACH_URDF: &str = "robot.urdf";
/// Profile of the file (ROS 2 conventions: cdr + ros2msg).
pub const PROFILE: &str = "ros2";

#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("{path}: not an MCAP file ({reason})")]
    NotMcap { path: PathBuf, reason: String },
    #[error("{path}: not a cabwipe recording ({reason})")]
    NotCabwipe { path: PathBuf, reason: String },
    #[error("{path}: channel `{topic}`: {reason}")]
    Channel { path: PathBuf, topic: String, reason: String },
}

fn io_err(path: &Path) -> impl Fn(String) -> RecordingError + '_ {
    move |reason| RecordingError::Io { path: path.to_path_buf(), reason }
}

/// The file under the MCAP writer, keeping the first OS error it met: the writer's own errors
/// (zstd's "attempted another write after a write method failed") do not say what went wrong.
struct KeepsOsError {
    file: File,
    first: Rc<RefCell<Option<String>>>,
}

impl KeepsOsError {
    fn note<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            self.first.borrow_mut().get_or_insert_with(|| e.to_string());
        }
        r
    }
}

impl Write for KeepsOsError {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.file.write(buf);
        self.note(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.file.flush();
        self.note(r)
    }
}

impl Seek for KeepsOsError {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        let r = self.file.seek(pos);
        self.note(r)
    }
}

/// What goes into a recording besides the messages.
#[derive(Debug, Clone, Default)]
pub struct RecordingInfo {
    pub manifest_text: String,
    pub urdf_text: String,
    /// The `cabwipe` metadata record.
    pub run: BTreeMap<String, String>,
}

/// A channel opened with [`Sink::channel`] or [`Sink::view_channel`]: the sink's own number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelId(pub u16);

/// Where a graph's messages go, as `cdr` with `ros2msg` schemas: an MCAP file ([`Writer`]), or a
/// live view's WebSocket channels. The taps that feed a sink (`cabwipe::taps`) are the same for
/// both, so a live view shows exactly the channels a recording holds.
pub trait Sink {
    /// A channel of the schema `schema_name` (ros2msg text `schema`).
    fn add(&mut self, topic: &str, schema_name: &str, schema: String) -> Result<ChannelId, RecordingError>;
    /// Puts the CDR bytes `data` on `ch`.
    fn put(&mut self, ch: ChannelId, log_time: u64, publish_time: u64, data: &[u8]) -> Result<(), RecordingError>;
    /// The sink's CDR buffer, which `write` and `write_view` encode into.
    fn cdr(&mut self) -> &mut cdr::CdrWriter;

    /// A full-fidelity channel of `T`.
    fn channel<T: Message>(&mut self, topic: &str) -> Result<ChannelId, RecordingError> {
        self.add(topic, T::SCHEMA_NAME, schema_of::<T>())
    }

    /// A channel of a standard ROS 2 type.
    fn view_channel(&mut self, topic: &str, view: &views::View) -> Result<ChannelId, RecordingError> {
        self.add(topic, view.name, view.schema())
    }

    /// Writes `m` on a full-fidelity channel; `publish_time` is its lineage's sample time.
    fn write<T: Message>(&mut self, ch: ChannelId, m: &T, log_time: u64) -> Result<(), RecordingError> {
        let mut c = std::mem::take(self.cdr());
        c.reset();
        m.encode(&mut c);
        let r = self.put(ch, log_time, m.header().source_stamp_ns, c.bytes());
        *self.cdr() = c;
        r
    }

    /// Writes a view message that `fill` encodes (it starts with [`cdr::CdrWriter::reset`]).
    fn write_view(
        &mut self,
        ch: ChannelId,
        log_time: u64,
        publish_time: u64,
        fill: impl FnOnce(&mut cdr::CdrWriter),
    ) -> Result<(), RecordingError> {
        let mut c = std::mem::take(self.cdr());
        fill(&mut c);
        let r = self.put(ch, log_time, publish_time, c.bytes());
        *self.cdr() = c;
        r
    }
}

/// Writes a recording.
pub struct Writer {
    path: PathBuf,
    mcap: mcap::Writer<BufWriter<KeepsOsError>>,
    os_error: Rc<RefCell<Option<String>>>,
    cdr: cdr::CdrWriter,
    schemas: HashMap<String, u16>,
    seq: HashMap<u16, u32>,
    written: BTreeMap<String, u64>,
    topics: HashMap<u16, String>,
}

impl Sink for Writer {
    fn add(&mut self, topic: &str, schema_name: &str, schema: String) -> Result<ChannelId, RecordingError> {
        let sid = match self.schemas.get(schema_name) {
            Some(id) => *id,
            None => {
                let id =
                    self.mcap.add_schema(schema_name, "ros2msg", schema.as_bytes()).map_err(|x| self.failure(x))?;
                self.schemas.insert(schema_name.to_string(), id);
                id
            }
        };
        let id = self.mcap.add_channel(sid, topic, "cdr", &BTreeMap::new()).map_err(|x| self.failure(x))?;
        self.topics.insert(id, topic.to_string());
        self.written.entry(topic.to_string()).or_default();
        Ok(ChannelId(id))
    }

    fn put(&mut self, ch: ChannelId, log_time: u64, publish_time: u64, data: &[u8]) -> Result<(), RecordingError> {
        let seq = self.seq.entry(ch.0).or_default();
        let header = mcap::records::MessageHeader { channel_id: ch.0, sequence: *seq, log_time, publish_time };
        *seq = seq.wrapping_add(1);
        self.mcap.write_to_known_channel(&header, data).map_err(|x| self.failure(x))?;
        if let Some(t) = self.topics.get(&ch.0) {
            *self.written.entry(t.clone()).or_default() += 1;
        }
        Ok(())
    }

    fn cdr(&mut self) -> &mut cdr::CdrWriter {
        &mut self.cdr
    }
}

impl Writer {
    pub fn create(path: &Path, info: &RecordingInfo) -> Result<Writer, RecordingError> {
        let e = io_err(path);
        let file = File::create(path).map_err(|x| e(format!("cannot create: {x}")))?;
        let opts = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("cabwipe ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            // Chunks are closed by `flush` on the recorder's schedule, not by size, so that what a
            // killed recorder leaves is bounded in time.
            .chunk_size(None);
        let os_error = Rc::new(RefCell::new(None));
        let sink = KeepsOsError { file, first: os_error.clone() };
        let os = |x: mcap::McapError| os_error.borrow().clone().unwrap_or_else(|| x.to_string());
        let mut mcap = opts.create(BufWriter::new(sink)).map_err(|x| e(os(x)))?;
        for (name, media, data) in [
            (ATTACH_MANIFEST, "application/toml", info.manifest_text.as_bytes()),
            (ATTACH_URDF, "application/xml", info.urdf_text.as_bytes()),
        ] {
            mcap.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: name.into(),
                media_type: media.into(),
                data: std::borrow::Cow::Borrowed(data),
            })
            .map_err(|x| e(os(x)))?;
        }
        mcap.write_metadata(&mcap::records::Metadata { name: META_RUN.into(), metadata: info.run.clone() })
            .map_err(|x| e(os(x)))?;
        let mut w = Writer {
            path: path.to_path_buf(),
            mcap,
            os_error: os_error.clone(),
            cdr: cdr::CdrWriter::new(),
            schemas: HashMap::new(),
            seq: HashMap::new(),
            written: BTreeMap::new(),
            topics: HashMap::new(),
        };
        w.flush()?;
        Ok(w)
    }

    /// A write failure: the OS error the file met first, else the writer's own.
    fn failure(&self, x: mcap::McapError) -> RecordingError {
        io_err(&self.path)(self.os_error.borrow().clone().unwrap_or_else(|| x.to_string()))
    }

    /// Messages written per topic so far.
    pub fn written(&self) -> &BTreeMap<String, u64> {
        &self.written
    }

    /// Closes the open chunk and pushes it to the file: everything written so far survives a kill.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.mcap.flush().map_err(|x| self.failure(x))
    }

    /// Writes the recorder's metadata record, the summary and the footer.
    pub fn finish(mut self, recorder: BTreeMap<String, String>) -> Result<(), RecordingError> {
        self.mcap
            .write_metadata(&mcap::records::Metadata { name: META_RECORDER.into(), metadata: recorder })
            .map_err(|x| self.failure(x))?;
        self.mcap.finish().map_err(|x| self.failure(x))?;
        Ok(())
    }
}

/// One recorded message, still encoded.
#[derive(Debug, Clone)]
pub struct RawMessage {
    pub channel: u16,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone)]
pub struct ChannelInfo {
    pub topic: String,
    pub schema: String,
}

/// A recording read back, whole, in file order.
#[derive(Debug, Clone)]
pub struct Recording {
    pub path: PathBuf,
    /// The file ended with a footer and the closing magic.
    pub clean: bool,
    /// Why it is not clean (where reading stopped).
    pub problem: Option<String>,
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub attachments: BTreeMap<String, Vec<u8>>,
    pub channels: BTreeMap<u16, ChannelInfo>,
    pub messages: Vec<RawMessage>,
}

/// A decoded message and its times.
#[derive(Debug, Clone, Copy)]
pub struct Stamped<T> {
    pub log_time: u64,
    pub publish_time: u64,
    /// Position in the file's message order.
    pub index: usize,
    pub msg: T,
}

impl Recording {
    /// Reads a recording. A file cut short (a killed recorder) is read up to the last complete
    /// record, with `clean == false`; a file that is not MCAP, or not cabwipe's, is an error.
    pub fn open(path: &Path) -> Result<Recording, RecordingError> {
        let bytes = std::fs::read(path).map_err(|x| io_err(path)(format!("cannot read: {x}")))?;
        Self::from_bytes(path, &bytes)
    }

    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, RecordingError> {
        let not_mcap = |reason: String| RecordingError::NotMcap { path: path.to_path_buf(), reason };
        if bytes.len() < 8 || &bytes[..8] != mcap::MAGIC {
            return Err(not_mcap("it does not start with the MCAP magic bytes".into()));
        }
        let reader = mcap::read::ChunkFlattener::new_with_options(
            bytes,
            mcap::read::Options::IgnoreEndMagic | mcap::read::Options::ValidateChunkCrcs,
        )
        .map_err(|x| not_mcap(x.to_string()))?;
        let mut r = Recording {
            path: path.to_path_buf(),
            clean: false,
            problem: None,
            metadata: BTreeMap::new(),
            attachments: BTreeMap::new(),
            channels: BTreeMap::new(),
            messages: Vec::new(),
        };
        let mut schemas: HashMap<u16, String> = HashMap::new();
        let mut footer = false;
        for (records, rec) in reader.enumerate() {
            let rec = match rec {
                Ok(rec) => rec,
                Err(x) => {
                    if records == 0 {
                        return Err(not_mcap(x.to_string()));
                    }
                    r.problem = Some(format!("reading stopped after {} messages: {x}", r.messages.len()));
                    break;
                }
            };
            match rec {
                mcap::records::Record::Schema { header, .. } => {
                    schemas.insert(header.id, header.name);
                }
                mcap::records::Record::Channel(c) => {
                    let schema = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    r.channels.insert(c.id, ChannelInfo { topic: c.topic, schema });
                }
                mcap::records::Record::Message { header, data } => r.messages.push(RawMessage {
                    channel: header.channel_id,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: data.into_owned(),
                }),
                mcap::records::Record::Attachment { header, data, .. } => {
                    r.attachments.insert(header.name, data.into_owned());
                }
                mcap::records::Record::Metadata(m) => {
                    r.metadata.insert(m.name, m.metadata);
                }
                mcap::records::Record::Footer(_) => footer = true,
                _ => {}
            }
        }
        let magic_end = bytes.len() >= 16 && &bytes[bytes.len() - 8..] == mcap::MAGIC;
        r.clean = footer && magic_end && r.problem.is_none();
        if !r.clean && r.problem.is_none() {
            r.problem =
                Some(format!("the file ends after {} messages without its summary and footer", r.messages.len()));
        }
        if !r.metadata.contains_key(META_RUN) {
            return Err(RecordingError::NotCabwipe {
                path: path.to_path_buf(),
                reason: format!("it has no `{META_RUN}` metadata record"),
            });
        }
        for name in [ATTACH_MANIFEST, ATTACH_URDF] {
            if !r.attachments.contains_key(name) {
                return Err(RecordingError::NotCabwipe {
                    path: path.to_path_buf(),
                    reason: format!("the attachment `{name}` is missing"),
                });
            }
        }
        Ok(r)
    }

    pub fn attachment_text(&self, name: &str) -> Result<String, RecordingError> {
        let b = self.attachments.get(name).ok_or_else(|| RecordingError::NotCabwipe {
            path: self.path.clone(),
            reason: format!("the attachment `{name}` is missing"),
        })?;
        String::from_utf8(b.clone()).map_err(|x| RecordingError::NotCabwipe {
            path: self.path.clone(),
            reason: format!("the attachment `{name}` is not UTF-8 text: {x}"),
        })
    }

    /// The channel id of `topic`, if recorded.
    pub fn channel_of(&self, topic: &str) -> Option<u16> {
        self.channels.iter().find(|(_, c)| c.topic == topic).map(|(id, _)| *id)
    }

    /// All messages of `topic`, decoded as `T`, in file order. A topic that was not recorded gives
    /// an empty list; a topic of another type, or a message that does not decode, is an error.
    pub fn topic<T: Message>(&self, topic: &str) -> Result<Vec<Stamped<T>>, RecordingError> {
        let Some(id) = self.channel_of(topic) else { return Ok(Vec::new()) };
        let err = |reason: String| RecordingError::Channel { path: self.path.clone(), topic: topic.into(), reason };
        let schema = &self.channels[&id].schema;
        if schema != T::SCHEMA_NAME {
            return Err(err(format!("has schema `{schema}`, expected `{}`", T::SCHEMA_NAME)));
        }
        let mut out = Vec::new();
        for (index, m) in self.messages.iter().enumerate().filter(|(_, m)| m.channel == id) {
            let msg = from_cdr::<T>(&m.data).map_err(|x| err(format!("message {} does not decode: {x}", out.len())))?;
            out.push(Stamped { log_time: m.log_time, publish_time: m.publish_time, index, msg });
        }
        Ok(out)
    }

    /// Messages per topic.
    pub fn counts(&self) -> BTreeMap<String, u64> {
        let mut c: BTreeMap<String, u64> = self.channels.values().map(|ch| (ch.topic.clone(), 0)).collect();
        for m in &self.messages {
            if let Some(ch) = self.channels.get(&m.channel) {
                *c.entry(ch.topic.clone()).or_default() += 1;
            }
        }
        c
    }
}

/// The topic of a service's full-fidelity channel.
pub fn topic_of(service: &str) -> String {
    format!("/{service}")
}

/// CLOCK_REALTIME now, ns since the epoch (MCAP log times).
pub fn realtime_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

#[cfg(test)]
mod tests;
