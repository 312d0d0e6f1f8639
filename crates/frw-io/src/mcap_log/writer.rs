//! The run's log: [`McapSink`] streams a simulation into an MCAP file through a writer
//! thread; [`LogWriter`] writes channels, messages and metadata for any frw log.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use foxglove::schemas::{FrameTransforms, SceneUpdate};
use frw_core::channels::Sink;
use frw_core::channels::{NAMES, Sample};
use frw_core::simulate::Simulation;
use tempfile::NamedTempFile;

use super::{
    Encoding, FRAME_TRANSFORMS_JSON_SCHEMA, Record, SCENE_TOPIC, SCENE_UPDATE_JSON_SCHEMA,
    SENSORS_TOPIC, STATE_TOPIC, TF_TOPIC, TRACK_TOPIC,
};
use crate::atomic::Pending;
use crate::error::{Error, Result};
use crate::proto;
use crate::view::{TF_RATE, View};

type McapWriter = mcap::Writer<BufWriter<NamedTempFile>>;

/// Output samples per batch handed to the writer thread.
const BATCH: usize = 256;
/// Batches in flight between the simulation and the writer thread (bounds the memory).
const IN_FLIGHT: usize = 4;

/// Streams a run into an MCAP file, atomically (renamed into place by [`McapSink::finish`]).
///
/// The work is split over two threads so that a machine with a spare core hides most of
/// it: the caller's thread encodes each sample's messages into a batch, and a writer
/// thread compresses and writes the batches (zstd is the larger half). The bounded queue between
/// them keeps memory flat, and spent batches come back for reuse. Dropping the sink
/// without [`McapSink::finish`] waits for the writer and removes the temporary file.
pub struct McapSink {
    path: PathBuf,
    messages: Messages,
    batch: Batch,
    queue: Option<SyncSender<Batch>>,
    spent: Receiver<Batch>,
    worker: Option<JoinHandle<Result<LogWriter>>>,
}

impl std::fmt::Debug for McapSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

impl McapSink {
    /// Opens a log for `sim` at `path` (a temporary beside it until [`McapSink::finish`]).
    pub fn create(path: &Path, sim: &Simulation, encoding: Encoding) -> Result<Self> {
        let mut writer = LogWriter::open(path)?;
        let state = Record::new(encoding, proto::STATE_MESSAGE, &NAMES);
        let mut fields = vec!["t"];
        fields.extend(sim.sensors.iter().map(|s| s.name.as_str()));
        let sensors = Record::new(encoding, "frw.Sensors", &fields);
        let channels = Channels {
            state: writer.add_record(STATE_TOPIC, &state)?,
            tf: writer.add_official::<FrameTransforms>(
                TF_TOPIC,
                encoding,
                FRAME_TRANSFORMS_JSON_SCHEMA,
            )?,
            scene: writer.add_official::<SceneUpdate>(
                SCENE_TOPIC,
                encoding,
                SCENE_UPDATE_JSON_SCHEMA,
            )?,
            track: writer.add_official::<SceneUpdate>(
                TRACK_TOPIC,
                encoding,
                SCENE_UPDATE_JSON_SCHEMA,
            )?,
            sensors: match sim.sensors.is_empty() {
                true => None,
                false => Some(writer.add_record(SENSORS_TOPIC, &sensors)?),
            },
        };
        let (queue, batches) = sync_channel::<Batch>(IN_FLIGHT);
        let (give_back, spent) = channel::<Batch>();
        let worker = std::thread::Builder::new()
            .name("frw-mcap".into())
            .spawn(move || {
                for mut batch in batches {
                    writer.write(&batch)?;
                    batch.clear();
                    // The sink may be gone already; then the batch is simply freed.
                    let _ = give_back.send(batch);
                }
                Ok(writer)
            })
            .map_err(|e| Error::io("start the log writer for", path, e))?;
        Ok(McapSink {
            path: path.to_path_buf(),
            messages: Messages::new(sim, channels, encoding, state, sensors),
            batch: Batch::default(),
            queue: Some(queue),
            spent,
            worker: Some(worker),
        })
    }

    /// Sends the pending batch; false if the writer thread has stopped (on an error).
    fn send(&mut self) -> bool {
        let next = self.spent.try_recv().unwrap_or_default();
        let batch = std::mem::replace(&mut self.batch, next);
        self.queue.as_ref().is_some_and(|q| q.send(batch).is_ok())
    }

    /// Closes the queue and waits for the writer thread.
    fn join(&mut self) -> Result<LogWriter> {
        self.queue = None;
        let worker = self
            .worker
            .take()
            .ok_or_else(|| Error::mcap(&self.path, "log already finished"))?;
        worker
            .join()
            .map_err(|_| Error::mcap(&self.path, "the log writer thread panicked"))?
    }

