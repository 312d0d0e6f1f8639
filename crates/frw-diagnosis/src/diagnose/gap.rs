//! Where a gap lies: per channel, frequency band, time window, state and station.
//!
//! Metrics (m measured, p predicted, over the scored window):
//! - NRMSE = ‖m − p‖ / ‖m − m̄‖ and fit % = 100·(1 − NRMSE);
//! - Sprague–Geers magnitude M = √(Σp′²/Σm′²) − 1, phase P = acos(Σm′p′/√(Σm′²Σp′²))/π and
//!   comprehensive C = √(M² + P²), on mean-removed signals (Sprague & Geers, 2004);
//! - Theil's U1 = √mean((p − m)²) / (√mean(p²) + √mean(m²)) with the split of the mean
//!   square error into bias (p̄ − m̄)², variance (σ_p − σ_m)² and covariance 2(1 − ρ)σ_pσ_m
//!   proportions, which add up to one (Theil, 1966);
//! - per 1/3-octave band: measured minus predicted level (dB), the residual's share of
//!   the gap, and the residual's coherence with the road under the front station against
//!   its 95 % significance bound `1 − 0.05^(1/(n_d − 1))` for n_d Welch segments: above
//!   it, the model misses a road-driven response in that band;
//! - the log-spectral distance √mean_f (10·log10(P_m/P_p))² (dB) over the analysed band;
//! - the channel's **noise floor**: the part of the measured channel that is incoherent
//!   with the model's prediction, `Σ_f (1 − γ²_{m,p}(f))·P_m(f)·df` over the band
//!   (Welch, 4 s segments), over the channel's variance. The prediction is a functional
//!   of the road that carries the stations' delays and the vehicle's dynamics, so
//!   anything the road drives linearly is coherent with it (coherence with the front
//!   road itself is biased low by those delays within a segment); what is left is
//!   sensor noise, plus any response not linear in the road. A model whose residual is
//!   within a small multiple of it has nothing left to explain on that channel; what a
//!   missing road-driven mechanism leaves shows as the residual's road coherence.

use serde::Serialize;

use crate::diagnose::compare::{Case, Comparison};
use crate::error::Result;
use frw_core::channels::Channels;
use frw_core::spectra::{band_levels, coherence, welch};
use frw_core::vehicle::STATIONS;

/// Analysed frequency range and the time-window length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bands {
    /// Lowest 1/3-octave centre (Hz).
    pub f_low: f64,
    /// Highest 1/3-octave centre (Hz).
    pub f_high: f64,
}

/// The lower edge (Hz) of the 1/3-octave band centred on `f` (Hz): f·10^(−1/20).
pub(crate) fn lower_edge(f: f64) -> f64 {
    f * 10f64.powf(-0.05)
}

/// The upper edge (Hz) of the 1/3-octave band centred on `f` (Hz): f·10^(1/20).
pub(crate) fn upper_edge(f: f64) -> f64 {
    f * 10f64.powf(0.05)
}

impl Bands {
    /// The analysed range's edges (Hz): the lowest band's lower edge and the highest
    /// band's upper one.
    pub(crate) fn edges(&self) -> (f64, f64) {
        (lower_edge(self.f_low), upper_edge(self.f_high))
    }

    /// Welch segment length (samples) resolving the lowest band: 5/f_low seconds.
    pub fn nperseg(&self, fs: f64) -> usize {
        (5.0 / self.f_low * fs).round() as usize
    }
}

/// Time-domain agreement of one channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelGap {
    /// Channel name.
    pub channel: String,
    /// Normalised RMS error.
    pub nrmse: f64,
    /// 100·(1 − NRMSE).
    pub fit_percent: f64,
    /// Sprague–Geers magnitude error.
    pub sg_magnitude: f64,
    /// Sprague–Geers phase error.
    pub sg_phase: f64,
    /// Sprague–Geers comprehensive error.
    pub sg_comprehensive: f64,
    /// Theil's inequality coefficient U1 (0 = perfect, 1 = worst).
    pub theil_u1: f64,
    /// Bias proportion of the mean square error.
    pub theil_bias: f64,
    /// Variance proportion.
    pub theil_variance: f64,
    /// Covariance proportion.
    pub theil_covariance: f64,
    /// Log-spectral distance over the analysed band (dB).
    pub log_spectral_distance_db: f64,
    /// Share of the run's total gap (Σ NMSE) carried by this channel.
    pub share: f64,
    /// Road-coherent part of the residual, over the measured variance: what a
    /// road-driven mechanism missing from the model would explain.
    pub coherent_nmse: f64,
    /// Noise floor: the measured channel's part incoherent with the prediction, over
    /// its variance (NMSE units; see the module docs).
    pub floor: f64,
    /// The channel's own gap under each state condition.
    pub conditions: Vec<Condition>,
}

