//! `frw design`: the Pareto front of a design file ([`frw_ops::design::design`]),
//! rendered: tables on stdout, the front as SVG beside its CSV and scenarios, a progress
//! bar per stage, and Ctrl-C stopping the search with the front so far kept.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result};
use frw_ops::design::{DesignReport, DesignRequest, DesignRow, Method, design};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use signal_hook::consts::SIGINT;

use crate::plot::{Frame, Series, scatter};

/// The arguments of `frw design`.
#[derive(Debug, clap::Args)]
pub struct DesignArgs {
    /// The design file (TOML: [design], [variables], [[mission]], [shock], [constraints]).
    pub design: PathBuf,
    /// Write the front (front.csv, front.svg) and each front design's scenario here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// How the front is searched: `swarm` (argmin's particle swarm) or `grid` (a grid
    /// of the same budget, the baseline).
    #[arg(long, default_value = "swarm", value_parser = ["swarm", "grid"])]
    pub search: String,
    /// Also run the grid search of the same budget and compare the fronts.
    #[arg(long)]
    pub grid: bool,
}

/// Runs `frw design`.
pub fn run(a: DesignArgs, json: bool) -> Result<()> {
    // Set by Ctrl-C: the search stops after its running generation; a second Ctrl-C
    // exits at once (code 1). Were the handlers not installed, Ctrl-C keeps its default.
    let stop = Arc::new(AtomicBool::new(false));
    let _ = signal_hook::flag::register_conditional_shutdown(SIGINT, 1, Arc::clone(&stop))
        .and_then(|_| signal_hook::flag::register(SIGINT, Arc::clone(&stop)));
    let bar: Mutex<Option<(String, ProgressBar)>> = Mutex::new(None);
    let show = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let progress = |stage: &str, done: usize, total: usize| {
        if !show {
            return;
        }
        let mut b = bar
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if b.as_ref().is_none_or(|(s, _)| s != stage) {
            if let Some((_, old)) = b.take() {
                old.finish_and_clear();
            }
            let p = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            p.set_style(
                ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} designs, eta {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            p.set_message(stage.to_string());
            *b = Some((stage.to_string(), p));
        }
        if let Some((_, p)) = b.as_ref() {
            p.set_position(done as u64);
        }
    };
    let req = DesignRequest {
        design: a.design,
        out: a.out.clone(),
        search: if a.search == "grid" {
            Method::Grid
        } else {
            Method::Swarm
        },
        grid: a.grid,
    };
    let mut report = design(&req, &progress, &stop)?;
    if let Some((_, p)) = bar
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take()
    {
        p.finish_and_clear();
    }
    if let Some(dir) = &a.out {
        let path = dir.join("front.svg");
        std::fs::write(&path, front_svg(&report))
            .with_context(|| format!("writing {}", path.display()))?;
        report.outputs.push(path);
    }
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", text(&report));
    }
    Ok(())
}

fn obj(r: &DesignRow, name: &str) -> f64 {
    r.objectives.get(name).copied().unwrap_or(f64::NAN)
}

/// The front of the first two objectives (the second across, the first up), with the
/// bundled design and the paper's wheels marked.
fn front_svg(r: &DesignReport) -> String {
    let [(a, ua), (b, ub)] =
        [0, 1].map(|k| (r.objectives[k][0].as_str(), r.objectives[k][1].as_str()));
    let xs: Vec<f64> = r.front.iter().map(|d| obj(d, b)).collect();
    let ys: Vec<f64> = r.front.iter().map(|d| obj(d, a)).collect();
    let short = [
        "bundled design",
        "paper linear wheel",
        "paper quadratic wheel",
    ];
    let marks: Vec<(Vec<f64>, Vec<f64>)> = r
        .marks
        .iter()
        .map(|m| (vec![obj(&m.design, b)], vec![obj(&m.design, a)]))
        .collect();
    let mut series = vec![Series {
        label: format!("front ({} designs)", r.front.len()),
        x: &xs,
        y: &ys,
    }];
    for (k, (x, y)) in marks.iter().enumerate() {
        series.push(Series {
            label: short.get(k).map_or("mark", |s| s).to_string(),
            x,
            y,
        });
    }
    scatter(
        &Frame {
            title: format!("Pareto front over the mission ({} mode)", r.mode),
            xlabel: format!("{} ({ub})", b.replace('_', " ")),
            ylabel: format!("{} ({ua})", a.replace('_', " ")),
            logx: false,
            logy: false,
        },
        &series,
    )
}

