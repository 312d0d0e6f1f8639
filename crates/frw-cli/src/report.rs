//! `--report DIR`: the plots a ride engineer would otherwise make by hand (time histories
//! and PSDs of hull, suspension and wheel channels, runs overlaid, like the paper's
//! Figs. 7–12; the road and its PSD against the class line), and an index page.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use frw_core::channels::{Channels, unit};
use frw_core::comfort::Comfort;
use frw_core::metrics::{ChannelStats, ComparisonRow, TABLE5, TABLE6, TABLE7, paper_label};
use frw_core::road::iso_psd;
use frw_core::simulate::Simulation;
use frw_core::spectra::welch;

use crate::plot::{Frame, Series, svg};
use crate::tables;

/// The tables shown on the index page.
#[derive(Debug)]
pub enum Tables<'a> {
    /// One run.
    Run(&'a [ChannelStats]),
    /// A comparison (rows, name of A, name of B).
    Compare(&'a [ComparisonRow], &'a str, &'a str),
}

fn write_file(dir: &Path, name: &str, text: &str) -> Result<()> {
    frw_io::atomic::write_atomic(&dir.join(name), |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

/// Writes the report; returns the index page's path.
pub fn write(
    dir: &Path,
    runs: &[(&str, &Channels)],
    sim: &Simulation,
    gd_n0: Option<f64>,
    tables_: &Tables,
    comfort: &[(String, Comfort)],
) -> Result<PathBuf> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating report directory {}", dir.display()))?;
    let mut md = String::from("# frw report\n\n");
    let fs = sim.output_rate();
    let names: Vec<&str> = TABLE5
        .iter()
        .chain(TABLE6.iter())
        .chain(TABLE7.iter())
        .copied()
        .collect();
    md.push_str("## Tables 5–7\n\n```text\n");
    md.push_str(&match tables_ {
        Tables::Run(s) => tables::run_tables(s),
        Tables::Compare(rows, a, b) => tables::compare_tables(rows, a, b),
    });
    md.push_str("```\n\n```text\n");
    md.push_str(&tables::comfort_table(comfort));
    md.push_str("```\n\n## Time histories and PSDs\n\n");
    for name in &names {
        let label = paper_label(name).unwrap_or_default();
        let u = unit(name);
        let series: Vec<Series> = runs
            .iter()
            .filter_map(|(run, ch)| {
                Some(Series {
                    label: run.to_string(),
                    x: ch.get("t")?,
                    y: ch.get(name)?,
                })
            })
            .collect();
        let time = Frame {
            title: format!("{label}: {name}"),
            xlabel: "t (s)".into(),
            ylabel: format!("{name} ({u})"),
            logx: false,
            logy: false,
        };
        write_file(dir, &format!("{name}_time.svg"), &svg(&time, &series))?;
        let psds: Vec<(String, Vec<f64>, Vec<f64>)> = runs
            .iter()
            .filter_map(|(run, ch)| {
                let x = ch.get(name)?;
                let n = ((8.0 * fs) as usize).next_power_of_two().min(x.len());
                let w = welch(x, fs, n).ok()?;
                Some((run.to_string(), w.f, w.p))
            })
            .collect();
        let series: Vec<Series> = psds
            .iter()
            .map(|(l, f, p)| Series {
                label: l.clone(),
                x: &f[1..],
                y: &p[1..],
            })
            .collect();
        let psd = Frame {
            title: format!("PSD of {name}"),
            xlabel: "f (Hz)".into(),
            ylabel: format!("PSD ({u}^2/Hz)"),
            logx: true,
            logy: true,
        };
        write_file(dir, &format!("{name}_psd.svg"), &svg(&psd, &series))?;
        md.push_str(&format!("### {label} ({name})\n\n![{name} time]({name}_time.svg)\n![{name} PSD]({name}_psd.svg)\n\n"));
    }
    let road = &sim.road;
    let x: Vec<f64> = (0..road.z().len())
        .map(|k| road.x_start() + k as f64 * road.dx())
        .collect();
    let prof = Frame {
        title: "road profile".into(),
        xlabel: "x (m)".into(),
        ylabel: "z (m)".into(),
        logx: false,
        logy: false,
    };
    write_file(
        dir,
        "road_profile.svg",
        &svg(
            &prof,
            &[Series {
                label: "z(x)".into(),
                x: &x,
                y: road.z(),
            }],
        ),
    )?;
    let n = ((100.0 / road.dx()) as usize).min(road.z().len());
    let w = welch(road.z(), 1.0 / road.dx(), n)?;
    let target: Vec<f64> =
        w.f.iter()
            .map(|&nk| {
                gd_n0.map_or(
                    f64::NAN,
                    |g| if nk > 0.0 { iso_psd(g, nk) } else { f64::NAN },
                )
            })
            .collect();
    let mut series = vec![Series {
        label: "Welch".into(),
        x: &w.f[1..],
        y: &w.p[1..],
    }];
    if gd_n0.is_some() {
        series.push(Series {
            label: "Gd(n) class".into(),
            x: &w.f[1..],
            y: &target[1..],
        });
    }
    let rp = Frame {
        title: "road PSD".into(),
        xlabel: "n (cycles/m)".into(),
        ylabel: "Gd (m^3)".into(),
        logx: true,
        logy: true,
    };
    write_file(dir, "road_psd.svg", &svg(&rp, &series))?;
    md.push_str("## Road\n\n![road profile](road_profile.svg)\n![road PSD](road_psd.svg)\n");
    let index = dir.join("index.md");
    write_file(dir, "index.md", &md)?;
    Ok(index)
}