/// One channel × band cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandGap {
    /// Channel name.
    pub channel: String,
    /// Nominal band centre (Hz).
    pub center: f64,
    /// Measured band level (dB re 1 unit²).
    pub measured_db: f64,
    /// Predicted band level (dB).
    pub predicted_db: f64,
    /// Measured minus predicted (dB).
    pub diff_db: f64,
    /// Residual band power over the channel's measured variance.
    pub residual: f64,
    /// Share of the run's total in-band gap.
    pub share: f64,
    /// Mean coherence of the residual with the road in this band.
    pub coherence: f64,
    /// Whether that coherence exceeds the significance bound.
    pub significant: bool,
}

/// A stretch of time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Window {
    /// Start (s, the run's clock).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// Mean residual energy in the window over the run's mean.
    pub ratio: f64,
    /// Share of the run's residual energy.
    pub share: f64,
}

/// The gap while a state condition holds (from the simulated states).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// What holds.
    pub name: String,
    /// Fraction of the time it holds.
    pub time_share: f64,
    /// Fraction of the residual energy in that time.
    pub gap_share: f64,
    /// gap_share / time_share: above 1, the gap concentrates there.
    pub lift: f64,
}

/// Where a model's gap lies on one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gap {
    /// Cost (mean NMSE).
    pub cost: f64,
    /// Per channel.
    pub channels: Vec<ChannelGap>,
    /// Channel × band cells, channel-major, bands ascending.
    pub bands: Vec<BandGap>,
    /// The 1/3-octave centres used.
    pub band_centers: Vec<f64>,
    /// The coherence significance bound.
    pub coherence_bound: f64,
    /// The cells carrying most of the gap, largest first (up to 8).
    pub top_cells: Vec<BandGap>,
    /// Windows (2 s, 1 s hop) whose residual energy is over twice the run's mean,
    /// largest first (up to 8).
    pub windows: Vec<Window>,
    /// The gap under each state condition.
    pub conditions: Vec<Condition>,
    /// Share of the gap per station (channels ending in _i), then the hull's, in
    /// `[hull, station 1, …, station 5]` order.
    pub stations: [f64; STATIONS + 1],
    /// Mean over channels of [`ChannelGap::coherent_nmse`].
    pub coherent_nmse: f64,
    /// Residual energy per second of the window over the run's mean, for a time plot;
    /// second k starts at `energy_start + k` s.
    pub energy_per_second: Vec<f64>,
    /// Start time of the first second (s).
    pub energy_start: f64,
}

