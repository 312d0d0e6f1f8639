//! MCAP logs that open in Foxglove.
//!
//! Topics (protobuf by default, JSON with [`Encoding::Json`]; zstd chunks):
//! - `/state` (`frw.State`): one message per output sample holding every channel of the
//!   dictionary under its own name (`t`, `body_z` … `road_5`, as the CSV columns), so the
//!   Plot panel path is e.g. `/state.body_acc` or `/state.defl_1` (time is the message's
//!   log time, which equals `t`). Protobuf `frw.State` ([`crate::proto`]) holds single
//!   precision; JSON writes 7 significant digits (`t` 12, the `contact_i` flags as 0
//!   and 1) at a fixed width ([`crate::decimal`]), which zstd codes cheaply;
//! - `/sensors` (`frw.Sensors`): the scenario's virtual sensors in their units;
//! - `/tf` (`foxglove.FrameTransforms`), `/scene` and `/track` (`foxglove.SceneUpdate`):
//!   the 3-D view ([`crate::view`]), in Foxglove's official schemas: the `foxglove`
//!   crate's protobuf descriptors, or Foxglove's published JSON schemas
//!   (`schemas/foxglove/`).
//!
//! Log time of every message = step counter × dt (ns, integer); sequence numbers count
//! per channel from 1. Metadata records have snake_case names and keys, dots nesting a
//! key (`body_acc.rms`, `static_load.3`): `frw` (version, mode, contact, dt,
//! output_rate), `scenario` (`toml`, the TOML as run), `static_loads`
//! (`static_load.i` in N, `static_deflection.i` in m), `metrics` (`channel.max`,
//! `channel.rms`, `comfort.cg.a_w` …). CSV output and the Python arrays keep full
//! double precision.
//!
//! Modules: `writer` (the run's log: [`McapSink`] and its writer thread, the
//! messages), `read` (the hardened reader of frw's own logs and CSV runs); here the
//! encodings, topics, schemas and metadata shared by every log frw writes.

mod read;
mod writer;

use std::collections::BTreeMap;

use frw_core::simulate::Simulation;
use frw_core::vehicle::STATIONS;

use crate::decimal::push_sci;
use crate::proto;

pub(crate) use read::read_mcap;
pub use read::{Log, MAX_CHUNK_BYTES, MAX_MCAP_BYTES, StaticState, is_mcap, parse_mcap, read_log};
pub(crate) use read::{check_fields, for_each_record, verify_framing};
pub use writer::McapSink;
pub(crate) use writer::{Batch, LogWriter};

/// How the log's messages are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// JSON with `jsonschema` schemas, for reading the log with a text tool.
    Json,
    /// Protobuf (the default): `frw.State` ([`crate::proto`], single precision) and
    /// Foxglove's own descriptors; a quarter of the bytes to compress.
    #[default]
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
/// Topic of the virtual sensors (`[[sensors]]`), in their own units.
pub const SENSORS_TOPIC: &str = "/sensors";

/// Topic of the hull and wheel frames.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the hull, wheels and road.
pub const SCENE_TOPIC: &str = "/scene";
/// Topic of the track belt.
pub const TRACK_TOPIC: &str = "/track";

/// Foxglove's published JSON schema of `foxglove.FrameTransforms` (`schemas/foxglove/`).
pub const FRAME_TRANSFORMS_JSON_SCHEMA: &str =
    include_str!("../../schemas/foxglove/FrameTransforms.json");
/// Foxglove's published JSON schema of `foxglove.SceneUpdate` (`schemas/foxglove/`).
pub const SCENE_UPDATE_JSON_SCHEMA: &str = include_str!("../../schemas/foxglove/SceneUpdate.json");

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

/// One of frw's flat records (`t`, then numbers under field names) in a log's encoding:
/// `/state`, `/sensors` and the diagnosis log's topics.
#[derive(Debug, Clone)]
pub(crate) struct Record {
    encoding: Encoding,
    /// `frw.<Name>`.
    title: String,
    fields: Vec<String>,
    /// JSON: `{"t":`, `,"body_z":`, … (each key with its punctuation).
    keys: Vec<String>,
    /// JSON: significant digits of each field; 0 for the 0/1 `contact_i` flags, written
    /// `0` or `1`.
    digits: Vec<u32>,
}

impl Record {
    /// Record `title` (`frw.<Name>`) of `fields` (`t` first).
    pub(crate) fn new(encoding: Encoding, title: &str, fields: &[&str]) -> Self {
        Record {
            encoding,
            title: title.to_string(),
            fields: fields.iter().map(|f| f.to_string()).collect(),
            keys: fields
                .iter()
                .enumerate()
                .map(|(k, f)| format!("{}\"{f}\":", if k == 0 { '{' } else { ',' }))
                .collect(),
            digits: fields
                .iter()
                .map(|&f| match f {
                    "t" => TIME_DIGITS,
                    _ if f.starts_with("contact_") => 0,
                    _ => DIGITS,
                })
                .collect(),
        }
    }

    /// (schema encoding, schema data, message encoding).
    fn schema(&self) -> (&'static str, Vec<u8>, &'static str) {
        match self.encoding {
            Encoding::Json => (
                "jsonschema",
                number_schema(&self.title, &self.fields).into_bytes(),
                "json",
            ),
            Encoding::Protobuf => {
                let fields: Vec<&str> = self.fields.iter().map(String::as_str).collect();
                (
                    "protobuf",
                    proto::record_descriptor(&self.title, &fields),
                    "protobuf",
                )
            }
        }
    }

    /// Appends one message of `values` (in the fields' order).
    pub(crate) fn write(&self, values: &[f64], out: &mut Vec<u8>) {
        match self.encoding {
            Encoding::Json => {
                for ((key, &digits), &x) in self.keys.iter().zip(&self.digits).zip(values) {
                    out.extend_from_slice(key.as_bytes());
                    if digits == 0 {
                        out.push(if x == 0.0 { b'0' } else { b'1' });
                    } else {
                        push_sci(out, x, digits);
                    }
                }
                out.push(b'}');
            }
            Encoding::Protobuf => proto::encode_record(values, out),
        }
    }
}

/// Significant digits of the channel values in the log: single precision's (1 µm on a
/// metre, 1 mN on 10 kN, finer than any sensor).
pub const DIGITS: u32 = 7;

/// Significant digits of `t` in the log (10 ns at 10⁴ s).
pub const TIME_DIGITS: u32 = 12;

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
        let (load, deflection) = static_keys(i);
        loads.insert(load, sim.model.op.static_load[i].to_string());
        loads.insert(deflection, sim.model.op.delta0[i].to_string());
    }
    md.insert(STATIC_LOADS.into(), loads);
    md
}

/// The metadata record of the static wheel loads and deflections.
pub(crate) const STATIC_LOADS: &str = "static_loads";

/// The keys of station `i`'s (0-based) static load (N) and static deflection (m) in the
/// [`STATIC_LOADS`] record.
pub(crate) fn static_keys(i: usize) -> (String, String) {
    (
        format!("static_load.{}", i + 1),
        format!("static_deflection.{}", i + 1),
    )
}
