//! Numeric fields out of any tool's MCAP log, by `topic.field.path`
//! (`/imu.linear_acceleration.z`), for measurement descriptions.
//!
//! A field is found in JSON messages by walking the object path, and in protobuf
//! messages through the schema record's `FileDescriptorSet`: each path component is
//! resolved to its field number and type, and the wire bytes are walked to it
//! (nested messages recursed into, the last value of a repeated field kept). Time
//! stamps are the messages' log times (s). CRCs are checked as in [`crate::mcap_log`].

use std::collections::BTreeMap;
use std::path::Path;

use frw_diagnosis::measurement::Series;
use prost::Message as _;
use prost_types::field_descriptor_proto::Type;
use prost_types::{DescriptorProto, FileDescriptorSet};

use crate::error::{Error, Result};
use crate::mcap_log::{MAX_MCAP_BYTES, check_fields, for_each_record, verify_framing};

/// Field numbers along a protobuf path, and the leaf's type.
type Plan = (Vec<u32>, Type);

/// One wanted field, split into its topic and its path.
struct Wanted {
    topic: String,
    path: Vec<String>,
}

/// How a channel's messages are decoded.
enum Decoder {
    Json,
    /// Through the schema (plans per wanted field).
    Proto,
    Other(String),
}

/// Reads each of `fields` (`topic.field.path`) from the MCAP file at `path`: one series
/// per field, in order.
pub(crate) fn read_fields(path: &Path, fields: &[String]) -> Result<Vec<Series>> {
    let bytes = crate::atomic::read_limited(path, MAX_MCAP_BYTES)?;
    verify_framing(&bytes).map_err(|e| Error::mcap(path, e))?;
    // first pass: the topics present, so a field name splits at the right dot
    let mut topics: BTreeMap<u16, (String, String, u16)> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
    for_each_record(&bytes, |op, body| {
        if !matches!(op, 0x03 | 0x04) {
            return Ok(());
        }
        check_fields(op, body)?;
        match mcap::parse_record(op, body).map_err(|e| format!("a damaged record: {e}"))? {
            mcap::records::Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    (header.name.clone(), header.encoding.clone(), data.to_vec()),
                );
            }
            mcap::records::Record::Channel(ch) => {
                topics.insert(
                    ch.id,
                    (
                        ch.topic.to_string(),
                        ch.message_encoding.to_string(),
                        ch.schema_id,
                    ),
                );
            }
            _ => {}
        }
        Ok(())
    })
    .map_err(|e| Error::mcap(path, e))?;
    let names: Vec<&str> = topics.values().map(|t| t.0.as_str()).collect();
    let wanted: Vec<Wanted> = fields
        .iter()
        .map(|f| {
            names
                .iter()
                .filter(|t| f.len() > t.len() + 1 && f.starts_with(*t) && f.as_bytes()[t.len()] == b'.')
                .max_by_key(|t| t.len())
                .map(|t| Wanted {
                    topic: t.to_string(),
                    path: f[t.len() + 1..].split('.').map(str::to_string).collect(),
                })
                .ok_or_else(|| {
                    Error::mcap(
                        path,
                        format!(
                            "no topic for field `{f}`: give it as topic.field; the log has topics {}",
                            names.join(", ")
                        ),
                    )
                })
        })
        .collect::<Result<_>>()?;
    let decoders: BTreeMap<u16, Decoder> = topics
        .iter()
        .map(|(&id, (_, enc, schema))| {
            let d = match enc.as_str() {
                "json" => Decoder::Json,
                "protobuf" if schemas.contains_key(schema) => Decoder::Proto,
                "protobuf" => Decoder::Other("protobuf without a schema".into()),
                other => Decoder::Other(format!("message encoding `{other}`")),
            };
            (id, d)
        })
        .collect();
    // resolve protobuf paths per (channel, wanted)
    let mut plans: BTreeMap<(u16, usize), std::result::Result<Plan, String>> = BTreeMap::new();
    for (&id, (topic, _, schema)) in &topics {
        for (k, w) in wanted.iter().enumerate() {
            if &w.topic != topic {
                continue;
            }
            if let Some(Decoder::Proto) = decoders.get(&id) {
                let (name, _, data) = &schemas[schema];
                plans.insert((id, k), proto_path(name, data, &w.path));
            }
        }
    }
    let mut out: Vec<Series> = vec![Series::default(); wanted.len()];
    for_each_record(&bytes, |op, body| {
        if op != 0x05 {
            return Ok(());
        }
        let mcap::records::Record::Message { header, data } =
            mcap::parse_record(op, body).map_err(|e| format!("a damaged record: {e}"))?
        else {
            return Ok(());
        };
        let Some((topic, _, _)) = topics.get(&header.channel_id) else {
            return Err(format!(
                "a message on channel {} with no channel record",
                header.channel_id
            ));
        };
        let t = header.log_time as f64 * 1e-9;
        let mut json: Option<serde_json::Value> = None;
        for (k, w) in wanted.iter().enumerate() {
            if &w.topic != topic {
                continue;
            }
            let v = match &decoders[&header.channel_id] {
                Decoder::Json => {
                    if json.is_none() {
                        json = Some(serde_json::from_slice(&data).map_err(|e| {
                            format!("message on {topic} at {t} s is not JSON: {e}")
                        })?);
                    }
                    let mut at = json.as_ref().expect("parsed");
                    for p in &w.path {
                        at = at.get(p).ok_or_else(|| {
                            format!(
                                "message on {topic} at {t} s has no field `{}`",
                                w.path.join(".")
                            )
                        })?;
                    }
                    match at {
                        serde_json::Value::Null => f64::NAN,
                        x => x.as_f64().ok_or_else(|| {
                            format!("field `{}` on {topic} is not a number", w.path.join("."))
                        })?,
                    }
                }
                Decoder::Proto => {
                    let (numbers, ty) = plans[&(header.channel_id, k)].clone()?;
                    proto_value(&data, &numbers, ty)
                        .map_err(|e| format!("message on {topic} at {t} s: {e}"))?
                        .unwrap_or(0.0) // proto3 leaves zeros out
                }
                Decoder::Other(what) => {
                    return Err(format!(
                        "topic {topic}: {what} is not read; log JSON or protobuf"
                    ));
                }
            };
            out[k].t.push(t);
            out[k].v.push(v);
        }
        Ok(())
    })
    .map_err(|e| Error::mcap(path, e))?;
    for (s, f) in out.iter().zip(fields) {
        if s.t.is_empty() {
            return Err(Error::mcap(path, format!("no messages carry field `{f}`")));
        }
    }
    Ok(out)
}