/// Where `cmp`'s gap lies on `case`. `sim` is the compared simulation (for the state
/// conditions) and `static_load` the wheels' static loads (N) that "load near zero"
/// refers to.
pub fn locate(
    case: &Case,
    cmp: &Comparison,
    sim: &Channels,
    static_load: &[f64; STATIONS],
    bands: Bands,
) -> Result<Gap> {
    let run = &case.run;
    let w = case.window.clone();
    let nw = w.len();
    let fs = run.fs;
    let nperseg = bands.nperseg(fs).min(nw);
    let nseg = ((nw - nperseg / 2) / (nperseg - nperseg / 2)).max(2);
    let bound = 1.0 - 0.05f64.powf(1.0 / (nseg as f64 - 1.0));
    let road = &case.road_front[w.clone()];
    let total: f64 = cmp.nmse.iter().sum();
    let mut channels = Vec::new();
    let mut cells = Vec::new();
    let mut centers = Vec::new();
    let mut energy_t = vec![0.0; nw];
    let masks = masks(sim, static_load, &w, fs);
    let nfloor = ((4.0 * fs).round() as usize).min(nw);
    for (c, (name, _)) in run.channels.iter().enumerate() {
        let p = &cmp.predicted[c][w.clone()];
        // masked samples (data-quality checks) take the prediction: no residual there
        let m: Vec<f64> = w
            .clone()
            .map(|k| {
                if case.kept(c, k) {
                    case.measured[c][k]
                } else {
                    cmp.predicted[c][k]
                }
            })
            .collect();
        let m = &m[..];
        let r: Vec<f64> = m.iter().zip(p).map(|(a, b)| a - b).collect();
        let var = case.energy[c] / nw as f64;
        for (e, v) in energy_t.iter_mut().zip(&r) {
            *e += v * v / var / run.channels.len() as f64;
        }
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        let (mm, pm) = (mean(m), mean(p));
        let (mut smm, mut spp, mut smp) = (0.0, 0.0, 0.0);
        for (a, b) in m.iter().zip(p) {
            smm += (a - mm) * (a - mm);
            spp += (b - pm) * (b - pm);
            smp += (a - mm) * (b - pm);
        }
        let sg_m = (spp / smm).sqrt() - 1.0;
        let sg_p = (smp / (smm * spp).sqrt()).clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
        let n = nw as f64;
        let mse = r.iter().map(|v| v * v).sum::<f64>() / n;
        let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        let u1 = mse.sqrt() / (rms(m) + rms(p));
        let (sm, sp) = ((smm / n).sqrt(), (spp / n).sqrt());
        let rho = smp / (smm * spp).sqrt();
        let mse = mse.max(1e-300);
        let pm_ = welch(m, fs, nperseg)?;
        let pp_ = welch(p, fs, nperseg)?;
        let pr_ = welch(&r, fs, nperseg)?;
        let coh = coherence(&r, road, fs, nperseg)?;
        let floor = {
            let pf = welch(m, fs, nfloor)?;
            let cf = coherence(m, p, fs, nfloor)?;
            let df = pf.f[1] - pf.f[0];
            (0..pf.f.len())
                .filter(|&k| pf.f[k] >= case.band.0 && pf.f[k] <= case.band.1)
                .map(|k| (1.0 - cf.p[k]) * pf.p[k] * df)
                .sum::<f64>()
                / var
        };
        let own: Vec<f64> = r.iter().map(|v| v * v).collect();
        let (mut lsd, mut nlsd, mut coherent) = (0.0, 0, 0.0);
        let df = pm_.f[1] - pm_.f[0];
        let (flo, fhi) = bands.edges();
        for k in 0..pm_.f.len() {
            if pm_.f[k] >= flo && pm_.f[k] <= fhi {
                if pm_.p[k] > 0.0 && pp_.p[k] > 0.0 {
                    lsd += (10.0 * (pm_.p[k] / pp_.p[k]).log10()).powi(2);
                    nlsd += 1;
                }
                if coh.p[k] > bound {
                    coherent += coh.p[k] * pr_.p[k] * df;
                }
            }
        }
        let bm = band_levels(&pm_.f, &pm_.p, bands.f_low, bands.f_high);
        let bp = band_levels(&pp_.f, &pp_.p, bands.f_low, bands.f_high);
        let br = band_levels(&pr_.f, &pr_.p, bands.f_low, bands.f_high);
        centers = bm.iter().map(|b| b.center).collect();
        for ((a, b), rr) in bm.iter().zip(&bp).zip(&br) {
            let (cs, nb) = coh
                .f
                .iter()
                .zip(&coh.p)
                .filter(|(f, _)| **f >= a.lower && **f < a.upper)
                .fold((0.0, 0), |(s, k), (_, c)| (s + c, k + 1));
            let cm = if nb > 0 { cs / nb as f64 } else { 0.0 };
            cells.push(BandGap {
                channel: name.clone(),
                center: a.center,
                measured_db: a.level_db,
                predicted_db: b.level_db,
                diff_db: a.level_db - b.level_db,
                residual: rr.power / var,
                share: 0.0,
                coherence: cm,
                significant: cm > bound,
            });
        }
        channels.push(ChannelGap {
            channel: name.clone(),
            nrmse: cmp.nmse[c].sqrt(),
            fit_percent: 100.0 * (1.0 - cmp.nmse[c].sqrt()),
            sg_magnitude: sg_m,
            sg_phase: sg_p,
            sg_comprehensive: sg_m.hypot(sg_p),
            theil_u1: u1,
            theil_bias: (pm - mm).powi(2) / mse,
            theil_variance: (sp - sm).powi(2) / mse,
            theil_covariance: 2.0 * (1.0 - rho) * sp * sm / mse,
            log_spectral_distance_db: if nlsd > 0 {
                (lsd / nlsd as f64).sqrt()
            } else {
                0.0
            },
            share: if total > 0.0 {
                cmp.nmse[c] / total
            } else {
                0.0
            },
            coherent_nmse: coherent / var,
            floor,
            conditions: lifts(&masks, &own),
        });
    }
    let cell_total: f64 = cells.iter().map(|b| b.residual).sum();
    for b in &mut cells {
        b.share = if cell_total > 0.0 {
            b.residual / cell_total
        } else {
            0.0
        };
    }
    let mut top = cells.clone();
    top.sort_by(|a, b| b.share.total_cmp(&a.share));
    top.truncate(8);

    // time windows
    let e_mean = energy_t.iter().sum::<f64>() / nw as f64;
    let e_sum: f64 = energy_t.iter().sum();
    let (len, hop) = ((2.0 * fs) as usize, (fs as usize).max(1));
    let mut windows = Vec::new();
    let mut k = 0;
    while k + len <= nw {
        let s: f64 = energy_t[k..k + len].iter().sum();
        let ratio = s / len as f64 / e_mean;
        if ratio > 2.0 {
            windows.push(Window {
                start: run.t0 + (w.start + k) as f64 / fs,
                end: run.t0 + (w.start + k + len) as f64 / fs,
                ratio,
                share: s / e_sum,
            });
        }
        k += hop;
    }
    windows.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    windows.truncate(8);

    let per_s = (fs.round() as usize).max(1);
    let energy_per_second = energy_t
        .chunks(per_s)
        .filter(|c| c.len() == per_s)
        .map(|c| c.iter().sum::<f64>() / per_s as f64 / e_mean)
        .collect();
    let conditions = lifts(&masks, &energy_t);
    let mut stations = [0.0; STATIONS + 1];
    for (c, sensor) in run.sensors.iter().enumerate() {
        stations[sensor.station()] += if total > 0.0 {
            cmp.nmse[c] / total
        } else {
            0.0
        };
    }
    let coherent_nmse =
        channels.iter().map(|c| c.coherent_nmse).sum::<f64>() / channels.len() as f64;
    Ok(Gap {
        cost: cmp.cost(),
        channels,
        bands: cells,
        band_centers: centers,
        coherence_bound: bound,
        top_cells: top,
        windows,
        conditions,
        stations,
        coherent_nmse,
        energy_per_second,
        energy_start: run.t0 + w.start as f64 / fs,
    })
}

