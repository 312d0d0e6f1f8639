//! MCAP logs that open in Foxglove.
//!
//! Layout (JSON messages, `jsonschema` schemas, zstd chunks):
//! - `/state` (`frw.State`): one message per output sample holding every channel of the
//!   dictionary under its own name (`t`, `body_z` … `road_5`, as the CSV columns), so the
//!   Plot panel path is e.g. `/state.body_acc` or `/state.defl_1` (time is the message's
//!   log time, which equals `t`); with [`Encoding::Protobuf`] the same message is
//!   protobuf `frw.State` ([`crate::proto`]), single precision, the same Plot paths;
//! - `/tf` (`foxglove.FrameTransforms`, a list of `foxglove.FrameTransform`): frames `hull`
//!   and `wheel_i` in `world` (x along the road, z up; nose-up pitch is a negative rotation
//!   about +y), at most 25 Hz;
//! - `/scene` (`foxglove.SceneUpdate`): the hull as a box, the wheels as cylinders (frame
//!   locked), and the road around the vehicle as a line strip, every second.
//!
//! Channel values carry 7 significant digits (single precision's: 1 µm on a metre, 1 mN
//! on 10 kN, far finer than any sensor), `t` 12, and the `contact_i` flags are written as
//! the integers 0 and 1. Numbers have a fixed width ([`crate::decimal`]), so every key sits
//! at the same distance as in the message before, which zstd codes cheaply: a 100 s run at
//! 200 Hz is 5.3 MB (6.0 MB with shortest single-precision numbers). CSV output and the
//! Python arrays keep full double precision.
//!
//! Log time of every message = step counter × dt (ns, integer). Metadata records:
//! `frw` (version, mode), `scenario` (the TOML as run), `static_loads`, `metrics`.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::io::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use frw_core::channels::{NAMES, Sample};
use frw_core::road::Profile;
use frw_core::simulate::{Simulation, Sink};
use frw_core::vehicle::STATIONS;
use tempfile::NamedTempFile;

use crate::atomic::Pending;
use crate::decimal::push_sci;
use crate::error::{Error, Result};
use crate::proto;

/// How `/state` messages are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// JSON with a `jsonschema` schema (the default: any viewer reads it as text).
    #[default]
    Json,
    /// Protobuf (`frw.State`, see [`crate::proto`]): a quarter of the bytes to compress,
    /// single-precision values.
    Protobuf,
}

impl Encoding {
    /// The MCAP message encoding's name: `json` or `protobuf`.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Json => "json",
            Encoding::Protobuf => "protobuf",
        }
    }
}

/// Topic of the dictionary channels.
pub const STATE_TOPIC: &str = "/state";
/// Topic of the virtual sensors (`[[sensors]]`), in their own units, JSON.
pub const SENSORS_TOPIC: &str = "/sensors";

/// Wheel radius drawn in the 3-D view (m); the model has no wheel radius of its own.
pub const VIEW_WHEEL_RADIUS: f64 = 0.32;
/// Height of the hull frame above the wheel centres in the 3-D view (m).
pub const VIEW_HULL_HEIGHT: f64 = 0.7;
/// Largest rate of `/tf` (Hz).
pub const TF_RATE: f64 = 25.0;
/// Period of `/scene` (s).
pub const SCENE_PERIOD: f64 = 1.0;

fn number_schema(title: &str, fields: &[String]) -> String {
    let props: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "\"{f}\":{{\"type\":\"number\",\"description\":\"{}\"}}",
                frw_core::channels::unit(f)
            )
        })
        .collect();
    let req: Vec<String> = fields.iter().map(|f| format!("\"{f}\"")).collect();
    format!(
        "{{\"title\":\"{title}\",\"type\":\"object\",\"properties\":{{{}}},\"required\":[{}]}}",
        props.join(","),
        req.join(",")
    )
}

const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]}"#;
const DURATION: &str = r#"{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]}"#;
const VEC3: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}},"required":["x","y","z"]}"#;
const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}},"required":["x","y","z","w"]}"#;
const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}},"required":["r","g","b","a"]}"#;

/// `foxglove.FrameTransform` JSON schema (the published one's fields and required list).
pub fn frame_transform_schema() -> String {
    format!(
        r#"{{"title":"foxglove.FrameTransform","type":"object","properties":{{"timestamp":{TIME},"parent_frame_id":{{"type":"string"}},"child_frame_id":{{"type":"string"}},"translation":{VEC3},"rotation":{QUAT}}},"required":["timestamp","parent_frame_id","child_frame_id","translation","rotation"]}}"#
    )
}

