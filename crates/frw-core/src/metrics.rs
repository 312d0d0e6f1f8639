//! Maximum and RMS of each channel (the layout of the paper's Tables 5–7), and the
//! comparison of two runs with a Variation column in per cent.

use serde::{Deserialize, Serialize};

use std::ops::ControlFlow;

use crate::channels::Sink;
use crate::channels::{Channels, N_CHANNELS, NAMES, Sample};
use crate::comfort::{Comfort, Meter, ShockFilter};
use crate::error::Result;
use crate::road::Obstacle;
use crate::spectra::rms;

/// Table 5 (hull): BA, AA, BD, PA.
pub const TABLE5: [&str; 4] = ["body_acc", "pitch_acc", "body_z", "pitch"];
/// Table 6 (suspension dynamic deflection).
pub const TABLE6: [&str; 5] = ["defl_1", "defl_2", "defl_3", "defl_4", "defl_5"];
/// Table 7 (wheel dynamic load).
pub const TABLE7: [&str; 5] = [
    "dyn_load_1",
    "dyn_load_2",
    "dyn_load_3",
    "dyn_load_4",
    "dyn_load_5",
];

/// The paper's abbreviation for a channel in Tables 5–7, if it has one.
pub fn paper_label(name: &str) -> Option<String> {
    let n = name.rsplit('_').next().unwrap_or("");
    match name {
        "body_acc" => Some("BA".into()),
        "pitch_acc" => Some("AA".into()),
        "body_z" => Some("BD".into()),
        "pitch" => Some("PA".into()),
        _ if name.starts_with("defl_") => Some(format!("DD of S {n}")),
        _ if name.starts_with("dyn_load_") => Some(format!("DL of W {n}")),
        _ => None,
    }
}

/// Maximum of |x| and RMS of one channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelStats {
    /// Channel name.
    pub name: String,
    /// max |x| (channel unit).
    pub max_abs: f64,
    /// sqrt(mean x²) (channel unit); deviations from static equilibrium.
    pub rms: f64,
}

/// max |x| and RMS of one channel, as the JSON outputs show them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaxRms {
    /// max |x| (channel unit).
    pub max: f64,
    /// RMS (channel unit).
    pub rms: f64,
}

/// Statistics keyed by channel name: `{channel: {"max", "rms"}}`.
pub fn by_name(stats: &[ChannelStats]) -> std::collections::BTreeMap<String, MaxRms> {
    stats
        .iter()
        .map(|s| {
            (
                s.name.clone(),
                MaxRms {
                    max: s.max_abs,
                    rms: s.rms,
                },
            )
        })
        .collect()
}

/// Statistics of every channel but `t`.
pub fn channel_stats(ch: &Channels) -> Vec<ChannelStats> {
    NAMES[1..]
        .iter()
        .filter_map(|&n| ch.get(n).map(|x| (n, x)))
        .map(|(n, x)| ChannelStats {
            name: n.to_string(),
            max_abs: x.iter().fold(0.0, |m, v| m.max(v.abs())),
            rms: rms(x),
        })
        .collect()
}

/// Streaming max |x| and RMS of every channel and ISO 2631-1 comfort at the centre of mass
/// and at the seat, so a run of any length is summarised in bounded memory.
#[derive(Debug)]
pub struct Accumulator {
    max_abs: [f64; N_CHANNELS],
    sum_sq: [f64; N_CHANNELS],
    count: u64,
    cg: Meter,
    seat: Meter,
    seat_x: f64,
    shock: ShockFilter,
    /// Each obstacle's crossing, with the peak so far.
    crossings: Vec<ShockRow>,
    dt: f64,
}

/// The shock criterion over one obstacle crossing ([`crate::comfort::ShockFilter`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShockRow {
    /// `half_round`, `trapezoid`, `step` or `pothole`.
    pub shape: String,
    /// Leading edge (m ahead of the front station's start).
    pub at: f64,
    /// Height (m), or a pothole's depth.
    pub size: f64,
    /// Largest filtered vertical seat acceleration over the crossing (g).
    pub peak_g: f64,
    /// When it happened (s).
    pub t_peak: f64,
    /// The crossing's window `[start, end]` (s): the front station 0.1 s before the
    /// obstacle to 1.5 s after the rear station leaves it (the hull's response decays).
    pub window: [f64; 2],
}