/// The report as text.
fn text(r: &DesignReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let names: Vec<&str> = r.objectives.iter().map(|o| o[0].as_str()).collect();
    let _ = writeln!(
        s,
        "design {} on {} ({} mode): {} designs evaluated in {:.1} s{}",
        r.design.display(),
        r.scenario.display(),
        r.mode,
        r.evaluations,
        r.seconds,
        if r.interrupted {
            " (interrupted: the front so far)"
        } else {
            ""
        }
    );
    for v in &r.variables {
        let _ = writeln!(
            s,
            "  {:<22} {:.4e} .. {:.4e} {}",
            v.name, v.bounds[0], v.bounds[1], v.unit
        );
    }
    let total: f64 = r.mission.iter().map(|c| c.weight).sum();
    let mission: Vec<String> = r
        .mission
        .iter()
        .map(|c| {
            format!(
                "class {:?} at {} m/s ({:.0} %)",
                c.class,
                c.speed,
                100.0 * c.weight / total
            )
        })
        .collect();
    let _ = writeln!(s, "mission: {}", mission.join(", "));
    let head = |s: &mut String| {
        let _ = write!(s, "  {:<28}", "");
        for v in &r.variables {
            let _ = write!(s, " {:>12}", v.name.chars().take(12).collect::<String>());
        }
        for (n, u) in r.objectives.iter().map(|o| (&o[0], &o[1])) {
            let _ = write!(s, " {:>14}", format!("{n} ({u})"));
        }
        s.push('\n');
    };
    let line = |s: &mut String, label: &str, d: &DesignRow| {
        let _ = write!(s, "  {label:<28}");
        for v in &r.variables {
            let _ = write!(
                s,
                " {:>12.4e}",
                d.values.get(&v.name).copied().unwrap_or(f64::NAN)
            );
        }
        for n in &names {
            let _ = write!(s, " {:>14.5}", obj(d, n));
        }
        if !d.feasible {
            s.push_str("  (infeasible)");
        }
        s.push('\n');
    };
    let _ = writeln!(
        s,
        "\nfront: {} feasible non-dominated designs",
        r.front.len()
    );
    head(&mut s);
    let shown = 12.min(r.front.len());
    for k in 0..shown {
        let i = if shown > 1 {
            k * (r.front.len() - 1) / (shown - 1)
        } else {
            0
        };
        line(&mut s, &format!("front {i}"), &r.front[i]);
    }
    let _ = writeln!(s, "\nmarked (the same mission and roads):");
    for m in &r.marks {
        line(
            &mut s,
            &m.label.chars().take(28).collect::<String>(),
            &m.design,
        );
    }
    if !r.best.is_empty() {
        let _ = writeln!(s, "\nbest {} for {} at most:", names[0], names[1]);
        for b in &r.best {
            line(
                &mut s,
                &format!("{} ≤ {:.5}", names[1], b.at_most),
                &b.design,
            );
        }
    }
    if !r.laws.is_empty() {
        let _ = writeln!(
            s,
            "\nquadratic against the best linear wheel ({} with {} at most the bundled design's):",
            names[0], names[1]
        );
        for l in &r.laws {
            let v = |d: &Option<DesignRow>| d.as_ref().map_or(f64::NAN, |d| obj(d, names[0]));
            let k2_high = r
                .variables
                .iter()
                .find(|v| v.name == "k2")
                .map_or(f64::INFINITY, |v| v.bounds[1]);
            let verdict = match l.gain_percent {
                _ if l.quadratic.as_ref().and_then(|d| d.values.get("k2")).is_some_and(|&k2| k2 <= 0.01 * k2_high) => {
                    "the best quadratic wheel is the linear one (k2 = 0): the quadratic law gains nothing".into()
                }
                Some(g) if g > 0.0 => format!("the quadratic law rides {g:.1} % better"),
                Some(g) => format!("the quadratic law rides {:.1} % worse", -g),
                None => "no feasible design for one of the laws".into(),
            };
            let k2 = l
                .quadratic
                .as_ref()
                .and_then(|d| d.values.get("k2"))
                .copied()
                .unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "  {:<9} quadratic {:.5} (its best k2 {k2:.3e} N/m²), linear {:.5} ({} ≤ {:.5}, {} designs): {verdict}",
                l.mode,
                v(&l.quadratic),
                v(&l.linear),
                names[1],
                l.cap,
                l.evaluations
            );
        }
    }
    if let Some(g) = &r.grid {
        let _ = writeln!(
            s,
            "\ngrid search of the same budget: {} designs, front of {}; hypervolume swarm {:.4} vs grid {:.4}; the swarm's front covers {:.0} % of the grid's, the grid's {:.0} % of the swarm's",
            g.evaluations,
            g.front,
            g.hypervolume[0],
            g.hypervolume[1],
            100.0 * g.coverage[0],
            100.0 * g.coverage[1]
        );
    }
    for p in &r.outputs {
        let _ = writeln!(s, "wrote {}", p.display());
    }
    s
}