/// `foxglove.FrameTransforms` JSON schema: an array of `foxglove.FrameTransform`.
pub fn frame_transforms_schema() -> String {
    format!(
        r#"{{"title":"foxglove.FrameTransforms","type":"object","properties":{{"transforms":{{"type":"array","items":{}}}}},"required":["transforms"]}}"#,
        frame_transform_schema()
    )
}

/// `foxglove.SceneUpdate` JSON schema, restricted to the primitives frw draws (cubes,
/// cylinders, lines); every published required field of those objects is required here.
pub fn scene_update_schema() -> String {
    let pose = format!(
        r#"{{"type":"object","properties":{{"position":{VEC3},"orientation":{QUAT}}},"required":["position","orientation"]}}"#
    );
    let cube = format!(
        r#"{{"type":"object","properties":{{"pose":{pose},"size":{VEC3},"color":{COLOR}}},"required":["pose","size","color"]}}"#
    );
    let cyl = format!(
        r#"{{"type":"object","properties":{{"pose":{pose},"size":{VEC3},"bottom_scale":{{"type":"number"}},"top_scale":{{"type":"number"}},"color":{COLOR}}},"required":["pose","size","bottom_scale","top_scale","color"]}}"#
    );
    let line = format!(
        r#"{{"type":"object","properties":{{"type":{{"type":"integer"}},"pose":{pose},"thickness":{{"type":"number"}},"scale_invariant":{{"type":"boolean"}},"points":{{"type":"array","items":{VEC3}}},"color":{COLOR},"colors":{{"type":"array","items":{COLOR}}},"indices":{{"type":"array","items":{{"type":"integer","minimum":0}}}}}},"required":["type","pose","thickness","scale_invariant","points","color","colors","indices"]}}"#
    );
    let arr = r#"{"type":"array","items":{"type":"object"}}"#;
    let entity = format!(
        r#"{{"type":"object","properties":{{"timestamp":{TIME},"frame_id":{{"type":"string"}},"id":{{"type":"string"}},"lifetime":{DURATION},"frame_locked":{{"type":"boolean"}},"metadata":{arr},"arrows":{arr},"cubes":{{"type":"array","items":{cube}}},"spheres":{arr},"cylinders":{{"type":"array","items":{cyl}}},"lines":{{"type":"array","items":{line}}},"triangles":{arr},"texts":{arr},"models":{arr}}},"required":["timestamp","frame_id","id","lifetime","frame_locked","metadata","arrows","cubes","spheres","cylinders","lines","triangles","texts","models"]}}"#
    );
    format!(
        r#"{{"title":"foxglove.SceneUpdate","type":"object","properties":{{"deletions":{arr},"entities":{{"type":"array","items":{entity}}}}},"required":["deletions","entities"]}}"#
    )
}

type McapWriter = mcap::Writer<BufWriter<NamedTempFile>>;

/// Significant digits of the channel values in the log: single precision's (1 µm on a
/// metre, 1 mN on 10 kN, finer than any sensor).
pub const DIGITS: u32 = 7;

/// Significant digits of positions along the road in the 3-D view (0.1 mm at 10 km).
pub const VIEW_DIGITS: u32 = 9;

/// Significant digits of `t` in the log (10 ns at 10⁴ s).
pub const TIME_DIGITS: u32 = 12;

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
        let names: Vec<String> = sim.sensors.iter().map(|s| s.name.clone()).collect();
        let (mut writer, channels) = LogWriter::create(path, encoding, &names)?;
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
            messages: Messages::new(sim, channels, encoding),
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
struct Batch {
    bytes: Vec<u8>,
    /// (channel id, log time in ns, end of the body in `bytes`)
    index: Vec<(u16, u64, usize)>,
    /// Output samples in the batch.
    samples: usize,
}

impl Batch {
    fn clear(&mut self) {
        self.bytes.clear();
        self.index.clear();
        self.samples = 0;
    }

    /// Closes the message begun at the previous end.
    fn seal(&mut self, channel: u16, log_time: u64) {
        self.index.push((channel, log_time, self.bytes.len()));
    }
}

/// Channel ids of the log.
#[derive(Debug, Clone, Copy)]
struct Channels {
    state: u16,
    tf: u16,
    scene: u16,
    /// `/sensors` (JSON, the virtual sensors in their units), when there are any.
    sensors: Option<u16>,
}