/// What an [`Accumulator`] yields.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// max |x| and RMS of every channel but `t`.
    pub stats: Vec<ChannelStats>,
    /// ISO 2631-1 of body_acc (centre of mass).
    pub cg: Comfort,
    /// ISO 2631-1 of body_acc + seat_x·pitch_acc.
    pub seat: Comfort,
    /// Seat position (m ahead of the centre of mass).
    pub seat_x: f64,
    /// The shock criterion at the seat, per obstacle crossed.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub shock: Vec<ShockRow>,
}

impl Accumulator {
    /// For samples at `fs` Hz, with the seat `seat_x` m ahead of the centre of mass and
    /// the absorbed power made digital as `power` says.
    pub fn new(fs: f64, seat_x: f64, power: crate::comfort::PowerFilter) -> Result<Self> {
        Ok(Accumulator {
            max_abs: [0.0; N_CHANNELS],
            sum_sq: [0.0; N_CHANNELS],
            count: 0,
            cg: Meter::new(fs, power)?,
            seat: Meter::new(fs, power)?,
            seat_x,
            shock: ShockFilter::new(fs)?,
            crossings: vec![],
            dt: 1.0 / fs,
        })
    }

    /// Also reports the shock criterion over each of `obstacles`, crossed with `travel`
    /// by a vehicle of `wheelbase` (m), front station to rear.
    pub(crate) fn with_obstacles(
        mut self,
        obstacles: &[Obstacle],
        travel: &crate::travel::Travel,
        wheelbase: f64,
    ) -> Self {
        // the front station reaches an obstacle at `at` when the hull has gone that far
        let when = |x: f64| travel.time_at(x, 1e7).unwrap_or(f64::INFINITY);
        self.crossings = obstacles
            .iter()
            .map(|o| ShockRow {
                shape: o.shape().to_string(),
                at: o.at(),
                size: o.size(),
                peak_g: f64::NEG_INFINITY,
                t_peak: f64::NAN,
                window: [
                    (when(o.at()) - 0.1).max(0.0),
                    when(o.at() + o.length() + wheelbase) + 1.5,
                ],
            })
            .collect();
        self
    }

    /// Adds one sample.
    pub fn push(&mut self, s: &Sample) {
        for (i, v) in s.values().into_iter().enumerate() {
            self.max_abs[i] = self.max_abs[i].max(v.abs());
            self.sum_sq[i] += v * v;
        }
        self.count += 1;
        self.cg.push(s.body[2]);
        let seat = s.body[2] + self.seat_x * s.pitch[2];
        self.seat.push(seat);
        if !self.crossings.is_empty() {
            let g = self.shock.push(seat);
            // the sample's time from its index: the record starts at 0
            let t = (self.count - 1) as f64 * self.dt;
            for row in &mut self.crossings {
                if t >= row.window[0] && t < row.window[1] && g > row.peak_g {
                    row.peak_g = g;
                    row.t_peak = t;
                }
            }
        }
    }

    /// Statistics of every channel but `t` (same as [`channel_stats`] on the whole run).
    pub fn stats(&self) -> Vec<ChannelStats> {
        let n = self.count.max(1) as f64;
        (1..N_CHANNELS)
            .map(|i| ChannelStats {
                name: NAMES[i].to_string(),
                max_abs: self.max_abs[i],
                rms: (self.sum_sq[i] / n).sqrt(),
            })
            .collect()
    }

    /// Statistics and comfort of everything pushed.
    pub fn finish(self) -> Result<Summary> {
        let stats = self.stats();
        Ok(Summary {
            stats,
            cg: self.cg.finish()?,
            seat: self.seat.finish()?,
            seat_x: self.seat_x,
            shock: self
                .crossings
                .into_iter()
                .filter(|r| r.peak_g.is_finite())
                .collect(),
        })
    }
}