/// Field numbers along `path` in message `name` of descriptor set `data`, and the leaf's
/// type.
fn proto_path(
    name: &str,
    data: &[u8],
    path: &[String],
) -> std::result::Result<(Vec<u32>, Type), String> {
    let set = FileDescriptorSet::decode(data)
        .map_err(|e| format!("schema {name} is not a FileDescriptorSet: {e}"))?;
    let mut messages: BTreeMap<String, &DescriptorProto> = BTreeMap::new();
    fn collect<'a>(
        prefix: &str,
        ms: &'a [DescriptorProto],
        out: &mut BTreeMap<String, &'a DescriptorProto>,
    ) {
        for m in ms {
            let full = format!("{prefix}.{}", m.name());
            collect(&full, &m.nested_type, out);
            out.insert(full, m);
        }
    }
    for f in &set.file {
        let prefix = if f.package().is_empty() {
            String::new()
        } else {
            format!(".{}", f.package())
        };
        collect(&prefix, &f.message_type, &mut messages);
    }
    let mut msg = *messages
        .get(&format!(".{name}"))
        .ok_or_else(|| format!("schema has no message {name}"))?;
    let mut numbers = Vec::new();
    for (i, p) in path.iter().enumerate() {
        let field = msg.field.iter().find(|f| f.name() == p).ok_or_else(|| {
            let have: Vec<&str> = msg.field.iter().map(|f| f.name()).collect();
            format!(
                "message {} has no field `{p}` (it has {})",
                msg.name(),
                have.join(", ")
            )
        })?;
        numbers.push(field.number() as u32);
        let ty = field.r#type();
        if i + 1 == path.len() {
            return match ty {
                Type::Message | Type::String | Type::Bytes | Type::Group => {
                    Err(format!("field `{}` is not a number", path.join(".")))
                }
                t => Ok((numbers, t)),
            };
        }
        if ty != Type::Message {
            return Err(format!("field `{p}` is not a message"));
        }
        msg = messages
            .get(field.type_name())
            .ok_or_else(|| format!("schema lacks message {}", field.type_name()))?;
    }
    Err("empty field path".into())
}