/// The state conditions and, for each, the samples of window `w` in which it holds.
fn masks(
    sim: &Channels,
    static_load: &[f64; STATIONS],
    w: &std::ops::Range<usize>,
    fs: f64,
) -> Vec<(String, Vec<bool>)> {
    let col = |n: String| &sim.get(&n).expect("dictionary channel")[w.clone()];
    let std = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / x.len() as f64;
        (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64).sqrt()
    };
    let rate = |x: &[f64]| -> Vec<f64> {
        (0..x.len())
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(x.len() - 1));
                (x[b] - x[a]) * fs / (b - a) as f64
            })
            .collect()
    };
    let nw = w.len();
    let mut masks: Vec<(String, Vec<bool>)> = vec![
        ("wheel load below 10 % of static".into(), vec![false; nw]),
        ("suspension deflection beyond 2 σ".into(), vec![false; nw]),
        (
            "suspension velocity within 0.1 σ of zero".into(),
            vec![false; nw],
        ),
        ("wheel velocity beyond 2 σ".into(), vec![false; nw]),
    ];
    for i in 1..=STATIONS {
        let dyn_load = col(format!("dyn_load_{i}"));
        let defl = col(format!("defl_{i}"));
        let vs = rate(defl);
        let vw = rate(col(format!("wheel_z_{i}")));
        let (sd, sv, sw) = (std(defl), std(&vs), std(&vw));
        for k in 0..nw {
            masks[0].1[k] |= static_load[i - 1] + dyn_load[k] < 0.1 * static_load[i - 1];
            masks[1].1[k] |= defl[k].abs() > 2.0 * sd;
            masks[2].1[k] |= vs[k].abs() < 0.1 * sv;
            masks[3].1[k] |= vw[k].abs() > 2.0 * sw;
        }
    }
    masks
}

