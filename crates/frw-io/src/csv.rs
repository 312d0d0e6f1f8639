//! CSV files: runs (header of channel names, `t` first), road profiles (`x, z`), and
//! load–deflection samples. `#` lines are comments. Readers stream line by line and
//! reject rather than guess: non-UTF-8, ragged rows, duplicate or empty column names,
//! non-numeric cells, NaN and infinities all give an error naming the line and column.

use std::fmt::Write as _;
use std::io::{BufRead, BufReader, Write};
use std::ops::ControlFlow;
use std::path::Path;

use frw_core::channels::Sink;
use frw_core::channels::{Columns, NAMES, Sample};
use frw_core::road::Profile;
use frw_core::sensors::Sensor;

use crate::atomic::{Pending, open};
use crate::error::{Error, Result};

/// Largest CSV file read (bytes).
pub const MAX_CSV_BYTES: u64 = 2 << 30;

/// Reads a numeric CSV table.
pub fn read_table(path: &Path) -> Result<Columns> {
    read_table_with(path, false)
}

/// Reads a data logger's CSV table: as [`read_table`], but an empty cell or `NaN` is a
/// missing value (NaN), for a measurement description's dropouts to handle.
pub(crate) fn read_logger_table(path: &Path) -> Result<Columns> {
    read_table_with(path, true)
}

fn read_table_with(path: &Path, missing: bool) -> Result<Columns> {
    let f = open(path)?;
    let len = f.metadata().map_err(|e| Error::io("read", path, e))?.len();
    if len > MAX_CSV_BYTES {
        return Err(Error::csv(
            path,
            0,
            format!("file is {len} bytes, over the {MAX_CSV_BYTES}-byte limit; split it"),
        ));
    }
    parse_with(BufReader::new(f), path, missing)
}

/// Parses a numeric CSV table from any buffered reader; `path` names it in errors (the
/// fuzz target's entry).
pub fn parse_table(reader: impl BufRead, path: &Path) -> Result<Columns> {
    parse_with(reader, path, false)
}

/// As [`parse_table`], empty cells read as missing (NaN): a data logger's file.
pub fn parse_logger_table(reader: impl BufRead, path: &Path) -> Result<Columns> {
    parse_with(reader, path, true)
}

fn parse_with(mut reader: impl BufRead, path: &Path, missing: bool) -> Result<Columns> {
    let mut raw = Vec::new();
    let mut table = Columns::default();
    let mut lineno = 0;
    loop {
        raw.clear();
        let n = reader
            .read_until(b'\n', &mut raw)
            .map_err(|e| Error::io("read", path, e))?;
        if n == 0 {
            break;
        }
        lineno += 1;
        let line = std::str::from_utf8(&raw)
            .map_err(|e| {
                Error::csv(
                    path,
                    lineno,
                    format!("not UTF-8 text (byte {} of the line)", e.valid_up_to() + 1),
                )
            })?
            .trim_end_matches(['\n', '\r']);
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        if table.names.is_empty() {
            for name in trimmed.split(',').map(str::trim) {
                if name.is_empty() {
                    return Err(Error::csv(path, lineno, "empty column name in the header"));
                }
                if table.names.iter().any(|n| n == name) {
                    return Err(Error::csv(
                        path,
                        lineno,
                        format!("duplicate column `{name}` in the header"),
                    ));
                }
                if name.parse::<f64>().is_ok() {
                    return Err(Error::csv(
                        path,
                        lineno,
                        format!(
                            "the first line must be a header of column names, found the number `{name}`"
                        ),
                    ));
                }
                table.names.push(name.to_string());
            }
            table.columns = vec![Vec::new(); table.names.len()];
            continue;
        }
        let mut count = 0;
        for (j, cell) in trimmed.split(',').enumerate() {
            if j >= table.names.len() {
                return Err(Error::csv(
                    path,
                    lineno,
                    format!("more than the header's {} columns", table.names.len()),
                ));
            }
            let cell = cell.trim();
            if missing && (cell.is_empty() || cell.eq_ignore_ascii_case("nan")) {
                table.columns[j].push(f64::NAN);
                count += 1;
                continue;
            }
            let v: f64 = cell.parse().map_err(|_| {
                Error::csv(
                    path,
                    lineno,
                    format!("column `{}`: `{cell}` is not a number", table.names[j]),
                )
            })?;
            if !v.is_finite() {
                return Err(Error::csv(
                    path,
                    lineno,
                    format!("column `{}`: {cell} is not a finite number", table.names[j]),
                ));
            }
            table.columns[j].push(v);
            count += 1;
        }
        if count != table.names.len() {
            return Err(Error::csv(
                path,
                lineno,
                format!(
                    "{count} values, but the header has {} columns",
                    table.names.len()
                ),
            ));
        }
    }
    if table.names.is_empty() {
        return Err(Error::csv(
            path,
            0,
            "the file is empty: expected a header line and data rows",
        ));
    }
    if table.rows() == 0 {
        return Err(Error::csv(
            path,
            0,
            "the file has a header but no data rows",
        ));
    }
    Ok(table)
}

fn require<'a>(t: &'a Columns, path: &Path, name: &str, what: &str) -> Result<&'a [f64]> {
    t.get(name).ok_or_else(|| {
        Error::csv(
            path,
            1,
            format!(
                "{what} needs a column `{name}`; found {}",
                t.names.join(", ")
            ),
        )
    })
}

