//! Running a grid as a stream: points go to the worker threads in grid order, eight
//! consecutive ones at a time (those that share a road run in one ensemble), and each
//! row is handed on as soon as it and every row before it are done, so memory stays flat
//! in the number of points. The CSV of rows is written the same way.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use frw_core::ensemble::WIDE as CHUNK;

use super::{Grid, SweepRow};
use crate::error::Result;
use crate::run::run_batch;
use crate::stats_in_order;
use frw_io::atomic::Pending;
use frw_io::scenario_file::ScenarioFile;

/// One point of a grid, ready to run anywhere (a worker thread, another process): its
/// index, its coordinates and its validated scenario.
#[derive(Debug, Clone)]
pub struct SweepPoint {
    /// Point index in the grid.
    pub index: usize,
    /// Axis values by dotted key.
    pub coordinates: BTreeMap<String, toml::Value>,
    /// The point's scenario.
    pub scenario: ScenarioFile,
}

/// Runs `points` ([`run_batch`]: those on one road together) into their rows.
pub fn run_rows(points: &[SweepPoint]) -> Vec<Result<SweepRow>> {
    let files: Vec<ScenarioFile> = points.iter().map(|p| p.scenario.clone()).collect();
    run_batch(&files)
        .figures
        .into_iter()
        .zip(points)
        .map(|(f, p)| {
            Ok(SweepRow {
                index: p.index,
                coordinates: p.coordinates.clone(),
                figures: f?,
            })
        })
        .collect()
}

impl Grid {
    /// Point `i`, ready to run ([`run_rows`]).
    pub fn sweep_point(&self, i: usize) -> Result<SweepPoint> {
        Ok(SweepPoint {
            index: i,
            coordinates: self.coordinates(i).into_iter().collect(),
            scenario: self.point(i)?,
        })
    }

    /// Runs points `indices` ([`run_rows`]; a point that does not validate is its error).
    pub fn run_points(&self, indices: &[usize]) -> Vec<Result<SweepRow>> {
        let points: Vec<Result<SweepPoint>> =
            indices.iter().map(|&i| self.sweep_point(i)).collect();
        let ok: Vec<SweepPoint> = points
            .iter()
            .filter_map(|p| p.as_ref().ok().cloned())
            .collect();
        let mut rows = run_rows(&ok).into_iter();
        points
            .into_iter()
            .map(|p| p.and_then(|_| rows.next().expect("one row per point")))
            .collect()
    }

    /// Runs every point on `threads` threads and hands each row to `row` in grid order,
    /// as soon as it and every row before it are done; `done` is told of every point
    /// finished (for a progress bar). Stops at the first error, in grid order, or the
    /// first error of `row`.
    pub fn stream(
        &self,
        threads: usize,
        done: &(dyn Fn() + Sync),
        row: &mut dyn FnMut(SweepRow) -> Result<()>,
    ) -> Result<()> {
        let n = self.len();
        let chunks = n.div_ceil(CHUNK);
        let next = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        let (tx, rx) = mpsc::channel::<(usize, Vec<Result<SweepRow>>)>();
        std::thread::scope(|s| {
            for _ in 0..threads.max(1) {
                let tx = tx.clone();
                let (next, stop) = (&next, &stop);
                s.spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        let c = next.fetch_add(1, Ordering::Relaxed);
                        if c >= chunks {
                            break;
                        }
                        let indices: Vec<usize> = (c * CHUNK..((c + 1) * CHUNK).min(n)).collect();
                        let rows = self.run_points(&indices);
                        for _ in &rows {
                            done();
                        }
                        if tx.send((c, rows)).is_err() {
                            break;
                        }
                    }
                });
            }
            drop(tx);
            // rows that finished before an earlier one, held until it is written
            let mut early: BTreeMap<usize, Vec<Result<SweepRow>>> = BTreeMap::new();
            let mut want = 0;
            let mut outcome = Ok(());
            for (c, rows) in rx {
                early.insert(c, rows);
                while let Some(rows) = early.remove(&want) {
                    want += 1;
                    for r in rows {
                        if let Err(e) = r.and_then(&mut *row) {
                            stop.store(true, Ordering::Relaxed);
                            outcome = Err(e);
                            break;
                        }
                    }
                    if outcome.is_err() {
                        break;
                    }
                }
                if outcome.is_err() {
                    break;
                }
            }
            stop.store(true, Ordering::Relaxed);
            outcome
        })
    }
}

/// The results CSV of a sweep, written row by row: `index`, the axes, `{channel}.max`
/// and `.rms` of every channel, then a_w, VDV, MTVV and the absorbed power at the centre
/// of mass and the seat. It appears under its name only once [`SweepCsv::finish`]ed.
#[derive(Debug)]
pub struct SweepCsv {
    file: Pending,
    keys: Vec<String>,
    header: bool,
}

impl SweepCsv {
    /// Starts the CSV of `grid`'s rows at `path`.
    pub fn create(path: &Path, grid: &Grid) -> Result<Self> {
        Ok(SweepCsv {
            file: Pending::create(path)?,
            keys: grid.axes.iter().map(|a| a.key.clone()).collect(),
            header: false,
        })
    }

    /// Writes one row (the header before the first).
    pub fn write(&mut self, r: &SweepRow) -> Result<()> {
        let stats = stats_in_order(&r.figures.metrics);
        let mut line: Vec<String> = vec![];
        if !self.header {
            let mut header: Vec<String> = vec!["index".into()];
            header.extend(self.keys.iter().cloned());
            header.extend(
                stats
                    .iter()
                    .flat_map(|s| [format!("{}.max", s.name), format!("{}.rms", s.name)]),
            );
            for pos in ["cg", "seat"] {
                for v in ["a_w", "vdv", "mtvv", "absorbed_power"] {
                    header.push(format!("{pos}.{v}"));
                }
            }
            line.push(header.join(","));
            self.header = true;
        }
        let mut cells = vec![r.index.to_string()];
        cells.extend(self.keys.iter().map(|k| cell(&r.coordinates[k])));
        cells.extend(
            stats
                .iter()
                .flat_map(|s| [s.max_abs.to_string(), s.rms.to_string()]),
        );
        let c = &r.figures.comfort;
        for c in [&c.cg, &c.seat] {
            cells.extend([c.a_w, c.vdv, c.mtvv, c.absorbed_power].map(|v| v.to_string()));
        }
        line.push(cells.join(","));
        let path = self.file_path();
        writeln!(self.file.writer(), "{}", line.join("\n"))
            .map_err(|e| frw_io::Error::io("write", &path, e).into())
    }

    fn file_path(&self) -> std::path::PathBuf {
        self.file.path().to_path_buf()
    }

    /// Puts the file in place.
    pub fn finish(self) -> Result<()> {
        Ok(self.file.commit()?)
    }
}

/// A coordinate as a CSV cell (strings without quotes).
pub fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}
