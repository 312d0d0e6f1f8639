//! `frw sweep`: a grid of runs on every core ([`frw_ops::sweep::Grid::stream`]), each row
//! printed and written as soon as it is done, with a progress bar, and the ride- and
//! shock-limited speeds (computed by [`Sweep::limits`]; rendered here).

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use frw_ops::sweep::{Crossing, LimitRow, Sweep, SweepRequest, SweepRow, as_f64, cell};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::plot::{Frame, Series, svg};

/// "key=value key=value" of the non-speed coordinates of a group.
fn group_label(g: &BTreeMap<String, toml::Value>) -> String {
    g.iter()
        .map(|(k, v)| format!("{k}={}", cell(v)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// "a_w at the seat", "absorbed power at the seat", "shock, half_round 0.203 m at 20 m".
fn limit_label(l: &LimitRow) -> String {
    match &l.obstacle {
        Some(o) => format!("shock, {} {:.3} m at {} m", o.shape, o.size, o.at),
        None => format!("{} at the {}", l.criterion.replace('_', " "), l.position),
    }
}

fn crossing_text(c: Crossing) -> String {
    match c {
        Crossing::At(s) => format!("{s:.2} m/s"),
        Crossing::BelowRange => "below the slowest swept speed".into(),
        Crossing::NotReached => "not reached at the fastest swept speed".into(),
    }
}

fn write_report(
    dir: &Path,
    sweep: &Sweep,
    rows: &[SweepRow],
    limits: &[LimitRow],
) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let position = sweep
        .ride_limit
        .as_ref()
        .map_or("seat", |r| r.position.as_str());
    let mut groups: BTreeMap<String, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for r in rows {
        let mut g = r.coordinates.clone();
        let Some(speed) = g.remove("run.speed").as_ref().and_then(as_f64) else {
            continue;
        };
        let label = group_label(&g);
        let e = groups
            .entry(if label.is_empty() {
                "a_w".into()
            } else {
                label
            })
            .or_default();
        e.0.push(speed);
        let c = &r.figures.comfort;
        e.1.push(if position == "cg" {
            c.cg.a_w
        } else {
            c.seat.a_w
        });
    }
    for (s, a) in groups.values_mut() {
        let mut idx: Vec<usize> = (0..s.len()).collect();
        idx.sort_by(|&i, &j| s[i].total_cmp(&s[j]));
        (*s, *a) = (
            idx.iter().map(|&i| s[i]).collect(),
            idx.iter().map(|&i| a[i]).collect(),
        );
    }
    let series: Vec<Series> = groups
        .iter()
        .map(|(l, (s, a))| Series {
            label: l.clone(),
            x: s,
            y: a,
        })
        .collect();
    let frame = Frame {
        title: format!("ISO 2631-1 a_w at the {position} against speed"),
        xlabel: "speed (m/s)".into(),
        ylabel: "a_w (m/s^2)".into(),
        logx: false,
        logy: false,
    };
    frw_io::atomic::write_atomic(&dir.join("a_w_vs_speed.svg"), |w| {
        w.write_all(svg(&frame, &series).as_bytes())
    })?;
    let mut md = format!(
        "# frw sweep: {}\n\n{} runs over {}\n\n![a_w against speed](a_w_vs_speed.svg)\n\n",
        sweep.path.display(),
        rows.len(),
        sweep
            .grid
            .axes
            .iter()
            .map(|a| a.key.as_str())
            .collect::<Vec<_>>()
            .join(" × ")
    );
    for (criterion, file, title, unit) in [
        (
            "absorbed_power",
            "absorbed_power_vs_speed.svg",
            "absorbed power",
            "W",
        ),
        ("shock", "shock_vs_speed.svg", "shock peak at the seat", "g"),
    ] {
        let rows: Vec<&LimitRow> = limits.iter().filter(|l| l.criterion == criterion).collect();
        if rows.is_empty() {
            continue;
        }
        let lo = rows
            .iter()
            .flat_map(|l| l.speeds.first())
            .fold(f64::INFINITY, |a, &b| a.min(b));
        let hi = rows
            .iter()
            .flat_map(|l| l.speeds.last())
            .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        let line = [lo, hi];
        let level = [rows[0].limit; 2];
        let mut series: Vec<Series> = rows
            .iter()
            .map(|l| Series {
                label: limit_label(l),
                x: &l.speeds,
                y: &l.values,
            })
            .collect();
        series.push(Series {
            label: format!("limit {} {unit}", rows[0].limit),
            x: &line,
            y: &level,
        });
        let frame = Frame {
            title: format!("{title} against speed"),
            xlabel: "speed (m/s)".into(),
            ylabel: format!("{title} ({unit})"),
            logx: false,
            logy: false,
        };
        frw_io::atomic::write_atomic(&dir.join(file), |w| {
            w.write_all(svg(&frame, &series).as_bytes())
        })?;
        md.push_str(&format!("![{title} against speed]({file})\n\n"));
    }
    if !limits.is_empty() {
        md.push_str(
            "## Limited speeds\n\n| group | criterion | limit | speed (m/s) |\n|---|---|---|---|\n",
        );
        for l in limits {
            md.push_str(&format!(
                "| {} | {} | {} {} | {} |\n",
                group_label(&l.group),
                limit_label(l),
                l.limit,
                l.unit,
                crossing_text(l.speed)
            ));
        }
    }
    let index = dir.join("index.md");
    frw_io::atomic::write_atomic(&index, |w| w.write_all(md.as_bytes()))?;
    Ok(index)
}

/// How `frw sweep` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// A table, row by row as they finish.
    Text,
    /// One JSON object with every row (held until the end).
    Json,
    /// One JSON line per row as it finishes, then one with the summary.
    JsonLines,
}

/// `frw sweep`: the library runs the request; rows are printed as they come (a table or
/// JSON lines), the HTML report is written from the kept rows, then the summary.
pub fn run(req: SweepRequest, report: Option<PathBuf>, form: Form) -> Result<()> {
    let req = SweepRequest {
        rows: form == Form::Json,
        keep: report.is_some(),
        ..req
    };
    let sweep = Sweep::load(&req.sweep)?;
    let grid = &sweep.grid;
    let n = grid.len();
    let threads = req.threads();
    let bar = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("sweep [{bar:40}] {pos}/{len} runs, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let keys: Vec<&str> = grid.axes.iter().map(|a| a.key.as_str()).collect();
    if form == Form::Text {
        println!(
            "{}: {n} runs on {threads} thread{}",
            req.sweep.display(),
            if threads == 1 { "" } else { "s" }
        );
        println!(
            "  {}  {:>10} {:>10} {:>10}",
            keys.iter()
                .map(|k| format!("{k:>w$}", w = column_width(k)))
                .collect::<Vec<_>>()
                .join("  "),
            "BA RMS",
            "a_w cg",
            "a_w seat"
        );
    }
    let stdout = std::io::stdout();
    let mut swept = frw_ops::sweep::sweep(&req, &sweep, &|| bar.inc(1), &mut |r: &SweepRow| {
        match form {
            Form::JsonLines => {
                let line = serde_json::json!({ "row": serde_json::to_value(r).map_err(io_error)? });
                writeln!(stdout.lock(), "{line}")
                    .map_err(|e| frw_io::Error::io("write", Path::new("<stdout>"), e))?;
            }
            Form::Text => bar.suspend(|| print_row(&keys, r)),
            Form::Json => {}
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    swept.report.report = report
        .as_deref()
        .map(|d| write_report(d, &sweep, swept.rows(), &swept.report.limits))
        .transpose()?;
    let r = &swept.report;
    match form {
        Form::Json => return crate::tables::print_json(r),
        Form::JsonLines => {
            let mut v = serde_json::to_value(r)?;
            if let Some(o) = v.as_object_mut() {
                o.remove("rows");
            }
            println!("{}", serde_json::json!({ "summary": v }));
            return Ok(());
        }
        Form::Text => {}
    }
    println!("{n} runs in {:.2} s", r.elapsed_s);
    if !r.limits.is_empty() {
        println!("\nlimited speeds:");
        for l in &r.limits {
            println!(
                "  {:<30} {:<34} {:>6} {:<5}: {}",
                group_label(&l.group),
                limit_label(l),
                l.limit,
                l.unit,
                crossing_text(l.speed)
            );
        }
    }
    if let Some(p) = &r.output {
        println!("results: {}", p.display());
    }
    if let Some(p) = &r.report {
        println!("report: {}", p.display());
    }
    Ok(())
}

fn io_error(e: serde_json::Error) -> frw_ops::Error {
    frw_ops::Error::Input(format!("a sweep row could not be written as JSON: {e}"))
}

/// The width of a coordinate's column in the text table: its key's, at least 10.
fn column_width(key: &str) -> usize {
    key.chars().count().max(10)
}

/// A coordinate as the text table shows it: numbers to 6 significant digits (the CSV and
/// JSON keep every digit), anything else as written.
fn short_cell(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) if x.is_finite() && *x != 0.0 => {
            let decimals = (5 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
            let s = format!("{x:.decimals$}");
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            }
        }
        other => cell(other),
    }
}

/// One row of the text table.
fn print_row(keys: &[&str], r: &SweepRow) {
    let ba = r
        .figures
        .metrics
        .get("body_acc")
        .map_or(f64::NAN, |s| s.rms);
    println!(
        "  {}  {:>10.4} {:>10.4} {:>10.4}",
        keys.iter()
            .map(|k| format!(
                "{:>w$}",
                short_cell(&r.coordinates[*k]),
                w = column_width(k)
            ))
            .collect::<Vec<_>>()
            .join("  "),
        ba,
        r.figures.comfort.cg.a_w,
        r.figures.comfort.seat.a_w
    );
}