    /// Writes the metadata records, finishes the MCAP (summary, CRCs) and renames the file
    /// into place. Returns the number of messages written.
    pub fn finish(mut self, metadata: &BTreeMap<String, BTreeMap<String, String>>) -> Result<u64> {
        self.send();
        self.join()?.finish(metadata)
    }
}

impl Drop for McapSink {
    fn drop(&mut self) {
        if self.worker.is_some() {
            // The writer, and with it the temporary file, is dropped before this returns.
            let _ = self.join();
        }
    }
}

impl Sink for McapSink {
    fn record(&mut self, s: &Sample) -> ControlFlow<()> {
        self.messages.sample(s, &mut self.batch);
        if self.batch.samples == BATCH && !self.send() {
            // The writer stopped on an error; `finish` reports it.
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    }
}

/// Encoded messages on their way to the writer: bodies back to back in `bytes`.
#[derive(Debug, Default)]
pub(crate) struct Batch {
    pub(crate) bytes: Vec<u8>,
    /// (channel id, log time in ns, end of the body in `bytes`)
    pub(crate) index: Vec<(u16, u64, usize)>,
    /// Output samples in the batch.
    samples: usize,
}

impl Batch {
    pub(crate) fn clear(&mut self) {
        self.bytes.clear();
        self.index.clear();
        self.samples = 0;
    }

    /// Closes the message begun at the previous end.
    pub(crate) fn seal(&mut self, channel: u16, log_time: u64) {
        self.index.push((channel, log_time, self.bytes.len()));
    }
}

/// Channel ids of the log.
#[derive(Debug, Clone, Copy)]
struct Channels {
    state: u16,
    tf: u16,
    scene: u16,
    track: u16,
    /// `/sensors` (JSON, the virtual sensors in their units), when there are any.
    sensors: Option<u16>,
}

/// The MCAP writer (on the writer thread, for a run's log).
pub(crate) struct LogWriter {
    writer: McapWriter,
    path: PathBuf,
    /// The last sequence number of each channel (by id).
    seq: Vec<u32>,
    messages: u64,
}

impl LogWriter {
    /// Starts the temporary file beside `path`.
    pub(crate) fn open(path: &Path) -> Result<Self> {
        let (file, _) = Pending::create(path)?.into_parts();
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(format!("frw {}", frw_core::VERSION))
            .chunk_size(Some(1 << 20))
            // Level 1: the digits are incompressible, so higher levels cost time, not size
            // (measured on a 100 s run: level 3 is 7 % larger and twice as slow).
            .compression_level(1)
            // Compression stays on the writer thread: the simulation has the other core.
            .compression_threads(0);
        let writer = opts.create(file).map_err(|e| Error::mcap(path, e))?;
        Ok(LogWriter {
            writer,
            path: path.to_path_buf(),
            seq: Vec::new(),
            messages: 0,
        })
    }

    /// Adds a channel on `topic` with schema `title`: (schema encoding, schema data,
    /// message encoding). Returns its id.
    pub(crate) fn add(
        &mut self,
        title: &str,
        topic: &str,
        schema: (&str, Vec<u8>, &str),
    ) -> Result<u16> {
        let m = |e: mcap::McapError| Error::mcap(&self.path, e);
        let (schema_encoding, data, message_encoding) = schema;
        let id = self
            .writer
            .add_schema(title, schema_encoding, &data)
            .map_err(m)?;
        self.writer
            .add_channel(id, topic, message_encoding, &BTreeMap::new())
            .map_err(m)
    }

    /// Adds a channel of `record` on `topic`.
    pub(crate) fn add_record(&mut self, topic: &str, record: &Record) -> Result<u16> {
        self.add(&record.title, topic, record.schema())
    }

    /// Adds a channel of Foxglove's message type `T` on `topic`, in Foxglove's own
    /// schema: the `foxglove` crate's descriptor, or `json_schema`, the published JSON
    /// one.
    fn add_official<T: foxglove::Encode>(
        &mut self,
        topic: &str,
        encoding: Encoding,
        json_schema: &str,
    ) -> Result<u16> {
        let schema = T::get_schema()
            .ok_or_else(|| Error::mcap(&self.path, "the foxglove crate lacks a schema"))?;
        let data = match encoding {
            Encoding::Json => ("jsonschema", json_schema.as_bytes().to_vec(), "json"),
            Encoding::Protobuf => ("protobuf", schema.data.into_owned(), "protobuf"),
        };
        self.add(&schema.name, topic, data)
    }