/// The MCAP writer (runs on the writer thread).
struct LogWriter {
    writer: McapWriter,
    path: PathBuf,
    seq: u32,
    messages: u64,
}

impl LogWriter {
    /// Starts the temporary file with its schemas and channels.
    fn create(path: &Path, encoding: Encoding, sensors: &[String]) -> Result<(Self, Channels)> {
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
        let m = |e: mcap::McapError| Error::mcap(path, e);
        let mut w = opts.create(file).map_err(m)?;
        let none = BTreeMap::new();
        // (schema encoding, schema data, message encoding)
        let mut add = |title: &str, topic: &str, schema: (&str, Vec<u8>, &str)| -> Result<u16> {
            let (schema_encoding, data, message_encoding) = schema;
            let id = w.add_schema(title, schema_encoding, &data).map_err(m)?;
            w.add_channel(id, topic, message_encoding, &none).map_err(m)
        };
        let json = |schema: &str| ("jsonschema", schema.as_bytes().to_vec(), "json");
        let fields: Vec<String> = NAMES.iter().map(|n| n.to_string()).collect();
        let state = match encoding {
            Encoding::Json => add(
                "frw.State",
                STATE_TOPIC,
                json(&number_schema("frw.State", &fields)),
            )?,
            Encoding::Protobuf => add(
                proto::STATE_MESSAGE,
                STATE_TOPIC,
                (
                    "protobuf",
                    proto::state_descriptor(),
                    Encoding::Protobuf.name(),
                ),
            )?,
        };
        let channels = Channels {
            state,
            tf: add(
                "foxglove.FrameTransforms",
                "/tf",
                json(&frame_transforms_schema()),
            )?,
            scene: add(
                "foxglove.SceneUpdate",
                "/scene",
                json(&scene_update_schema()),
            )?,
            sensors: if sensors.is_empty() {
                None
            } else {
                let mut fields = vec!["t".to_string()];
                fields.extend(sensors.iter().cloned());
                Some(add(
                    "frw.Sensors",
                    SENSORS_TOPIC,
                    json(&number_schema("frw.Sensors", &fields)),
                )?)
            },
        };
        let writer = LogWriter {
            writer: w,
            path: path.to_path_buf(),
            seq: 0,
            messages: 0,
        };
        Ok((writer, channels))
    }

