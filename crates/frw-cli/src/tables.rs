//! How reports are rendered: readable tables in the layout of the paper, and JSON.

use frw_core::channels::unit;
use frw_core::comfort::Comfort;
use frw_core::metrics::{ChannelStats, ComparisonRow, TABLE5, TABLE6, TABLE7, paper_label};
use frw_core::modal::{DampedMode, NormalMode};

/// The three groups of Tables 5–7.
pub const GROUPS: [(&str, &[&str]); 3] = [
    ("Table 5: hull", &TABLE5),
    ("Table 6: suspension dynamic deflection", &TABLE6),
    ("Table 7: wheel dynamic load", &TABLE7),
];

fn label(name: &str) -> String {
    format!(
        "{} ({name}, {})",
        paper_label(name).unwrap_or_default(),
        unit(name)
    )
}

/// Tables 5–7 of one run: maximum and RMS.
pub fn run_tables(stats: &[ChannelStats]) -> String {
    let mut out = String::new();
    for (title, names) in GROUPS {
        out.push_str(&format!(
            "{title}\n  {:<34} {:>12} {:>12}\n",
            "index", "max |x|", "RMS"
        ));
        for n in names {
            if let Some(s) = stats.iter().find(|s| s.name == *n) {
                out.push_str(&format!(
                    "  {:<34} {:>12.4e} {:>12.4e}\n",
                    label(n),
                    s.max_abs,
                    s.rms
                ));
            }
        }
        out.push('\n');
    }
    out
}

/// Tables 5–7 side by side with the Variation column.
pub fn compare_tables(rows: &[ComparisonRow], a: &str, b: &str) -> String {
    let mut out = String::new();
    for (title, names) in GROUPS {
        out.push_str(&format!(
            "{title}\n  {:<30} {:>11} {:>11} {:>9}   {:>11} {:>11} {:>9}\n",
            "index",
            format!("max {a}"),
            format!("max {b}"),
            "var %",
            format!("RMS {a}"),
            format!("RMS {b}"),
            "var %"
        ));
        for n in names {
            if let Some(r) = rows.iter().find(|r| r.name == *n) {
                out.push_str(&format!(
                    "  {:<30} {:>11.4e} {:>11.4e} {:>+9.2}   {:>11.4e} {:>11.4e} {:>+9.2}\n",
                    label(n),
                    r.max[0],
                    r.max[1],
                    r.max_variation_pct,
                    r.rms[0],
                    r.rms[1],
                    r.rms_variation_pct
                ));
            }
        }
        out.push('\n');
    }
    out
}

/// ISO 2631-1 figures.
pub fn comfort_table(rows: &[(String, Comfort)]) -> String {
    let mut out = format!(
        "ISO 2631-1 (Wk, vertical) and absorbed power (6 W: the ride limit at the seat)\n  {:<22} {:>9} {:>9} {:>9} {:>7} {:>8}  {}\n",
        "position", "a_w m/s2", "VDV", "MTVV", "CF", "P W", "Annex C"
    );
    for (pos, c) in rows {
        out.push_str(&format!(
            "  {:<22} {:>9.4} {:>9.4} {:>9.4} {:>7.2} {:>8.3}  {}\n",
            pos, c.a_w, c.vdv, c.mtvv, c.crest_factor, c.absorbed_power, c.reaction
        ));
    }
    out
}

/// The shock criterion per obstacle (2.5 g: the shock limit at the seat).
pub fn shock_table(rows: &[frw_core::metrics::ShockRow]) -> String {
    let mut out = format!(
        "Shock at the seat (Chrono's legacy NRMM peak: 75 + 30 Hz 4-pole low-passes; limit 2.5 g)\n  {:<11} {:>8} {:>9} {:>8} {:>9}\n",
        "obstacle", "at m", "size m", "peak g", "t s"
    );
    for r in rows {
        out.push_str(&format!(
            "  {:<11} {:>8.2} {:>9.3} {:>8.3} {:>9.3}\n",
            r.shape, r.at, r.size, r.peak_g, r.t_peak
        ));
    }
    out
}

/// Table 3 layout plus damped modes.
pub fn modes_table(undamped: &[NormalMode], damped: &[DampedMode]) -> String {
    let mut out = format!(
        "Undamped natural frequencies (Table 3 layout)\n  {:<5} {:>10}  {}\n",
        "mode", "f (Hz)", "vibration mode"
    );
    for (i, m) in undamped.iter().enumerate() {
        out.push_str(&format!(
            "  {:<5} {:>10.3}  {}\n",
            i + 1,
            m.freq_hz,
            m.label
        ));
    }
    out.push_str(&format!(
        "\nDamped modes\n  {:<5} {:>10} {:>12} {:>9}  {}\n",
        "mode", "f_d (Hz)", "f_n (Hz)", "zeta", "dominant motion"
    ));
    for (i, m) in damped.iter().enumerate() {
        out.push_str(&format!(
            "  {:<5} {:>10.3} {:>12.3} {:>9.3}  {}\n",
            i + 1,
            m.freq_hz,
            m.natural_hz,
            m.damping_ratio,
            m.label
        ));
    }
    out
}

/// Prints a report as pretty JSON with its keys sorted (as `--json` always has).
pub fn print_json(report: &impl serde::Serialize) -> anyhow::Result<()> {
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::to_value(report)?)?
    );
    Ok(())
}