    /// Writes the messages of `batch`, each channel's sequence numbers counting on.
    pub(crate) fn write(&mut self, batch: &Batch) -> Result<()> {
        let mut start = 0;
        for &(channel_id, log_time, end) in &batch.index {
            let c = usize::from(channel_id);
            if c >= self.seq.len() {
                self.seq.resize(c + 1, 0);
            }
            self.seq[c] = self.seq[c].wrapping_add(1);
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: self.seq[c],
                log_time,
                publish_time: log_time,
            };
            self.writer
                .write_to_known_channel(&header, &batch.bytes[start..end])
                .map_err(|e| Error::mcap(&self.path, format!("write failed: {e}")))?;
            start = end;
        }
        self.messages += batch.index.len() as u64;
        Ok(())
    }

    /// Writes the metadata records, finishes the MCAP (summary, CRCs) and renames the file
    /// into place. Returns the number of messages written.
    pub(crate) fn finish(
        mut self,
        metadata: &BTreeMap<String, BTreeMap<String, String>>,
    ) -> Result<u64> {
        let path = self.path.clone();
        let m = |e: mcap::McapError| Error::mcap(&path, e);
        for (name, map) in metadata {
            self.writer
                .write_metadata(&mcap::records::Metadata {
                    name: name.clone(),
                    metadata: map.clone(),
                })
                .map_err(m)?;
        }
        self.writer.finish().map_err(m)?;
        let file = self.writer.into_inner();
        Pending::from_parts(file, path).commit()?;
        Ok(self.messages)
    }
}

/// Encodes samples as messages (runs on the simulation's thread).
#[derive(Debug)]
struct Messages {
    channels: Channels,
    encoding: Encoding,
    /// The scenario's virtual sensors.
    sensors: Vec<frw_core::sensors::Sensor>,
    state: Record,
    sensor_record: Record,
    dt_ns: u64,
    tf_every: u64,
    view: View,
    /// Distance (m) at which `/scene` was last sent.
    scene_at: Option<f64>,
}

impl Messages {
    fn new(
        sim: &Simulation,
        channels: Channels,
        encoding: Encoding,
        state: Record,
        sensor_record: Record,
    ) -> Self {
        let out_dt = sim.dt * sim.decimation as f64;
        Messages {
            channels,
            encoding,
            sensors: sim.sensors.clone(),
            state,
            sensor_record,
            dt_ns: (sim.dt * 1e9).round() as u64,
            tf_every: ((1.0 / (TF_RATE * out_dt)).ceil() as u64).max(1) * sim.decimation,
            view: View::new(sim.model.params.stations, Arc::clone(&sim.road)),
            scene_at: None,
        }
    }

    /// Appends the messages of one output sample to `batch`.
    fn sample(&mut self, s: &Sample, batch: &mut Batch) {
        let time = s.step * self.dt_ns;
        self.state.write(&s.values(), &mut batch.bytes);
        batch.seal(self.channels.state, time);
        if let Some(id) = self.channels.sensors {
            let mut values = Vec::with_capacity(self.sensors.len() + 1);
            values.push(s.t);
            values.extend(self.sensors.iter().map(|sensor| sensor.raw_of(s)));
            self.sensor_record.write(&values, &mut batch.bytes);
            batch.seal(id, time);
        }
        if View::scene_due(self.scene_at, s.travel[0]) {
            self.scene_at = Some(s.travel[0]);
            official(self.encoding, &self.view.scene(s, time), &mut batch.bytes);
            batch.seal(self.channels.scene, time);
        }
        if s.step.is_multiple_of(self.tf_every) {
            official(
                self.encoding,
                self.view.transforms(s, time),
                &mut batch.bytes,
            );
            batch.seal(self.channels.tf, time);
            official(self.encoding, self.view.track(s, time), &mut batch.bytes);
            batch.seal(self.channels.track, time);
        }
        batch.samples += 1;
    }
}

/// Appends one of Foxglove's messages in `encoding`. In JSON, the `foxglove` crate's
/// serde writes an enum by its name (`"type":"LINE_STRIP"`), where Foxglove's JSON
/// schemas give its number (`"type":0`): the line primitives' types, the only enums frw
/// writes, are put back to their numbers.
fn official<T: foxglove::Encode + serde::Serialize>(
    encoding: Encoding,
    msg: &T,
    out: &mut Vec<u8>,
) {
    use foxglove::schemas::line_primitive::Type;
    match encoding {
        Encoding::Protobuf => {
            // a Vec grows as needed: encoding into it cannot fail
            let _ = msg.encode(out);
        }
        Encoding::Json => {
            let start = out.len();
            let _ = serde_json::to_writer(&mut *out, msg);
            if !out[start..].windows(8).any(|w| w == b"\"type\":\"") {
                return;
            }
            let mut text = String::from_utf8_lossy(&out[start..]).into_owned();
            for t in [Type::LineStrip, Type::LineLoop, Type::LineList] {
                text = text.replace(
                    &format!("\"type\":\"{}\"", t.as_str_name()),
                    &format!("\"type\":{}", t as i32),
                );
            }
            out.truncate(start);
            out.extend_from_slice(text.as_bytes());
        }
    }
}
