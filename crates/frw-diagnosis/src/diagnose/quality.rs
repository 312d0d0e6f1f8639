//! Data quality before any fit: a sensor problem is never fitted with physics.
//!
//! Every measured channel of every run is checked at the rate it was logged, before it
//! is resampled or band-limited (a low-pass would smear a flat top into its
//! neighbours):
//!
//! - **Clipping**: samples piling up at an extreme. Of the samples within
//!   [`CLIP_BAND`] of the range from the maximum (or minimum), there are at least
//!   [`CLIP_MIN`] of the run (and 8), and at least [`CLIP_PILE`] times as many as in the
//!   next band inwards, in at least [`CLIP_VISITS`] visits apart by more than half the
//!   signal's mean period (from its mean-crossings): a tail thins out
//!   towards its extreme and its maximum is reached once, a saturated sensor's flat tops
//!   pile up there again and again, with or without noise on them.
//! - **Stuck values**: the same value repeated for at least [`STUCK_SECONDS`] (and 20
//!   samples), or a stretch of that length whose standard deviation, in
//!   [`STUCK_SECONDS`] windows, is below [`STUCK_RATIO`] of the channel's median window's
//!   (a stuck reading with noise on it).
//! - **Spikes**: samples further than [`SPIKE_MADS`] robust deviations (and
//!   [`SPIKE_SDS`] standard deviations of the channel) from the median of their six
//!   neighbours, far from both neighbours while those agree with each other, in runs of
//!   at most three samples whose three neighbours either side are ordinary (within eight
//!   robust deviations): a sharp physical peak has company, a spike has none.
//! - **A noisy channel**: its high-frequency noise (the second difference's standard
//!   deviation over √6, a white-noise estimator) more than [`NOISY_RATIO`] times the
//!   median of its siblings' (the same quantity at the other stations, three at least).
//! - Dropouts are handled where the logger's files are read (the measurement
//!   description's `[dropouts]`).
//!
//! Clipped samples and stuck stretches are **masked** out of the cost, widened by
//! [`MASK_MARGIN`] either side (and, once the band is known, by the period of its lowest
//! frequency, for the band limit's smear), and bridged by a straight line
//! so that the band limit does not ring; a channel with more than [`DROP_FRACTION`]
//! masked on any run is **dropped**. Spikes are **repaired** (each replaced by its local
//! median). A noisy channel is **noted**. The report names the channel, the problem and
//! its time ranges. The false-alarm rate of each check is measured on null cases by
//! `benches/independent.py --nulls`.

use serde::Serialize;

use crate::diagnose::measured::MeasuredRun;

/// Share of the range at either extreme where clipped samples pile up.
pub const CLIP_BAND: f64 = 0.02;
/// Least share of the run's samples in that band for a clip.
pub const CLIP_MIN: f64 = 0.002;
/// Least ratio of the extreme band's count over the next band's.
pub const CLIP_PILE: f64 = 3.0;
/// Least separate visits to the extreme band for a clip.
pub const CLIP_VISITS: usize = 3;
/// Shortest stuck stretch (s).
pub const STUCK_SECONDS: f64 = 0.5;
/// Window standard deviation, over the median window's, below which a stretch is stuck.
pub const STUCK_RATIO: f64 = 0.05;
/// Robust deviations from the local median beyond which a sample is a spike.
pub const SPIKE_MADS: f64 = 12.0;
/// Standard deviations of the channel a spike must also stand from its neighbours.
pub const SPIKE_SDS: f64 = 3.0;
/// High-frequency noise over the siblings' median beyond which a channel is noisy.
pub const NOISY_RATIO: f64 = 5.0;
/// Time masked either side of a clipped or stuck stretch (s).
pub const MASK_MARGIN: f64 = 0.25;
/// Share of a run masked beyond which the channel is dropped.
pub const DROP_FRACTION: f64 = 0.5;

/// What is wrong with a channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Problem {
    /// Samples pile up at an extreme: the sensor saturates.
    Clipping,
    /// The reading stops changing.
    Stuck,
    /// Isolated samples far from their neighbours.
    Spikes,
    /// Its noise is far above its siblings'.
    Noisy,
}