impl Sink for Accumulator {
    fn record(&mut self, sample: &Sample) -> ControlFlow<()> {
        self.push(sample);
        ControlFlow::Continue(())
    }
}

/// One row of a side-by-side comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonRow {
    /// Channel name.
    pub name: String,
    /// max |x| of run A and run B.
    pub max: [f64; 2],
    /// (B − A)/A in per cent.
    pub max_variation_pct: f64,
    /// RMS of run A and run B.
    pub rms: [f64; 2],
    /// (B − A)/A in per cent.
    pub rms_variation_pct: f64,
}

/// Run B's variation against run A per channel (the paper: A = linear model, B =
/// nonlinear model; `frw compare`). Named apart from the diagnosis's
/// `frw_diagnosis::diagnose::compare::compare`, which compares a simulation with a measurement.
pub fn variations(a: &[ChannelStats], b: &[ChannelStats]) -> Vec<ComparisonRow> {
    let var = |x: f64, y: f64| {
        if x != 0.0 {
            100.0 * (y - x) / x
        } else {
            f64::NAN
        }
    };
    a.iter()
        .filter_map(|sa| b.iter().find(|sb| sb.name == sa.name).map(|sb| (sa, sb)))
        .map(|(sa, sb)| ComparisonRow {
            name: sa.name.clone(),
            max: [sa.max_abs, sb.max_abs],
            max_variation_pct: var(sa.max_abs, sb.max_abs),
            rms: [sa.rms, sb.rms],
            rms_variation_pct: var(sa.rms, sb.rms),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::Sample;
    use crate::comfort::PowerFilter;

    #[test]
    fn stats_and_variation() {
        let mut ch = Channels::default();
        for (i, v) in [3.0, -4.0].into_iter().enumerate() {
            ch.push(&Sample {
                t: i as f64,
                body: [0.0, 0.0, v],
                ..Default::default()
            });
        }
        let s = channel_stats(&ch);
        let ba = s.iter().find(|s| s.name == "body_acc").unwrap();
        assert_eq!(ba.max_abs, 4.0);
        assert!((ba.rms - 12.5f64.sqrt()).abs() < 1e-12);
        let half: Vec<ChannelStats> = s
            .iter()
            .map(|c| ChannelStats {
                max_abs: c.max_abs / 2.0,
                rms: c.rms / 2.0,
                ..c.clone()
            })
            .collect();
        let rows = variations(&s, &half);
        let r = rows.iter().find(|r| r.name == "body_acc").unwrap();
        assert!(
            (r.max_variation_pct + 50.0).abs() < 1e-12
                && (r.rms_variation_pct + 50.0).abs() < 1e-12
        );
        assert_eq!(paper_label("defl_2").as_deref(), Some("DD of S 2"));
        assert_eq!(paper_label("pitch").as_deref(), Some("PA"));
        let mut acc = Accumulator::new(200.0, 0.5, PowerFilter::Exact).unwrap();
        for (i, v) in [3.0, -4.0].into_iter().enumerate() {
            acc.push(&Sample {
                t: i as f64,
                body: [0.0, 0.0, v],
                pitch: [0.0, 0.0, 2.0],
                ..Default::default()
            });
        }
        let summary = acc.finish().unwrap();
        for (a, b) in summary.stats.iter().zip(&s) {
            assert_eq!(a.name, b.name);
            if a.name != "pitch_acc" {
                assert!((a.max_abs - b.max_abs).abs() < 1e-15 && (a.rms - b.rms).abs() < 1e-15);
            }
        }
        // Comfort is that of the same records evaluated whole (seat: 3 + 0.5·2, −4 + 0.5·2).
        assert_eq!(
            summary.cg,
            crate::comfort::evaluate(&[3.0, -4.0], 200.0, PowerFilter::Exact).unwrap()
        );
        assert_eq!(
            summary.seat,
            crate::comfort::evaluate(&[4.0, -3.0], 200.0, PowerFilter::Exact).unwrap()
        );
    }
}