/// Reads a road profile: columns `x` and `z` (m), x uniform and increasing.
pub fn read_profile(path: &Path) -> Result<Profile> {
    let t = read_table(path)?;
    let x = require(&t, path, "x", "a road profile")?;
    let z = require(&t, path, "z", "a road profile")?;
    Profile::from_samples(x, z).map_err(|e| Error::csv(path, 0, e.to_string()))
}

/// Reads load–deflection samples: columns `deflection` (m) and `load` (N).
pub fn read_load_deflection(path: &Path) -> Result<(Vec<f64>, Vec<f64>)> {
    let t = read_table(path)?;
    let x = require(&t, path, "deflection", "a load-deflection file")?.to_vec();
    let y = require(&t, path, "load", "a load-deflection file")?.to_vec();
    Ok((x, y))
}

/// Appends a float in shortest round-trip form.
pub(crate) fn push_f64(out: &mut String, v: f64) {
    if v.is_finite() {
        out.push_str(ryu::Buffer::new().format_finite(v));
    } else {
        out.push_str("null");
    }
}

/// Streams a run to CSV (all channels, dictionary order, then the virtual sensors in
/// their own units), atomically.
#[derive(Debug)]
pub struct CsvSink {
    pending: Option<Pending>,
    line: String,
    error: Option<std::io::Error>,
    sensors: Vec<Sensor>,
}

impl CsvSink {
    /// Starts `path`, writing the header; `sensors` add columns of their names.
    pub fn create(path: &Path, sensors: &[Sensor]) -> Result<Self> {
        let mut pending = Pending::create(path)?;
        let mut header = NAMES.join(",");
        for s in sensors {
            header.push(',');
            header.push_str(&s.name);
        }
        writeln!(pending.writer(), "{header}").map_err(|e| Error::io("write", path, e))?;
        Ok(CsvSink {
            pending: Some(pending),
            line: String::with_capacity(1024),
            error: None,
            sensors: sensors.to_vec(),
        })
    }

    /// Renames the file into place, or reports the first write error.
    pub fn finish(mut self, path: &Path) -> Result<()> {
        if let Some(e) = self.error.take() {
            return Err(Error::io("write", path, e));
        }
        self.pending.take().map_or(Ok(()), Pending::commit)
    }
}

impl Sink for CsvSink {
    fn record(&mut self, s: &Sample) -> ControlFlow<()> {
        self.line.clear();
        for (i, v) in s.values().into_iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            push_f64(&mut self.line, v);
        }
        for sensor in &self.sensors {
            self.line.push(',');
            push_f64(&mut self.line, sensor.raw_of(s));
        }
        self.line.push('\n');
        let Some(p) = self.pending.as_mut() else {
            return ControlFlow::Break(());
        };
        if let Err(e) = p.writer().write_all(self.line.as_bytes()) {
            self.error = Some(e);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    }
}

/// Writes a table as CSV atomically (for `frw road`, `frw spectra`, reports).
pub fn write_table(path: &Path, names: &[&str], columns: &[&[f64]]) -> Result<()> {
    crate::atomic::write_atomic(path, |w| {
        writeln!(w, "{}", names.join(","))?;
        let rows = columns.first().map_or(0, |c| c.len());
        let mut line = String::new();
        for r in 0..rows {
            line.clear();
            for (j, c) in columns.iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                push_f64(&mut line, c[r]);
            }
            let _ = writeln!(line);
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(text: &[u8]) -> (tempfile::TempDir, std::path::PathBuf) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.csv");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    #[test]
    fn reads_comments_and_columns() {
        let (_d, p) = with(b"# synthetic\nx,z\n0,0.1\n0.5,-0.2\n");
        let t = read_table(&p).unwrap();
        assert_eq!(t.names, ["x", "z"]);
        assert_eq!(t.get("z").unwrap(), [0.1, -0.2]);
        let prof = read_profile(&p).unwrap();
        assert_eq!(prof.x_end(), 0.5);
    }

    #[test]
    fn rejects_bad_files_with_line_numbers() {
        for (text, needle) in [
            (&b"x,z\n0,1\n1,NaN\n"[..], "line 3"),
            (b"x,z\n0,1\n1\n", "line 3"),
            (b"x,x\n0,1\n", "duplicate"),
            (b"x,z\n0,abc\n", "not a number"),
            (b"x,z\n0,1,2\n", "more than"),
            (b"", "empty"),
            (b"x,z\n", "no data"),
            (b"x,z\n0,\xff\n", "UTF-8"),
            (b"1,2\n3,4\n", "header"),
            (b"x,z\n0,inf\n", "finite"),
        ] {
            let (_d, p) = with(text);
            let e = read_table(&p).unwrap_err().to_string();
            assert!(e.contains(needle), "{needle}: {e}");
        }
        let (_d, p) = with(b"a,b\n0,1\n");
        assert!(
            read_profile(&p)
                .unwrap_err()
                .to_string()
                .contains("column `x`")
        );
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let e = read_table(Path::new("/nonexistent/x.csv")).unwrap_err();
        assert!(e.is_io() && e.to_string().contains("/nonexistent/x.csv"));
    }
}