/// What was done about it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Left out of the cost over its time ranges.
    Masked,
    /// The channel was left out of the diagnosis.
    Dropped,
    /// The samples were replaced by their local median.
    Repaired,
    /// Reported only.
    Noted,
}

/// One data-quality finding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// Run label.
    pub run: String,
    /// Channel.
    pub channel: String,
    /// The problem.
    pub problem: Problem,
    /// Time ranges `[start, end]` (s, the run's clock), at most 20.
    pub ranges: Vec<[f64; 2]>,
    /// Share of the run's samples affected.
    pub fraction: f64,
    /// What was done.
    pub action: Action,
    /// In words.
    pub detail: String,
}

/// Stretches `[a, b)` of consecutive `true`.
fn stretches(flag: &[bool]) -> Vec<(usize, usize)> {
    let mut out = vec![];
    let mut start = None;
    for (k, &f) in flag.iter().chain(std::iter::once(&false)).enumerate() {
        match (f, start) {
            (true, None) => start = Some(k),
            (false, Some(a)) => {
                out.push((a, k));
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// The samples of `x` piled up at an extreme, if it clips, and the level(s) in words.
fn clipped(x: &[f64]) -> Option<(Vec<bool>, String)> {
    let n = x.len();
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let range = hi - lo;
    if !(range > 0.0) {
        return None;
    }
    let w = CLIP_BAND * range;
    let mean = x.iter().sum::<f64>() / n as f64;
    let crossings = x
        .windows(2)
        .filter(|p| (p[0] - mean) * (p[1] - mean) < 0.0)
        .count()
        .max(1);
    let half_period = (n / crossings).max(2);
    let need = (CLIP_MIN * n as f64).max(8.0);
    let mut flag = vec![false; n];
    let mut words = vec![];
    for (edge, sign) in [(hi, 1.0), (lo, -1.0)] {
        let depth = |v: f64| sign * (edge - v);
        let top = x.iter().filter(|&&v| depth(v) <= w).count();
        let next = x
            .iter()
            .filter(|&&v| depth(v) > w && depth(v) <= 2.0 * w)
            .count();
        // separate visits to the extreme band (apart by more than half the signal's mean
        // period, from its mean-crossings): the maximum of a random signal is reached
        // once, a saturated sensor's again and again
        let visits = {
            let gap = half_period;
            let mut count = 0;
            let mut last: Option<usize> = None;
            for (k, &v) in x.iter().enumerate() {
                if depth(v) <= w {
                    if last.is_none_or(|l| k - l > gap) {
                        count += 1;
                    }
                    last = Some(k);
                }
            }
            count
        };
        if top as f64 >= need
            && top as f64 >= CLIP_PILE * next.max(1) as f64
            && visits >= CLIP_VISITS
        {
            for (f, &v) in flag.iter_mut().zip(x) {
                *f |= depth(v) <= w;
            }
            words.push(format!("{edge:.4e}"));
        }
    }
    (!words.is_empty()).then(|| (flag, format!("at {}", words.join(" and "))))
}

/// The samples of `x` (at `fs`) in stuck stretches, if any.
fn stuck(x: &[f64], fs: f64) -> Option<Vec<bool>> {
    let n = x.len();
    let min_len = ((STUCK_SECONDS * fs).round() as usize).max(20);
    let mut flag = vec![false; n];
    // exact repeats
    let same: Vec<bool> = (0..n).map(|k| k > 0 && x[k] == x[k - 1]).collect();
    for (a, b) in stretches(&same) {
        if b - a + 1 >= min_len {
            flag[a.saturating_sub(1)..b]
                .iter_mut()
                .for_each(|f| *f = true);
        }
    }
    // a collapse of the window standard deviation (stuck, with noise on it)
    let len = min_len;
    let sds: Vec<f64> = x
        .chunks_exact(len)
        .map(|c| {
            let m = c.iter().sum::<f64>() / len as f64;
            (c.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / len as f64).sqrt()
        })
        .collect();
    if sds.len() >= 8 {
        let mut sorted = sds.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let low: Vec<bool> = sds.iter().map(|&s| s < STUCK_RATIO * median).collect();
        for (a, b) in stretches(&low) {
            if b - a >= 2 {
                flag[a * len..b * len].iter_mut().for_each(|f| *f = true);
            }
        }
    }
    flag.iter().any(|&f| f).then_some(flag)
}

/// The median of each sample's six neighbours (itself left out), and each sample's
/// deviation from it.
fn local_median(x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    let med: Vec<f64> = (0..n)
        .map(|k| {
            // at most six neighbours, on the stack: this runs for every logged sample
            let mut buf = [0.0; 6];
            let mut len = 0;
            for j in (k.saturating_sub(3)..(k + 4).min(n)).filter(|&j| j != k) {
                buf[len] = x[j];
                len += 1;
            }
            let v = &mut buf[..len];
            v.sort_unstable_by(f64::total_cmp);
            let h = len / 2;
            if len.is_multiple_of(2) {
                0.5 * (v[h - 1] + v[h])
            } else {
                v[h]
            }
        })
        .collect();
    let d = x.iter().zip(&med).map(|(a, b)| a - b).collect();
    (med, d)
}

/// Spikes of `x`: each spike sample's local median with the spikes left out.
fn spikes(x: &[f64]) -> Vec<(usize, f64)> {
    let n = x.len();
    if n < 16 {
        return vec![];
    }
    let (med, d) = local_median(x);
    let mut abs: Vec<f64> = d.iter().map(|v| v.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let mean = x.iter().sum::<f64>() / n as f64;
    let sd = (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64).sqrt();
    // a spike stands out of the noise and matters against the signal
    let scale = (1.4826 * abs[n / 2]).max(0.02 * sd);
    if !(scale > 0.0) {
        return vec![];
    }
    // the first and last three samples have one-sided neighbours: not judged
    let far: Vec<bool> = d
        .iter()
        .enumerate()
        .map(|(k, v)| {
            k >= 3
                && k + 3 < n
                && v.abs() > (SPIKE_MADS * scale).max(SPIKE_SDS * sd)
                // far from both neighbours, which agree with each other: a sharp physical
                // peak is a bump over several samples, a spike stands alone
                && (x[k] - 0.5 * (x[k - 1] + x[k + 1])).abs() > 0.8 * v.abs()
                && (x[k - 1] - x[k + 1]).abs() < 0.25 * v.abs()
        })
        .collect();
    // the neighbours are judged with the candidates replaced: a spike sits in its
    // neighbours' medians too, and two spikes may be close
    let mut clean = x.to_vec();
    for k in (0..n).filter(|&k| far[k]) {
        clean[k] = med[k];
    }
    let (med, d) = local_median(&clean);
    // a spike stands alone: its neighbours are ordinary (a sharp physical peak is not)
    let quiet = |a: usize, b: usize| {
        (a.saturating_sub(3)..(b + 3).min(n))
            .filter(|&j| (j < a || j >= b) && !far[j])
            .all(|j| d[j].abs() < 8.0 * scale)
    };
    stretches(&far)
        .into_iter()
        .filter(|&(a, b)| b - a <= 3 && quiet(a, b))
        .flat_map(|(a, b)| (a..b).map(|k| (k, med[k])).collect::<Vec<_>>())
        .collect()
}

/// High-frequency noise of `x`: the second difference's standard deviation over √6.
fn hf_noise(x: &[f64]) -> f64 {
    let d: Vec<f64> = x.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect();
    let m = d.iter().sum::<f64>() / d.len().max(1) as f64;
    (d.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / d.len().max(1) as f64 / 6.0).sqrt()
}

/// Flagged samples of a run of `n` at `fs` widened by [`MASK_MARGIN`].
fn widened(flag: &[bool], fs: f64) -> Vec<bool> {
    let m = (MASK_MARGIN * fs).round() as usize;
    let n = flag.len();
    let mut out = vec![false; n];
    for (a, b) in stretches(flag) {
        out[a.saturating_sub(m)..(b + m).min(n)]
            .iter_mut()
            .for_each(|f| *f = true);
    }
    out
}

/// The ranges (s) of `flag` on a clock starting at `t0` at rate `fs`, at most 20.
fn ranges(t0: f64, fs: f64, flag: &[bool]) -> Vec<[f64; 2]> {
    stretches(flag)
        .into_iter()
        .take(20)
        .map(|(a, b)| [t0 + a as f64 / fs, t0 + b as f64 / fs])
        .collect()
}

/// Checks every channel of `run`, repairs its spikes, bridges its clipped and stuck
/// stretches by straight lines, and returns the findings with each channel's masked
/// ranges (s, widened by [`MASK_MARGIN`]).
pub(crate) fn inspect(run: &mut MeasuredRun) -> (Vec<Finding>, Vec<Vec<[f64; 2]>>) {
    let mut findings = vec![];
    let mut masks = vec![vec![]; run.channels.len()];
    // spikes first: they would raise a channel's high-frequency noise
    let fixes: Vec<Vec<(usize, f64)>> = run.channels.iter().map(|(_, x)| spikes(x)).collect();
    for ((_, x), fix) in run.channels.iter_mut().zip(&fixes) {
        for &(k, v) in fix {
            x[k] = v;
        }
    }
    let noise: Vec<f64> = run.channels.iter().map(|(_, x)| hf_noise(x)).collect();
    let family = |name: &str| {
        name.trim_end_matches(|c: char| c.is_ascii_digit())
            .to_string()
    };
    let fs = run.fs;
    let n = run.len;
    for c in 0..run.channels.len() {
        let name = run.channels[c].0.clone();
        let (label, t0) = (run.label.clone(), run.t0);
        let finding = |problem, flag: &[bool], action, detail: String| Finding {
            run: label.clone(),
            channel: name.clone(),
            problem,
            ranges: ranges(t0, fs, flag),
            fraction: flag.iter().filter(|&&f| f).count() as f64 / n as f64,
            action,
            detail,
        };
        if !fixes[c].is_empty() {
            let mut flag = vec![false; n];
            for &(k, _) in &fixes[c] {
                flag[k] = true;
            }
            findings.push(finding(
                Problem::Spikes,
                &flag,
                Action::Repaired,
                format!(
                    "{} spike sample(s) beyond {SPIKE_MADS} robust deviations of their neighbours, each replaced by its local median",
                    fixes[c].len()
                ),
            ));
        }
        let x = &run.channels[c].1;
        let mut bad = vec![false; n];
        if let Some((flag, level)) = clipped(x) {
            let share = flag.iter().filter(|&&f| f).count() as f64 / n as f64;
            findings.push(finding(
                Problem::Clipping,
                &flag,
                Action::Masked,
                format!(
                    "{:.1} % of the samples pile up {level} (the sensor saturates); masked out of the cost",
                    100.0 * share
                ),
            ));
            bad.iter_mut().zip(&flag).for_each(|(b, f)| *b |= f);
        }
        if let Some(flag) = stuck(x, fs) {
            let secs = flag.iter().filter(|&&f| f).count() as f64 / fs;
            findings.push(finding(
                Problem::Stuck,
                &flag,
                Action::Masked,
                format!(
                    "the reading stops changing for {secs:.1} s in all; masked out of the cost"
                ),
            ));
            bad.iter_mut().zip(&flag).for_each(|(b, f)| *b |= f);
        }
        let siblings: Vec<f64> = (0..run.channels.len())
            .filter(|&o| o != c && family(&run.channels[o].0) == family(&name))
            .map(|o| noise[o])
            .collect();
        if siblings.len() >= 2 && name.ends_with(|ch: char| ch.is_ascii_digit()) {
            let mut s = siblings.clone();
            s.sort_by(f64::total_cmp);
            let median = s[s.len() / 2];
            if median > 0.0 && noise[c] > NOISY_RATIO * median {
                findings.push(finding(
                    Problem::Noisy,
                    &vec![true; n],
                    Action::Noted,
                    format!(
                        "its high-frequency noise is {:.1}× the median of its {} siblings'",
                        noise[c] / median,
                        siblings.len()
                    ),
                ));
            }
        }
        if bad.iter().any(|&b| b) {
            let wide = widened(&bad, fs);
            bridge(&mut run.channels[c].1, &wide);
            masks[c] = stretches(&wide)
                .into_iter()
                .map(|(a, b)| [t0 + a as f64 / fs, t0 + b as f64 / fs])
                .collect();
        }
    }
    (findings, masks)
}

/// `x` with each flagged stretch replaced by the straight line between its neighbours.
fn bridge(x: &mut [f64], flag: &[bool]) {
    let n = x.len();
    for (a, b) in stretches(flag) {
        let left = if a > 0 {
            x[a - 1]
        } else if b < n {
            x[b]
        } else {
            0.0
        };
        let right = if b < n { x[b] } else { left };
        let len = (b - a + 1) as f64;
        for k in a..b {
            let u = (k - a + 1) as f64 / len;
            x[k] = left + u * (right - left);
        }
    }
}

/// Share of the run `span` (s, its first and last sample's times) that `ranges` (s)
/// cover once each is widened by `smear` (s) either way, as the comparison masks them
/// ([`crate::diagnose::case::Case::exclude`]): many short clipped stretches can mask
/// a whole channel.
pub(crate) fn masked_share(ranges: &[[f64; 2]], span: [f64; 2], smear: f64) -> f64 {
    let mut widened: Vec<[f64; 2]> = ranges
        .iter()
        .map(|r| [(r[0] - smear).max(span[0]), (r[1] + smear).min(span[1])])
        .filter(|r| r[1] > r[0])
        .collect();
    widened.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let (mut covered, mut end) = (0.0, f64::NEG_INFINITY);
    for r in widened {
        let start = r[0].max(end);
        if r[1] > start {
            covered += r[1] - start;
        }
        end = end.max(r[1]);
    }
    covered / (span[1] - span[0]).max(1e-12)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(n: usize, fs: f64) -> Vec<f64> {
        // a random-phase sum of sines: Gaussian-like, not a pure tone
        (0..n)
            .map(|k| {
                let t = k as f64 / fs;
                (1..40)
                    .map(|j| {
                        let f = 0.3 * j as f64;
                        (2.0 * std::f64::consts::PI * f * t + 1.7 * (j * j) as f64).sin()
                            / (1.0 + 0.1 * j as f64)
                    })
                    .sum::<f64>()
            })
            .collect()
    }

    #[test]
    fn clean_signals_raise_nothing_and_faults_are_found() {
        let (fs, n) = (200.0, 12_000);
        let x = signal(n, fs);
        assert!(clipped(&x).is_none());
        assert!(stuck(&x, fs).is_none());
        assert!(spikes(&x).is_empty());
        let sd = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        let c: Vec<f64> = x.iter().map(|v| v.clamp(-1.5 * sd, 1.5 * sd)).collect();
        let (flag, _) = clipped(&c).expect("clipped");
        assert!(flag.iter().filter(|&&f| f).count() > n / 50);
        let mut s = x.clone();
        let held = s[3000];
        s[3000..3600].iter_mut().for_each(|v| *v = held);
        let flag = stuck(&s, fs).expect("stuck");
        assert!(flag[3300] && !flag[5000]);
        let mut p = x.clone();
        p[777] += 30.0 * sd;
        assert_eq!(
            spikes(&p).iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![777]
        );
        // two spikes three samples apart: each sits in the other's neighbourhood
        p[780] -= 20.0 * sd;
        assert_eq!(
            spikes(&p).iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![777, 780]
        );
    }

    #[test]
    fn the_masked_share_counts_the_widening_once() {
        let span = [10.0, 69.0];
        // 0.1 s stretches every 3 s: 3 % of the run raw, all of it once widened by 2 s
        let short: Vec<[f64; 2]> = (0..20)
            .map(|k| [10.0 + 3.0 * k as f64, 10.1 + 3.0 * k as f64])
            .collect();
        assert!((masked_share(&short, span, 0.0) - 2.0 / 59.0).abs() < 1e-9);
        assert!((masked_share(&short, span, 2.0) - 1.0).abs() < 1e-9);
        // overlaps are counted once, and the run's ends clip the widening
        let two = [[9.0, 12.0], [11.0, 13.0]];
        assert!((masked_share(&two, span, 1.0) - 4.0 / 59.0).abs() < 1e-9);
    }
}