/// The share of residual `energy` (per sample of the window) under each condition.
fn lifts(masks: &[(String, Vec<bool>)], energy: &[f64]) -> Vec<Condition> {
    let nw = energy.len();
    let total: f64 = energy.iter().sum();
    masks
        .iter()
        .map(|(name, m)| {
            let n_in = m.iter().filter(|&&b| b).count();
            let e_in: f64 = m
                .iter()
                .zip(energy)
                .filter(|(b, _)| **b)
                .map(|(_, e)| e)
                .sum();
            let time_share = n_in as f64 / nw as f64;
            let gap_share = if total > 0.0 { e_in / total } else { 0.0 };
            Condition {
                name: name.clone(),
                time_share,
                gap_share,
                lift: if time_share > 0.0 {
                    gap_share / time_share
                } else {
                    0.0
                },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::diagnose::compare::Sensor;
    use crate::diagnose::measured::MeasuredRun;
    use frw_core::channels::{Channels, Sample};

    #[test]
    fn metrics_follow_their_definitions() {
        let (fs, n) = (200.0, 8000);
        let w = 2.0 * std::f64::consts::PI * 2.0;
        let phi = 0.3;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / fs).collect();
        // cosines over whole periods: orthogonal to a line, so taking out the measured
        // channel's drift leaves it as it is
        let m: Vec<f64> = t.iter().map(|t| (w * t).cos()).collect();
        let p: Vec<f64> = t.iter().map(|t| 0.8 * (w * t - phi).cos()).collect();
        let names = vec!["t".to_string(), "road_1".into(), "body_acc".into()];
        let road: Vec<f64> = t.iter().map(|t| 1e-3 * (0.7 * t).sin()).collect();
        let run = MeasuredRun::new("x", &names, &[t.clone(), road, m.clone()], Some(10.0)).unwrap();
        let st = [1.35, 0.69, 0.02, -0.66, -1.32];
        let case = Case::new(Arc::new(run), &st, 0..n, 1e-3, (0.45, 56.0)).unwrap();
        let rss: f64 = m.iter().zip(&p).map(|(a, b)| (a - b).powi(2)).sum();
        let cmp = Comparison {
            sensors: vec![Sensor::default()],
            predicted: vec![p.clone()],
            nmse: vec![rss / case.energy[0]],
            weights: vec![1.0],
        };
        let mut sim = Channels::default();
        for _ in 0..n {
            sim.push(&Sample::default());
        }
        let g = locate(
            &case,
            &cmp,
            &sim,
            &[1e4; 5],
            Bands {
                f_low: 0.5,
                f_high: 50.0,
            },
        )
        .unwrap();
        let c = &g.channels[0];
        // whole periods: the integrals are exact
        let nrmse = (1.0 + 0.64 - 1.6 * phi.cos()).sqrt();
        assert!((c.nrmse - nrmse).abs() < 1e-6, "{} vs {nrmse}", c.nrmse);
        assert!((c.sg_magnitude + 0.2).abs() < 1e-6, "{}", c.sg_magnitude);
        assert!(
            (c.sg_phase - phi / std::f64::consts::PI).abs() < 1e-6,
            "{}",
            c.sg_phase
        );
        // U1 = RMS(p − m) / (RMS(p) + RMS(m)), with m the prepared (drift-free) signal
        let rms_m = frw_core::spectra::rms(&case.measured[0]);
        let rms_e = frw_core::spectra::rms(
            &case.measured[0]
                .iter()
                .zip(&p)
                .map(|(a, b)| a - b)
                .collect::<Vec<f64>>(),
        );
        let u1 = rms_e / (0.8 * 0.5f64.sqrt() + rms_m);
        assert!((c.theil_u1 - u1).abs() < 1e-6, "{} vs {u1}", c.theil_u1);
        let total = c.theil_bias + c.theil_variance + c.theil_covariance;
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        // all of the gap sits in the 2 Hz band
        let top = &g.top_cells[0];
        assert!(
            (top.center - 10f64.powf(0.3)).abs() < 1e-9 && top.share > 0.9,
            "{top:?}"
        );
        // measured minus predicted level there: 20·log10(1/0.8)
        assert!(
            (top.diff_db - 20.0 * 1.25f64.log10()).abs() < 0.05,
            "{}",
            top.diff_db
        );
        // a sine unrelated to the road is not road-coherent
        assert!(!top.significant, "{top:?}");
    }
}
