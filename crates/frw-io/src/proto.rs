//! frw's own messages in protobuf: flat records of numbers, small and cheap to write.
//!
//! A record's field 1 is `t` (`double`, s) and fields 2.. are its channels in order
//! (`float`). Message `frw.State` (`/state`) has the dictionary channels in [`NAMES`]
//! order (SI units), so field numbers follow the CSV columns; `frw.Sensors` and the
//! diagnosis log's records have their own lists. Every field is written in every
//! message, zeros included, which keeps the messages one length. The schema record
//! holds the `FileDescriptorSet` that Foxglove and the `mcap-protobuf-support` decoder
//! build the message type from.

use frw_core::channels::N_CHANNELS;
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

/// Fully qualified name of the message (the MCAP schema name).
pub const STATE_MESSAGE: &str = "frw.State";

/// Protobuf wire types used here.
const FIXED64: u8 = 1;
const FIXED32: u8 = 5;

/// The serialized `FileDescriptorSet` of `frw/state.proto` (the logs build theirs with
/// their sensors' fields; the tests read this one).
#[cfg(test)]
pub(crate) fn state_descriptor() -> Vec<u8> {
    record_descriptor(STATE_MESSAGE, &frw_core::channels::NAMES)
}

/// The serialized `FileDescriptorSet` of record `frw.<name>` (`full_name` =
/// `frw.<name>`) with `fields` (`t` first, then the channels), in `frw/<name>.proto`.
/// Field names must be protobuf identifiers (letters, digits and `_`), as channel and
/// sensor names are.
pub(crate) fn record_descriptor(full_name: &str, fields: &[&str]) -> Vec<u8> {
    let name = full_name.strip_prefix("frw.").unwrap_or(full_name);
    let field = |k: usize, name: &str| FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(k as i32 + 1),
        label: Some(Label::Optional as i32),
        r#type: Some(if k == 0 { Type::Double } else { Type::Float } as i32),
        json_name: Some(name.to_string()),
        ..Default::default()
    };
    let file = FileDescriptorProto {
        name: Some(format!("frw/{}.proto", name.to_lowercase())),
        package: Some("frw".into()),
        message_type: vec![DescriptorProto {
            name: Some(name.into()),
            field: fields
                .iter()
                .enumerate()
                .map(|(k, n)| field(k, n))
                .collect(),
            ..Default::default()
        }],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// Appends a varint.
fn push_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Appends the wire form of one record (values in its fields' order: `frw.State`'s are
/// in [`NAMES`] order).
pub(crate) fn encode_record(values: &[f64], out: &mut Vec<u8>) {
    for (k, &v) in values.iter().enumerate() {
        let number = k as u64 + 1;
        if k == 0 {
            push_varint(out, number << 3 | u64::from(FIXED64));
            out.extend_from_slice(&v.to_le_bytes());
        } else {
            push_varint(out, number << 3 | u64::from(FIXED32));
            out.extend_from_slice(&(v as f32).to_le_bytes());
        }
    }
}

/// The next `n` bytes of field `number`.
fn take<'a>(bytes: &mut &'a [u8], n: usize, number: u64) -> Result<&'a [u8], String> {
    if bytes.len() < n {
        return Err(format!("field {number} runs past the end of the message"));
    }
    let (head, rest) = bytes.split_at(n);
    *bytes = rest;
    Ok(head)
}

/// Decodes one `frw.State`: `(channel index in NAMES, value)` for every field present.
/// Unknown field numbers are skipped, as protobuf requires; a damaged message is an error.
pub fn decode_state(mut bytes: &[u8]) -> Result<Vec<(usize, f64)>, String> {
    let mut fields = Vec::with_capacity(N_CHANNELS);
    while !bytes.is_empty() {
        let key = prost::encoding::decode_varint(&mut bytes)
            .map_err(|e| format!("a damaged field key: {e}"))?;
        let (number, wire) = (key >> 3, (key & 7) as u8);
        let index = usize::try_from(number)
            .ok()
            .and_then(|n| n.checked_sub(1))
            .filter(|&i| i < N_CHANNELS);
        match wire {
            FIXED64 => {
                let b = take(&mut bytes, 8, number)?;
                let v = f64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
                if let Some(i) = index {
                    fields.push((i, v));
                }
            }
            FIXED32 => {
                let b = take(&mut bytes, 4, number)?;
                let v = f32::from_le_bytes(b.try_into().unwrap_or([0; 4]));
                if let Some(i) = index {
                    fields.push((i, f64::from(v)));
                }
            }
            0 => {
                prost::encoding::decode_varint(&mut bytes)
                    .map_err(|e| format!("field {number}: {e}"))?;
            }
            2 => {
                let n = prost::encoding::decode_varint(&mut bytes)
                    .map_err(|e| format!("field {number}: {e}"))?;
                take(&mut bytes, usize::try_from(n).unwrap_or(usize::MAX), number)?;
            }
            w => {
                return Err(format!(
                    "field {number} has wire type {w}, which frw.State never uses"
                ));
            }
        }
    }
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;
    use frw_core::channels::NAMES;

    #[test]
    fn the_descriptor_names_every_channel_in_order() {
        let set = FileDescriptorSet::decode(state_descriptor().as_slice()).unwrap();
        let msg = &set.file[0].message_type[0];
        assert_eq!(
            format!("{}.{}", set.file[0].package(), msg.name()),
            STATE_MESSAGE
        );
        let names: Vec<&str> = msg.field.iter().map(|f| f.name()).collect();
        assert_eq!(names, NAMES);
        assert_eq!(msg.field[0].r#type(), Type::Double);
        assert!(msg.field[1..].iter().all(|f| f.r#type() == Type::Float));
        assert!(
            msg.field
                .iter()
                .enumerate()
                .all(|(k, f)| f.number() == k as i32 + 1)
        );
    }

    #[test]
    fn a_message_decodes_to_the_values_it_was_made_from() {
        let mut values = [0.0; N_CHANNELS];
        for (k, v) in values.iter_mut().enumerate() {
            *v = (k as f64 - 20.0) * 1.234_567_89e-3 + if k == 0 { 1e3 } else { 0.0 };
        }
        let mut wire = Vec::new();
        encode_record(&values, &mut wire);
        // Tags: fields 1..=15 take one byte, 16..=42 two.
        assert_eq!(N_CHANNELS, 42);
        assert_eq!(wire.len(), 1 + 8 + 14 * 5 + 27 * 6);
        let back = decode_state(&wire).unwrap();
        assert_eq!(back.len(), N_CHANNELS);
        for (i, v) in back {
            let want = if i == 0 {
                values[0]
            } else {
                f64::from(values[i] as f32)
            };
            assert_eq!(v, want, "{}", NAMES[i]);
        }
        assert!(decode_state(&wire[..wire.len() - 1]).is_err());
        assert!(decode_state(&[0x0b]).is_err()); // wire type 3
    }
}
