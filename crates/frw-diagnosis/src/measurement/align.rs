//! Placing a run on its course: the start that best matches the model's response.

use std::sync::Arc;

use rayon::prelude::*;

use crate::diagnose::compare::shaped;
use crate::diagnose::measured::{MeasuredRun, resample};
use crate::error::{Error, Result};
use frw_core::road::Profile;
use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;
use frw_core::travel::{Speed, Travel};
use frw_core::vehicle::STATIONS;

/// Sample rate of the alignment's distance-domain signals (samples per second of
/// travel at the mean speed).
pub(super) const ALIGN_RATE: f64 = 200.0;
/// How far a second alignment looks either way of the first (m).
pub(super) const REALIGN_SPAN: f64 = 0.3;
/// The alignment's band (Hz at the mean speed).
const ALIGN_BAND: (f64, f64) = (0.5, 10.0);

/// The front station's start on `course` (m) and the mean correlation there, for run
/// `run` (its samples valid where `ok`), by the nominal model (see the module docs).
pub fn align(
    run: &MeasuredRun,
    ok: &[bool],
    nominal: &Scenario,
    course: &Arc<Profile>,
    search: Option<[f64; 2]>,
) -> Result<(f64, f64)> {
    let l = nominal.vehicle.stations;
    let wheelbase = l[0] - l[STATIONS - 1];
    let duration = run.duration();
    let total = run.travel.distance(duration);
    let v = total / duration;
    let h = v / ALIGN_RATE;
    let label = &run.label;
    // the model over the whole course at the mean speed
    let span = course.x_end() - course.x_start() - wheelbase - 1.0;
    if span < total {
        return Err(Error::measured(
            label,
            format!(
                "the course profile covers {:.1} m, but the run travels {total:.1} m (and the vehicle is {wheelbase:.2} m long)",
                course.x_end() - course.x_start()
            ),
            "give the whole course profile",
        ));
    }
    let mut sc = nominal.clone();
    sc.run.speed = Speed::Constant(v);
    sc.run.output_rate = ALIGN_RATE;
    let sub = (1.0 / (ALIGN_RATE * 2.5e-3)).ceil();
    sc.run.dt = 1.0 / (ALIGN_RATE * sub);
    sc.run.duration = span / v;
    let sim = Simulation::on_road(&sc, course.clone())?.run_collect()?;
    let first = course.x_start() + wheelbase; // the front station at the sim's t = 0
    // the measured run at ALIGN_RATE-equivalent distance steps
    let m_len = (total / h).floor() as usize + 1;
    let times: Vec<f64> = (0..m_len)
        .map(|j| {
            run.travel
                .time_at(j as f64 * h, duration)
                .unwrap_or(duration)
        })
        .collect();
    let at = |x: &[f64], t: f64| {
        let u = (t * run.fs).clamp(0.0, (run.len - 1) as f64);
        let k = (u as usize).min(run.len - 2);
        x[k] + (u - k as f64) * (x[k + 1] - x[k])
    };
    let okf: Vec<f64> = ok.iter().map(|&b| f64::from(u8::from(b))).collect();
    let mask: Vec<f64> = times
        .iter()
        .map(|&t| if at(&okf, t) > 0.999 { 1.0 } else { 0.0 })
        .collect();
    let rate_in_x = 1.0 / h;
    let band = Some((ALIGN_BAND.0 / v, ALIGN_BAND.1 / v));
    let travel_sim = Travel::Constant(v);
    let s_len = sim.len();
    if s_len < m_len + 2 {
        return Err(Error::measured(
            label,
            "the course is too short for the run".into(),
            "give the whole course",
        ));
    }
    let mut score = vec![0.0; s_len - m_len + 1];
    let used = aligning(run);
    for (c, sensor) in run.sensors.iter().enumerate() {
        if !used[c] {
            continue;
        }
        // band-limit before going to distance steps, so nothing aliases
        let x = &run.channels[c].1;
        let down = if run.fs > 2.0 * ALIGN_RATE {
            let n2 = (run.len as f64 * 2.0 * ALIGN_RATE / run.fs).round() as usize;
            let r = resample(x, n2, 0.45 * 2.0 * ALIGN_RATE / run.fs);
            let f2 = run.fs * n2 as f64 / run.len as f64;
            (r, f2)
        } else {
            (x.clone(), run.fs)
        };
        let at2 = |t: f64| {
            let (y, f2) = (&down.0, down.1);
            let u = (t * f2).clamp(0.0, (y.len() - 1) as f64);
            let k = (u as usize).min(y.len() - 2);
            y[k] + (u - k as f64) * (y[k + 1] - y[k])
        };
        let m: Vec<f64> = times.iter().map(|&t| at2(t)).collect();
        let mm = m.iter().zip(&mask).map(|(a, b)| a * b).sum::<f64>()
            / mask.iter().sum::<f64>().max(1.0);
        let m: Vec<f64> = m.iter().zip(&mask).map(|(a, b)| (a - mm) * b).collect();
        let m = shaped(&m, 0.0, rate_in_x, band);
        let m: Vec<f64> = m.iter().zip(&mask).map(|(a, b)| a * b).collect();
        let s_raw = sensor.si_over(&sim, &travel_sim);
        let sm = s_raw.iter().sum::<f64>() / s_len as f64;
        let s: Vec<f64> = s_raw.iter().map(|x| x - sm).collect();
        let s = shaped(&s, 0.0, rate_in_x, band);
        let num = xcorr(&m, &s);
        let s2: Vec<f64> = s.iter().map(|x| x * x).collect();
        let den_s = xcorr(&mask, &s2);
        let mn = m.iter().map(|x| x * x).sum::<f64>().sqrt();
        for (lag, sc) in score.iter_mut().enumerate() {
            let d = (den_s[lag].max(0.0)).sqrt() * mn;
            if d > 0.0 {
                *sc += (num[lag] / d).abs() / used.iter().filter(|u| **u).count() as f64;
            }
        }
    }
    // lags allowed: the search range, and past the model's first seconds from rest
    let lag_of = |x: f64| (x - first) / h;
    let (lo, hi) = search.map_or((0.0, f64::INFINITY), |[a, b]| (lag_of(a), lag_of(b)));
    let lo = lo.max(2.0 * ALIGN_RATE).max(0.0);
    let best = (0..score.len())
        .filter(|&k| (k as f64) >= lo && (k as f64) <= hi)
        .max_by(|&a, &b| score[a].total_cmp(&score[b]))
        .ok_or_else(|| {
            Error::measured(
                label,
                "the alignment's search range holds no start that fits the run on the course"
                    .into(),
                "widen align.search, or give a longer course",
            )
        })?;
    let frac = if best > 0 && best + 1 < score.len() {
        let (a, b, c) = (score[best - 1], score[best], score[best + 1]);
        let den = a - 2.0 * b + c;
        if den < 0.0 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    let coarse = first + (best as f64 + frac) * h;
    refine(run, ok, nominal, course, coarse, 4.0 * h)
}

/// The start within ±`span` m of `start` that best correlates the model driven with the
/// run's own speed profile with the measured channels (time domain, 0.5–10 Hz, mean
/// magnitude of the channels' correlations), on a grid of 33 starts and a parabola
/// through the best: the constant-speed search above finds the peak to a few
/// centimetres, as the response's phase lag in distance depends on the speed.
fn refine(
    run: &MeasuredRun,
    ok: &[bool],
    nominal: &Scenario,
    course: &Arc<Profile>,
    start: f64,
    span: f64,
) -> Result<(f64, f64)> {
    let fs = ALIGN_RATE.min(run.fs);
    let n2 = ((run.len as f64) * fs / run.fs).round() as usize;
    let fs = run.fs * n2 as f64 / run.len as f64;
    let cut = 0.45 * fs / run.fs;
    let down = |x: &[f64]| {
        if n2 == run.len {
            x.to_vec()
        } else {
            resample(x, n2, cut)
        }
    };
    let okf: Vec<f64> = ok.iter().map(|&b| f64::from(u8::from(b))).collect();
    let mask: Vec<f64> = down(&okf)
        .iter()
        .map(|&m| if m > 0.999 { 1.0 } else { 0.0 })
        .collect();
    let band = Some(ALIGN_BAND);
    let measured: Vec<Vec<f64>> = run
        .channels
        .iter()
        .map(|(_, c)| {
            let d = down(c);
            let m = d.iter().zip(&mask).map(|(a, b)| a * b).sum::<f64>()
                / mask.iter().sum::<f64>().max(1.0);
            let x: Vec<f64> = d.iter().map(|v| v - m).collect();
            shaped(&x, 0.0, fs, band)
        })
        .collect();
    let mut sc = nominal.clone();
    sc.run.speed = match &run.travel {
        Travel::Constant(v) => Speed::Constant(*v),
        Travel::Profile(p) => Speed::Profile {
            t: p.times().to_vec(),
            v: p.speeds().to_vec(),
        },
    };
    sc.run.output_rate = fs;
    let sub = (1.0 / (fs * 2.5e-3)).ceil();
    sc.run.dt = 1.0 / (fs * sub);
    sc.run.duration = (n2 - 1) as f64 / fs;
    let base = Simulation::on_road(&sc, course.clone())?;
    let l0 = nominal.vehicle.stations[0];
    // leave the model's start from rest out of the score
    let skip = (2.0 * fs) as usize;
    let used = aligning(run);
    let n_used = used.iter().filter(|u| **u).count() as f64;
    let score = |s: f64| -> Result<f64> {
        let mut sim = base.clone();
        sim.x0 = s - l0;
        let ch = sim.run_collect()?;
        let mut total = 0.0;
        for (c, sensor) in run.sensors.iter().enumerate() {
            if !used[c] {
                continue;
            }
            let p = sensor.si_over(&ch, &run.travel);
            let pm = p[skip..].iter().sum::<f64>() / (p.len() - skip) as f64;
            let p: Vec<f64> = p.iter().map(|v| v - pm).collect();
            let p = shaped(&p, 0.0, fs, band);
            let m = &measured[c];
            let (mut smp, mut smm, mut spp) = (0.0, 0.0, 0.0);
            for k in skip..n2.min(p.len()) {
                let (a, b) = (m[k] * mask[k], p[k] * mask[k]);
                smp += a * b;
                smm += a * a;
                spp += b * b;
            }
            if smm > 0.0 && spp > 0.0 {
                total += (smp / (smm * spp).sqrt()).abs() / n_used;
            }
        }
        Ok(total)
    };
    // a grid of starts, then a parabola through the best and its neighbours
    let steps = 32;
    let grid: Vec<f64> = (0..=steps)
        .map(|k| start - span + 2.0 * span * k as f64 / steps as f64)
        .collect();
    let scores: Vec<f64> = grid.par_iter().map(|&s| score(s)).collect::<Result<_>>()?;
    let k = (0..scores.len())
        .max_by(|&a, &b| scores[a].total_cmp(&scores[b]))
        .expect("grid");
    let mut best = grid[k];
    if k > 0 && k + 1 < scores.len() {
        let (a, b, c) = (scores[k - 1], scores[k], scores[k + 1]);
        let den = a - 2.0 * b + c;
        if den < 0.0 {
            best += (0.5 * (a - c) / den).clamp(-0.5, 0.5) * (grid[1] - grid[0]);
        }
    }
    Ok((best, score(best)?))
}

/// The channels an alignment correlates: the road wheels' accelerometers when there
/// are any (a wheel follows the road under it nearly in phase below its hop mode, so
/// the model's errors in the hull's response, which shift the hull's phase, do not bias
/// the start), else every channel.
fn aligning(run: &MeasuredRun) -> Vec<bool> {
    let wheel: Vec<bool> = run
        .sensors
        .iter()
        .map(|s| s.family().starts_with("wheel_acc"))
        .collect();
    if wheel.iter().any(|w| *w) {
        wheel
    } else {
        vec![true; run.sensors.len()]
    }
}

/// Σ_j a_j·b_{j+lag} for lag = 0..=b.len() − a.len(), by FFT.
fn xcorr(a: &[f64], b: &[f64]) -> Vec<f64> {
    use num_complex::Complex64;
    let n = (a.len() + b.len()).next_power_of_two();
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(n);
    let inv = planner.plan_fft_inverse(n);
    let mut fa: Vec<Complex64> = a.iter().map(|&x| Complex64::new(x, 0.0)).collect();
    fa.resize(n, Complex64::new(0.0, 0.0));
    let mut fb: Vec<Complex64> = b.iter().map(|&x| Complex64::new(x, 0.0)).collect();
    fb.resize(n, Complex64::new(0.0, 0.0));
    fwd.process(&mut fa);
    fwd.process(&mut fb);
    let mut p: Vec<Complex64> = fa.iter().zip(&fb).map(|(x, y)| x.conj() * y).collect();
    inv.process(&mut p);
    (0..=b.len() - a.len())
        .map(|k| p[k].re / n as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xcorr_finds_a_shift() {
        // a linear congruential sequence: no period within the record
        let mut x: u64 = 12345;
        let b: Vec<f64> = (0..500)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (x >> 33) as f64 / (1u64 << 31) as f64 - 0.5
            })
            .collect();
        let a = b[123..323].to_vec();
        let r = xcorr(&a, &b);
        let best = (0..r.len()).max_by(|&i, &j| r[i].total_cmp(&r[j])).unwrap();
        assert_eq!(best, 123);
    }
}
