//! Reading logs back: frw's MCAP logs (hardened against damaged files: every length
//! checked before the mcap crate allocates by it, CRCs validated) and CSV runs.

use std::collections::BTreeMap;
use std::path::Path;

use frw_core::channels::{Columns, NAMES};
use frw_core::vehicle::STATIONS;

use super::{Encoding, STATE_TOPIC};
use crate::error::{Error, Result};
use crate::proto;

/// A log read back: channels present (dictionary order, `t` first) and metadata records.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Log {
    /// The channels.
    pub channels: Columns,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl Log {
    /// The static wheel loads (N) and deflections (m) the log's run started from, station
    /// by station: `None` for a log without them (a CSV), an error for a damaged record.
    pub fn static_loads(&self, path: &Path) -> Result<Option<StaticState>> {
        let Some(rec) = self.metadata.get(super::STATIC_LOADS) else {
            return Ok(None);
        };
        let mut out: StaticState = ([0.0; STATIONS], [0.0; STATIONS]);
        for i in 0..STATIONS {
            let (load, deflection) = super::static_keys(i);
            for (key, slot) in [(load, &mut out.0[i]), (deflection, &mut out.1[i])] {
                *slot = rec
                    .get(&key)
                    .and_then(|v| v.parse::<f64>().ok())
                    .ok_or_else(|| {
                        Error::mcap(
                            path,
                            format!("the {} record has no number `{key}`", super::STATIC_LOADS),
                        )
                    })?;
            }
        }
        Ok(Some(out))
    }
}

/// Static wheel loads (N) and deflections (m), station by station.
pub type StaticState = ([f64; STATIONS], [f64; STATIONS]);

/// Whether `path` names an MCAP file (by its extension, in any case).
pub fn is_mcap(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// Largest uncompressed chunk accepted when reading (bytes); frw writes 1 MiB chunks.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// Largest MCAP file read (bytes).
pub const MAX_MCAP_BYTES: u64 = 4 << 30;

/// Reads an frw MCAP log (CRCs checked): the dictionary channels from `/state`, and the
/// metadata records.
pub(crate) fn read_mcap(path: &Path) -> Result<Log> {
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
    let ch = &mut log.channels;
    for name in NAMES {
        if let Some(c) = cols.remove(name) {
            ch.names.push(name.to_string());
            ch.columns.push(c);
        }
    }
    if ch.names.first().map(String::as_str) != Some("t") {
        return Err(Error::mcap(
            path,
            "no /state messages: this is not an frw log",
        ));
    }
    let n = ch.columns[0].len();
    if let Some((name, c)) = ch.names.iter().zip(&ch.columns).find(|(_, c)| c.len() != n) {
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
    if is_mcap(path) {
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
        channels: t,
        metadata: BTreeMap::new(),
    })
}