fn varint(b: &[u8], pos: &mut usize) -> std::result::Result<u64, String> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let byte = *b.get(*pos).ok_or("truncated varint")?;
        *pos += 1;
        v |= u64::from(byte & 0x7f) << shift;
        if byte < 0x80 {
            return Ok(v);
        }
    }
    Err("varint too long".into())
}

/// The value of the field at `numbers` (nested) in wire bytes `b`, as f64; `None` when
/// absent.
fn proto_value(b: &[u8], numbers: &[u32], ty: Type) -> std::result::Result<Option<f64>, String> {
    let mut pos = 0;
    let mut found = None;
    while pos < b.len() {
        let key = varint(b, &mut pos)?;
        let (num, wire) = ((key >> 3) as u32, key & 7);
        let take = |pos: &mut usize, n: usize| -> std::result::Result<&[u8], String> {
            let s = b.get(*pos..*pos + n).ok_or("truncated field")?;
            *pos += n;
            Ok(s)
        };
        let hit = num == numbers[0];
        match wire {
            0 => {
                let v = varint(b, &mut pos)?;
                if hit && numbers.len() == 1 {
                    found = Some(match ty {
                        Type::Sint32 | Type::Sint64 => ((v >> 1) as i64 ^ -((v & 1) as i64)) as f64,
                        Type::Int32 => v as i64 as i32 as f64,
                        Type::Int64 => v as i64 as f64,
                        _ => v as f64,
                    });
                }
            }
            1 => {
                let s: [u8; 8] = take(&mut pos, 8)?.try_into().expect("8 bytes");
                if hit && numbers.len() == 1 {
                    found = Some(match ty {
                        Type::Double => f64::from_le_bytes(s),
                        Type::Sfixed64 => i64::from_le_bytes(s) as f64,
                        _ => u64::from_le_bytes(s) as f64,
                    });
                }
            }
            5 => {
                let s: [u8; 4] = take(&mut pos, 4)?.try_into().expect("4 bytes");
                if hit && numbers.len() == 1 {
                    found = Some(match ty {
                        Type::Float => f64::from(f32::from_le_bytes(s)),
                        Type::Sfixed32 => f64::from(i32::from_le_bytes(s)),
                        _ => f64::from(u32::from_le_bytes(s)),
                    });
                }
            }
            2 => {
                let n = usize::try_from(varint(b, &mut pos)?).map_err(|_| "bad length")?;
                let s = take(&mut pos, n)?;
                if hit && numbers.len() > 1 {
                    if let Some(v) = proto_value(s, &numbers[1..], ty)? {
                        found = Some(v);
                    }
                } else if hit {
                    // a packed repeated number: keep the last
                    let mut p = 0;
                    while p < s.len() {
                        found = Some(match ty {
                            Type::Double => {
                                let a: [u8; 8] =
                                    s.get(p..p + 8).ok_or("truncated")?.try_into().expect("8");
                                p += 8;
                                f64::from_le_bytes(a)
                            }
                            Type::Float => {
                                let a: [u8; 4] =
                                    s.get(p..p + 4).ok_or("truncated")?.try_into().expect("4");
                                p += 4;
                                f64::from(f32::from_le_bytes(a))
                            }
                            _ => varint(s, &mut p)? as f64,
                        });
                    }
                }
            }
            w => return Err(format!("unknown wire type {w}")),
        }
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frw_state_fields_decode_through_their_descriptor() {
        let desc = crate::proto::state_descriptor();
        let (nums, ty) = proto_path("frw.State", &desc, &["pitch_rate".to_string()]).unwrap();
        let mut values = [0.0; frw_core::channels::N_CHANNELS];
        let k = frw_core::channels::index("pitch_rate").unwrap();
        values[k] = 0.25;
        values[0] = 1.5;
        let mut wire = Vec::new();
        crate::proto::encode_record(&values, &mut wire);
        let v = proto_value(&wire, &nums, ty).unwrap().unwrap();
        assert!((v - 0.25).abs() < 1e-7);
        let (nt, tt) = proto_path("frw.State", &desc, &["t".to_string()]).unwrap();
        assert_eq!(proto_value(&wire, &nt, tt).unwrap(), Some(1.5));
        let e = proto_path("frw.State", &desc, &["pitch_rat".to_string()]).unwrap_err();
        assert!(e.contains("no field `pitch_rat`"), "{e}");
    }
}