    fn write(&mut self, batch: &Batch) -> Result<()> {
        let mut start = 0;
        for &(channel_id, log_time, end) in &batch.index {
            self.seq = self.seq.wrapping_add(1);
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: self.seq,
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
    fn finish(mut self, metadata: &BTreeMap<String, BTreeMap<String, String>>) -> Result<u64> {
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

/// Geometry the 3-D view needs.
#[derive(Debug, Clone)]
struct View {
    stations: [f64; STATIONS],
    road: Arc<Profile>,
}

/// Encodes samples as messages (runs on the simulation's thread).
#[derive(Debug)]
struct Messages {
    channels: Channels,
    encoding: Encoding,
    /// The scenario's virtual sensors.
    sensors: Vec<frw_core::sensors::Sensor>,
    /// `{"t":`, `,"body_z":`, … (each key with its punctuation).
    keys: Vec<String>,
    /// Significant digits of each field; 0 for the 0/1 `contact_i` flags, written `0` or `1`.
    digits: Vec<u32>,
    dt_ns: u64,
    tf_every: u64,
    scene_every: u64,
    view: View,
}

impl Messages {
    fn new(sim: &Simulation, channels: Channels, encoding: Encoding) -> Self {
        let out_dt = sim.dt * sim.decimation as f64;
        Messages {
            channels,
            encoding,
            sensors: sim.sensors.clone(),
            keys: NAMES
                .iter()
                .enumerate()
                .map(|(k, f)| format!("{}\"{f}\":", if k == 0 { '{' } else { ',' }))
                .collect(),
            digits: NAMES
                .iter()
                .map(|&f| match f {
                    "t" => TIME_DIGITS,
                    _ if f.starts_with("contact_") => 0,
                    _ => DIGITS,
                })
                .collect(),
            dt_ns: (sim.dt * 1e9).round() as u64,
            tf_every: ((1.0 / (TF_RATE * out_dt)).ceil() as u64).max(1) * sim.decimation,
            scene_every: ((SCENE_PERIOD / out_dt).round() as u64).max(1) * sim.decimation,
            view: View {
                stations: sim.model.params.stations,
                road: Arc::clone(&sim.road),
            },
        }
    }

    /// Appends the messages of one output sample to `batch`.
    fn sample(&self, s: &Sample, batch: &mut Batch) {
        let time = s.step * self.dt_ns;
        let out = &mut batch.bytes;
        let values = s.values();
        match self.encoding {
            Encoding::Json => {
                for ((key, &digits), &x) in self.keys.iter().zip(&self.digits).zip(&values) {
                    out.extend_from_slice(key.as_bytes());
                    if digits == 0 {
                        out.push(if x == 0.0 { b'0' } else { b'1' });
                    } else {
                        push_sci(out, x, digits);
                    }
                }
                out.push(b'}');
            }
            Encoding::Protobuf => proto::encode_state(&values, out),
        }
        batch.seal(self.channels.state, time);
        if let Some(id) = self.channels.sensors {
            let out = &mut batch.bytes;
            out.extend_from_slice(b"{\"t\":");
            push_sci(out, s.t, TIME_DIGITS);
            for sensor in &self.sensors {
                let _ = write!(out, ",\"{}\":", sensor.name);
                push_sci(out, sensor.raw_of(s), DIGITS);
            }
            out.push(b'}');
            batch.seal(id, time);
        }
        if s.step.is_multiple_of(self.tf_every) {
            self.transforms(s, time, &mut batch.bytes);
            batch.seal(self.channels.tf, time);
        }
        if s.step.is_multiple_of(self.scene_every) {
            self.scene_update(s, time, &mut batch.bytes);
            batch.seal(self.channels.scene, time);
        }
        batch.samples += 1;
    }

    fn stamp(out: &mut Vec<u8>, time: u64) {
        let _ = write!(
            out,
            "{{\"sec\":{},\"nsec\":{}}}",
            time / 1_000_000_000,
            time % 1_000_000_000
        );
    }

    /// A `foxglove.FrameTransforms` message: the hull and wheel frames in `world`.
    fn transforms(&self, s: &Sample, time: u64, out: &mut Vec<u8>) {
        let x = s.travel[0];
        let half = -0.5 * s.pitch[0];
        out.extend_from_slice(b"{\"transforms\":[");
        for k in 0..=STATIONS {
            // Frame origin (x, z) and rotation about +y (qy, qw).
            let (x, z, qy, qw) = if k == 0 {
                let z = VIEW_WHEEL_RADIUS + VIEW_HULL_HEIGHT + s.body[0];
                (x, z, half.sin(), half.cos())
            } else {
                let z = VIEW_WHEEL_RADIUS + s.wheel_z[k - 1];
                (x + self.view.stations[k - 1], z, 0.0, 1.0)
            };
            out.extend_from_slice(if k == 0 { b"{" } else { b",{" });
            out.extend_from_slice(b"\"timestamp\":");
            Self::stamp(out, time);
            out.extend_from_slice(b",\"parent_frame_id\":\"world\",\"child_frame_id\":\"");
            if k == 0 {
                out.extend_from_slice(b"hull");
            } else {
                let _ = write!(out, "wheel_{k}");
            }
            out.extend_from_slice(b"\",\"translation\":{\"x\":");
            push_sci(out, x, VIEW_DIGITS);
            out.extend_from_slice(b",\"y\":0,\"z\":");
            push_sci(out, z, DIGITS);
            out.extend_from_slice(b"},\"rotation\":{\"x\":0,\"y\":");
            push_sci(out, qy, DIGITS);
            out.extend_from_slice(b",\"z\":0,\"w\":");
            push_sci(out, qw, DIGITS);
            out.extend_from_slice(b"}}");
        }
        out.extend_from_slice(b"]}");
    }

    /// One SceneEntity; `primitives` are the JSON bodies of its cubes, cylinders and lines.
    fn entity(
        out: &mut Vec<u8>,
        time: u64,
        frame: &str,
        id: &str,
        locked: bool,
        primitives: [&str; 3],
    ) {
        let [cubes, cylinders, lines] = primitives;
        out.extend_from_slice(b"{\"timestamp\":");
        Self::stamp(out, time);
        let _ = write!(
            out,
            ",\"frame_id\":\"{frame}\",\"id\":\"{id}\",\"lifetime\":{{\"sec\":0,\"nsec\":0}},\"frame_locked\":{locked},\"metadata\":[],\"arrows\":[],\"cubes\":[{cubes}],\"spheres\":[],\"cylinders\":[{cylinders}],\"lines\":[{lines}],\"triangles\":[],\"texts\":[],\"models\":[]}}"
        );
    }

    /// A `foxglove.SceneUpdate` message: the hull box, the wheel cylinders and the road.
    fn scene_update(&self, s: &Sample, time: u64, out: &mut Vec<u8>) {
        const ID: &str =
            r#"{"position":{"x":0,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}}"#;
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let length = self.view.stations[0] - self.view.stations[STATIONS - 1] + 1.2;
        let hull = format!(
            r#"{{"pose":{{"position":{{"x":{},"y":0,"z":0.25}},"orientation":{{"x":0,"y":0,"z":0,"w":1}}}},"size":{{"x":{length},"y":1.4,"z":0.9}},"color":{{"r":0.35,"g":0.45,"b":0.3,"a":0.9}}}}"#,
            0.5 * (self.view.stations[0] + self.view.stations[STATIONS - 1])
        );
        let wheel = format!(
            r#"{{"pose":{{"position":{{"x":0,"y":0,"z":0}},"orientation":{{"x":{r},"y":0,"z":0,"w":{r}}}}},"size":{{"x":{d},"y":{d},"z":0.25}},"bottom_scale":1,"top_scale":1,"color":{{"r":0.1,"g":0.1,"b":0.1,"a":1}}}}"#,
            d = 2.0 * VIEW_WHEEL_RADIUS
        );
        let x = s.travel[0];
        let mut pts = Vec::new();
        let mut xi = x - 10.0;
        while xi <= x + 20.0 {
            let z = self.view.road.eval(xi).0;
            pts.extend_from_slice(if pts.is_empty() {
                b"{\"x\":"
            } else {
                b",{\"x\":"
            });
            push_sci(&mut pts, xi, VIEW_DIGITS);
            pts.extend_from_slice(b",\"y\":0,\"z\":");
            push_sci(&mut pts, z, DIGITS);
            pts.push(b'}');
            xi += 0.1;
        }
        let pts = String::from_utf8_lossy(&pts);
        let road = format!(
            r#"{{"type":0,"pose":{ID},"thickness":0.04,"scale_invariant":false,"points":[{pts}],"color":{{"r":0.6,"g":0.4,"b":0.2,"a":1}},"colors":[],"indices":[]}}"#
        );
        out.extend_from_slice(b"{\"deletions\":[],\"entities\":[");
        Self::entity(out, time, "hull", "hull", true, [&hull, "", ""]);
        for i in 0..STATIONS {
            out.push(b',');
            let frame = format!("wheel_{}", i + 1);
            Self::entity(out, time, &frame, &frame, true, ["", &wheel, ""]);
        }
        out.push(b',');
        Self::entity(out, time, "world", "road", false, ["", "", &road]);
        out.extend_from_slice(b"]}");
    }
}

/// A log read back: channels present (dictionary order) and metadata records.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Log {
    /// Channel names, `t` first.
    pub names: Vec<String>,
    /// Columns, same order.
    pub columns: Vec<Vec<f64>>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl Log {
    /// A column by name.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}

/// Largest uncompressed chunk accepted when reading (bytes); frw writes 1 MiB chunks.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// Largest MCAP file read (bytes).
pub const MAX_MCAP_BYTES: u64 = 4 << 30;

/// Reads an frw MCAP log (CRCs checked): the dictionary channels from `/state`, and the
/// metadata records.
pub fn read_mcap(path: &Path) -> Result<Log> {
    parse_mcap(&crate::atomic::read_limited(path, MAX_MCAP_BYTES)?, path)
}

/// Parses an frw MCAP log held in memory; `path` names it in errors.
pub fn parse_mcap(bytes: &[u8], path: &Path) -> Result<Log> {
    verify_framing(bytes).map_err(|e| Error::mcap(path, e))?;
    // Channel id → (topic, message encoding).
    let mut topics: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut cols: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut metadata = BTreeMap::new();
    for_each_record(bytes, |op, body| {
        if !matches!(op, 0x04 | 0x05 | 0x0C) {
            return Ok(());
        }
        check_fields(op, body)?;
        match mcap::parse_record(op, body).map_err(|e| format!("a damaged record: {e}"))? {
            mcap::records::Record::Channel(ch) => {
                topics.insert(
                    ch.id,
                    (ch.topic.to_string(), ch.message_encoding.to_string()),
                );
            }
            mcap::records::Record::Metadata(md) => {
                metadata.insert(md.name.clone(), md.metadata.clone());
            }
            mcap::records::Record::Message { header, data } => {
                let (topic, encoding) = topics.get(&header.channel_id).ok_or_else(|| {
                    format!(
                        "a message on channel {} with no channel record",
                        header.channel_id
                    )
                })?;
                if topic != STATE_TOPIC {
                    return Ok(());
                }
                if encoding == Encoding::Protobuf.name() {
                    let fields = proto::decode_state(&data).map_err(|e| {
                        format!("message on {topic} at log time {} ns: {e}", header.log_time)
                    })?;
                    for (i, x) in fields {
                        cols.entry(NAMES[i].to_string()).or_default().push(x);
                    }
                    return Ok(());
                }
                let v: serde_json::Value = serde_json::from_slice(&data).map_err(|e| {
                    format!(
                        "message on {topic} at log time {} ns is not JSON: {e}",
                        header.log_time
                    )
                })?;
                let obj = v
                    .as_object()
                    .ok_or_else(|| format!("message on {topic} is not a JSON object"))?;
                for (k, val) in obj {
                    let x = val
                        .as_f64()
                        .ok_or_else(|| format!("field {k} on {topic} is not a number"))?;
                    cols.entry(k.clone()).or_default().push(x);
                }
            }
            _ => {}
        }
        Ok(())
    })
    .map_err(|e| Error::mcap(path, e))?;
    let mut log = Log {
        metadata,
        ..Default::default()
    };
    for name in NAMES {
        if let Some(c) = cols.remove(name) {
            log.names.push(name.to_string());
            log.columns.push(c);
        }
    }
    if log.names.first().map(String::as_str) != Some("t") {
        return Err(Error::mcap(
            path,
            "no /state messages: this is not an frw log",
        ));
    }
    let n = log.columns[0].len();
    if let Some((name, c)) = log
        .names
        .iter()
        .zip(&log.columns)
        .find(|(_, c)| c.len() != n)
    {
        return Err(Error::mcap(
            path,
            format!("channel {name} has {} samples but t has {n}", c.len()),
        ));
    }
    Ok(log)
}

/// Checks that every length-prefixed string and map inside the top-level records fits in
/// its record. The mcap crate allocates such fields by their declared length before
/// checking it (found by fuzzing: a mutated header string length asked for 4 GB), so a
/// damaged file must be refused before the crate parses it.
pub(crate) fn verify_framing(bytes: &[u8]) -> std::result::Result<(), String> {
    const MAGIC: usize = 8;
    if bytes.len() < MAGIC + 9 || &bytes[..5] != b"\x89MCAP" {
        return Err("not an MCAP file (no magic)".into());
    }
    let mut pos = MAGIC;
    while pos + 9 <= bytes.len() {
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap_or([0; 8]));
        let start = pos + 9;
        let end = start
            .checked_add(usize::try_from(len).unwrap_or(usize::MAX))
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| format!("record at byte {pos}: its length runs past the end of the file; the file is corrupt"))?;
        check_fields(op, &bytes[start..end])
            .map_err(|what| format!("record at byte {pos}: {what}"))?;
        if op == 0x02 {
            break; // Footer: the closing magic follows.
        }
        pos = end;
    }
    Ok(())
}

/// Checks that the length-prefixed strings and maps of one record (opcode `op`, body
/// `body`) fit inside it, for the record kinds that get parsed.
pub(crate) fn check_fields(op: u8, body: &[u8]) -> std::result::Result<(), String> {
    let bad = |what: &str| format!("{what} runs past the end of its record; the file is corrupt");
    let u32_at = |o: usize| {
        body.get(o..o + 4)
            .map(|s| u32::from_le_bytes(s.try_into().unwrap_or([0; 4])) as usize)
    };
    // (offset of the first string, number of strings, whether a string map follows), per
    // the MCAP spec.
    let (mut o, strings, map) = match op {
        0x01 => (0, 2, false),  // Header: profile, library
        0x03 => (2, 2, false),  // Schema: id, name, encoding (data is checked by the crate)
        0x04 => (4, 2, true),   // Channel: id, schema_id, topic, encoding, metadata
        0x0C => (0, 1, true),   // Metadata: name, metadata
        0x0D => (16, 1, false), // Metadata Index: offset, length, name
        0x06 => (28, 1, false), // Chunk: times, size, crc, compression
        _ => return Ok(()),
    };
    for _ in 0..strings {
        let n = u32_at(o).ok_or_else(|| bad("a string length"))?;
        o = o
            .checked_add(4 + n)
            .filter(|&e| e <= body.len())
            .ok_or_else(|| bad("a string"))?;
    }
    if map {
        let n = u32_at(o).ok_or_else(|| bad("a map length"))?;
        let map_end = o
            .checked_add(4 + n)
            .filter(|&e| e <= body.len())
            .ok_or_else(|| bad("a map"))?;
        o += 4;
        while o < map_end {
            for _ in 0..2 {
                let k = u32_at(o).ok_or_else(|| bad("a map entry"))?;
                o = o
                    .checked_add(4 + k)
                    .filter(|&e| e <= map_end)
                    .ok_or_else(|| bad("a map entry"))?;
            }
        }
    }
    Ok(())
}

/// Calls `f` with every record of the file in order, chunks decompressed, through the
/// crate's sans-io reader with chunk and data-section CRCs validated and every record's
/// length bounded (the crate's `MessageStream` sets no bound, so a corrupt length inside a
/// chunk made it reserve terabytes; found by fuzzing).
pub(crate) fn for_each_record(
    bytes: &[u8],
    mut f: impl FnMut(u8, &[u8]) -> std::result::Result<(), String>,
) -> std::result::Result<(), String> {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let opts = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_record_length_limit(MAX_CHUNK_BYTES as usize);
    let mut reader = LinearReader::new_with_options(opts);
    let mut pos = 0;
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| format!("not a complete MCAP file: {e}"))? {
            LinearReadEvent::ReadRequest(n) => {
                let take = n.min(bytes.len() - pos);
                if take == 0 {
                    return Err(
                        "not a complete MCAP file: it ends in the middle of a record".into(),
                    );
                }
                reader.insert(take).copy_from_slice(&bytes[pos..pos + take]);
                reader.notify_read(take);
                pos += take;
            }
            LinearReadEvent::Record { data, opcode } => f(opcode, data)?,
        }
    }
    Ok(())
}

/// Reads a run log: `.mcap` by [`read_mcap`], anything else as CSV whose header names must
/// all be dictionary channels (`t` first).
pub fn read_log(path: &Path) -> Result<Log> {
    if path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    {
        return read_mcap(path);
    }
    let t = crate::csv::read_table(path)?;
    for name in &t.names {
        if !NAMES.contains(&name.as_str()) {
            let near = frw_core::channels::nearest(name, NAMES).unwrap_or("t");
            return Err(Error::csv(
                path,
                1,
                format!(
                    "unknown column `{name}` (did you mean `{near}`?); columns must be channel names"
                ),
            ));
        }
    }
    if t.names.first().map(String::as_str) != Some("t") {
        return Err(Error::csv(path, 1, "the first column must be `t` (s)"));
    }
    Ok(Log {
        names: t.names,
        columns: t.columns,
        metadata: BTreeMap::new(),
    })
}

/// The metadata records frw writes with every log.
pub fn standard_metadata(
    scenario_toml: &str,
    sim: &Simulation,
) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut md = BTreeMap::new();
    let mut frw = BTreeMap::new();
    frw.insert("version".into(), frw_core::VERSION.to_string());
    frw.insert(
        "mode".into(),
        format!("{:?}", sim.model.mode).to_lowercase(),
    );
    frw.insert(
        "contact".into(),
        format!("{:?}", sim.model.wheels[0].contact).to_lowercase(),
    );
    frw.insert("dt".into(), sim.dt.to_string());
    frw.insert("output_rate".into(), sim.output_rate().to_string());
    md.insert("frw".into(), frw);
    md.insert(
        "scenario".into(),
        BTreeMap::from([("toml".to_string(), scenario_toml.to_string())]),
    );
    let mut loads = BTreeMap::new();
    for i in 0..STATIONS {
        loads.insert(
            format!("W_{}", i + 1),
            sim.model.op.static_load[i].to_string(),
        );
        loads.insert(
            format!("delta0_{}", i + 1),
            sim.model.op.delta0[i].to_string(),
        );
    }
    md.insert("static_loads".into(), loads);
    md
}
