//! A measured run prepared for comparison ([`Case`]): its road and scored window, the
//! measured channels drift-free and band-limited, each channel's weight and sensor
//! priors, and its simulation under any scenario on the run's own road and speed.

use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;

use crate::diagnose::compare::{
    FINE_DELAY, MAX_DELAY, Prior, coarse, decimate, detrend_over, halved, shaped, weights,
    windowed_spectrum,
};
use crate::diagnose::measured::MeasuredRun;
use crate::error::{Error, Result};
use frw_core::antialias::AntiAlias;
use frw_core::channels::Channels;
use frw_core::ensemble::{self, LANES};
use frw_core::road::{FeltRoads, Profile};
use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;

/// A measured run prepared for comparison: its road as a profile and the scored window.
#[derive(Debug, Clone)]
pub struct Case {
    /// The run.
    pub run: Arc<MeasuredRun>,
    /// Its road.
    pub road: Arc<Profile>,
    /// `road` and its contact-patch averages, shared by every simulation on it.
    felt: Arc<FeltRoads>,
    /// Position of the hull's centre of mass on `road` at the first sample (m).
    pub x0: f64,
    /// The road under the front station at every sample (m), for the coherence.
    pub road_front: Vec<f64>,
    /// Samples that count (after the warm-up, before the tail).
    pub window: Range<usize>,
    /// Measured mean of each channel over the window (after the band limit).
    pub mean: Vec<f64>,
    /// Σ (m − m̄)² of each channel over the window.
    pub energy: Vec<f64>,
    /// Each channel's weight in the cost ([`weights`]).
    pub weights: Vec<f64>,
    /// Slope of each measured channel's least-squares line (unit/s), taken out.
    pub slope: Vec<f64>,
    /// Each channel's polarity and coarse delay (set once from the nominal model).
    pub priors: Vec<Prior>,
    /// Largest RK4 step the fit simulations use (s).
    pub dt_max: f64,
    /// The compared band (Hz): both sides are limited to it before any comparison, so
    /// that content the model cannot resolve (road texture beyond the measured road's
    /// resolution, noise beyond the sensors' band) does not count as a gap.
    pub band: (f64, f64),
    /// The measured channels, drift taken out and limited to `band`.
    pub measured: Vec<Vec<f64>>,
    /// Each measured channel's spectrum over `window` (zero outside it), for the fine
    /// delay search ([`super::compare::windowed_spectrum`]).
    pub(crate) spectra: Vec<Vec<num_complex::Complex64>>,
    /// Each measured channel, its line taken out, before [`settled_from`] (what a
    /// simulation's start is blended into, [`Case::prepared`]).
    lead: Vec<Vec<f64>>,
    /// Each channel's samples that count, where data-quality checks masked some
    /// ([`super::quality`]); `None`: every sample of the window.
    pub keep: Vec<Option<Vec<bool>>>,
    /// The logger's anti-alias filter the model's outputs go through before they are
    /// sampled as the run was: as described, else as detected ([`super::logger`]).
    pub logger: AntiAlias,
    /// Where the road was estimated from the channels: what the estimate leaves on each
    /// channel when the model is right (NMSE units, [`super::road_estimate`]); empty for
    /// a measured road.
    pub road_floor: Vec<f64>,
}

impl Case {
    /// Prepares `run` for vehicle `stations`, scoring samples in `window`.
    pub fn new(
        run: Arc<MeasuredRun>,
        stations: &[f64; 5],
        window: Range<usize>,
        dt_max: f64,
        band: (f64, f64),
    ) -> Result<Self> {
        let (road, x0) = run.profile(stations)?;
        let road_front = run.road_front();
        let mut mean = Vec::new();
        let mut energy = Vec::new();
        let mut slope = Vec::new();
        let mut measured = Vec::new();
        let mut lead = Vec::new();
        let settled = settled_from(&window, run.fs);
        for (name, c) in &run.channels {
            let (flat, b) = detrend_over(c, run.fs, &window);
            lead.push(flat[..settled].to_vec());
            let c = shaped(&flat, 0.0, run.fs, Some(band));
            let w = &c[window.clone()];
            let m = w.iter().sum::<f64>() / w.len() as f64;
            let e: f64 = w.iter().map(|v| (v - m) * (v - m)).sum();
            if !(e > 0.0) {
                return Err(Error::MeasuredData {
                    run: run.label.clone(),
                    reason: format!("channel `{name}` is constant over the scored window"),
                    hint: "drop a dead channel from the file".into(),
                });
            }
            mean.push(m);
            energy.push(e);
            slope.push(b);
            measured.push(c);
        }
        let names: Vec<&str> = run.sensors.iter().map(|s| s.family()).collect();
        let spectra = measured
            .iter()
            .map(|m| windowed_spectrum(m, &window))
            .collect();
        let described = run.anti_alias.unwrap_or_default();
        Ok(Case {
            weights: weights(&names),
            priors: vec![Prior::default(); names.len()],
            run,
            felt: Arc::new(FeltRoads::new(Arc::clone(&road))),
            road,
            x0,
            road_front,
            window,
            mean,
            energy,
            slope,
            dt_max,
            band,
            keep: vec![None; names.len()],
            logger: described,
            road_floor: Vec::new(),
            spectra,
            measured,
            lead,
        })
    }

    /// This case on `run`, the same run over another road (a road estimated again): the
    /// road's fields rebuilt, the measured channels and all prepared from them kept.
    pub(crate) fn on_road_of(&self, run: Arc<MeasuredRun>, stations: &[f64; 5]) -> Result<Case> {
        let (road, x0) = run.profile(stations)?;
        Ok(Case {
            road_front: run.road_front(),
            felt: Arc::new(FeltRoads::new(Arc::clone(&road))),
            road,
            x0,
            run,
            ..self.clone()
        })
    }

    /// Whether sample `k` of channel `c` counts (not masked by a data-quality check).
    pub fn kept(&self, c: usize, k: usize) -> bool {
        self.keep[c].as_ref().is_none_or(|m| m[k])
    }

    /// Masks each channel's `ranges` (s, the run's clock), widened by the period of the
    /// band's lowest frequency either way, out of every sum the comparison takes, its
    /// mean and energy taken again over what is left.
    pub(crate) fn exclude(&mut self, ranges: &[Vec<[f64; 2]>]) -> Result<()> {
        let (fs, t0) = (self.run.fs, self.run.t0);
        let smear = mask_smear(self.band.0);
        for (c, rs) in ranges.iter().enumerate() {
            if rs.is_empty() {
                continue;
            }
            let mut keep = vec![true; self.run.len];
            for r in rs {
                let a = (((r[0] - smear - t0) * fs).floor().max(0.0) as usize).min(self.run.len);
                let b = (((r[1] + smear - t0) * fs).ceil().max(0.0) as usize).min(self.run.len);
                keep[a..b].iter_mut().for_each(|k| *k = false);
            }
            let kept: Vec<usize> = self.window.clone().filter(|&k| keep[k]).collect();
            let m = &self.measured[c];
            let mean = kept.iter().map(|&k| m[k]).sum::<f64>() / kept.len().max(1) as f64;
            let e: f64 = kept.iter().map(|&k| (m[k] - mean) * (m[k] - mean)).sum();
            if kept.len() < self.window.len() / 4 || !(e > 0.0) {
                return Err(Error::MeasuredData {
                    run: self.run.label.clone(),
                    reason: format!(
                        "channel `{}` keeps {} of {} samples after masking its clipped and stuck stretches",
                        self.run.channels[c].0,
                        kept.len(),
                        self.window.len()
                    ),
                    hint: "drop the channel, or give a run where the sensor works".into(),
                });
            }
            self.mean[c] = mean;
            self.energy[c] = e;
            self.keep[c] = Some(keep);
        }
        Ok(())
    }

    /// Simulates scenario `sc` on this run's road and speed, sampled as the run is: at
    /// [`OVERSAMPLE`] times the rate, anti-aliased and decimated, as the logger took the
    /// run.
    pub fn simulate(&self, sc: &Scenario) -> Result<Channels> {
        self.simulate_on(sc, self.road.clone())
    }

    /// Simulates every scenario of `scs` as [`Case::simulate`] does, on all threads, and
    /// keeps only the columns the run's sensors read (the others empty): what a fit
    /// compares. When they can share an ensemble (the same road the wheels feel, speed
    /// and rate: a fit's Jacobian columns, its line search, its starts, with or without
    /// the mechanisms of `[effects]`), they run [`LANES`] at a time in lockstep, with the
    /// same numbers.
    pub fn simulate_many(&self, scs: &[Scenario]) -> Vec<Result<Channels>> {
        let keep: Vec<&str> = self
            .run
            .sensors
            .iter()
            .flat_map(|s| s.columns().iter().copied())
            .collect();
        let keep = Some(&keep[..]);
        let sims: Vec<Result<Simulation>> = scs
            .par_iter()
            .map(|sc| self.simulation_at(sc, self.road.clone(), OVERSAMPLE))
            .collect();
        let runs: Vec<Result<Channels>> = if sims.len() < 2 || sims.iter().any(Result::is_err) {
            sims.into_par_iter()
                .map(|s| s.and_then(|s| Ok(s.run_keeping(keep)?)))
                .collect()
        } else {
            let sims: Vec<Simulation> = sims.into_iter().flatten().collect();
            // those that can share go LANES at a time (a patch length's Jacobian column
            // feels another road than the others), each result back in its place
            let mut groups: Vec<Vec<usize>> = Vec::new();
            for k in 0..sims.len() {
                match groups
                    .iter_mut()
                    .find(|g| ensemble::compatible(&sims[g[0]], &sims[k]))
                {
                    Some(g) => g.push(k),
                    None => groups.push(vec![k]),
                }
            }
            // each group's members side by side, run LANES at a time
            let order: Vec<usize> = groups.concat();
            let mut slots: Vec<Option<Simulation>> = sims.into_iter().map(Some).collect();
            let sorted: Vec<Simulation> = order.iter().filter_map(|&k| slots[k].take()).collect();
            let mut chunks = Vec::new();
            let mut at = 0;
            for g in &groups {
                for c in g.chunks(LANES) {
                    chunks.push(at..at + c.len());
                    at += c.len();
                }
            }
            let ran: Vec<Result<Channels>> = chunks
                .par_iter()
                .flat_map_iter(|r| {
                    let group = &sorted[r.clone()];
                    let out = if group.len() > 1 {
                        ensemble::run_keeping(group, keep)
                            .unwrap_or_else(|_| group.iter().map(|s| s.run_keeping(keep)).collect())
                    } else {
                        vec![group[0].run_keeping(keep)]
                    };
                    out.into_iter().map(|r| r.map_err(Error::from))
                })
                .collect();
            let mut runs: Vec<Option<Result<Channels>>> = (0..order.len()).map(|_| None).collect();
            for (&k, r) in order.iter().zip(ran) {
                runs[k] = Some(r);
            }
            runs.into_iter().flatten().collect()
        };
        runs.into_par_iter()
            .map(|r| r.map(|c| self.filtered(c, OVERSAMPLE)))
            .collect()
    }

    /// Simulates `sc` on `road` instead of this run's own (placed as it is), sampled as
    /// the run is.
    pub(crate) fn simulate_on(&self, sc: &Scenario, road: Arc<Profile>) -> Result<Channels> {
        self.simulate_filtered(sc, road, OVERSAMPLE)
    }

    /// [`Case::simulate_on`] with the model's outputs taken at `q` times the run's rate
    /// (or [`OVERSAMPLE`] times, if more), those the sensors read low-passed at its Nyquist
    /// frequency and decimated to it, as a logger's anti-alias filter does: for a road
    /// with texture finer than the run's rate resolves, whose point samples would fold
    /// into the band.
    pub(crate) fn simulate_filtered(
        &self,
        sc: &Scenario,
        road: Arc<Profile>,
        q: usize,
    ) -> Result<Channels> {
        let q = q.max(OVERSAMPLE);
        Ok(self.filtered(self.simulation_at(sc, road, q)?.run_collect()?, q))
    }

    /// `fine`, a simulation sampled at `q` times the run's rate, at the run's rate as the
    /// logger took it ([`Case::sampled`] with the case's own filter).
    fn filtered(&self, fine: Channels, q: usize) -> Channels {
        self.sampled(&fine, q, &self.logger)
    }

    /// `fine`, a simulation sampled at `q` times the run's rate, at the run's rate through
    /// anti-alias filter `logger`: the columns the sensors read through the filter's
    /// analog sections, if it has them (at the fine rate), then point samples where
    /// `logger` takes them and the run is at its logged rate, else low-passed and
    /// decimated (by [`halved`]'s filter for q = 2, else at the run's Nyquist frequency
    /// by [`decimate`]: a linear-phase FIR, or a run resampled to the analysis rate as its
    /// measured channels were); the columns no sensor reads as point samples.
    pub fn sampled(&self, fine: &Channels, q: usize, logger: &AntiAlias) -> Channels {
        let fs = self.run.fs;
        let read = |name: &str| self.run.sensors.iter().any(|s| s.columns().contains(&name));
        let sections = logger.sections(q as f64 * fs);
        let point = *logger != AntiAlias::LinearPhase && !self.run.resampled;
        let columns = fine
            .columns
            .iter()
            .zip(frw_core::channels::NAMES)
            .map(|(x, name)| {
                if name == "t" || !read(name) {
                    return x.iter().step_by(q).copied().collect();
                }
                let analog = sections.as_ref().map(|s| s.filter(x));
                let x = analog.as_deref().unwrap_or(x);
                if point {
                    x.iter().step_by(q).copied().collect()
                } else if q == 2 {
                    halved(x)
                } else {
                    decimate(x, q, q as f64 * fs, 0.5 * fs)
                }
            })
            .collect();
        Channels { columns }
    }

    /// Simulates `sc` on this run's road at [`OVERSAMPLE`] times its rate, the outputs
    /// not yet sampled as the logger took them ([`Case::sampled`] does that).
    pub(crate) fn simulate_fine(&self, sc: &Scenario) -> Result<Channels> {
        Ok(self
            .simulation_at(sc, self.road.clone(), OVERSAMPLE)?
            .run_collect()?)
    }

    /// The simulation of `sc` on `road`, placed as this run is, sampled at `q` times the
    /// run's rate.
    fn simulation_at(&self, sc: &Scenario, road: Arc<Profile>, q: usize) -> Result<Simulation> {
        let run = &self.run;
        let mut sc = sc.clone();
        let rate = q as f64 * run.fs;
        let sub = (1.0 / (rate * self.dt_max)).ceil().max(1.0);
        sc.run.output_rate = rate;
        sc.run.dt = 1.0 / (rate * sub);
        sc.run.duration = run.duration();
        // the run's own travel, shared (a speed profile is not rebuilt per simulation),
        // and on its own road the patch's average computed once
        let mut sim = if Arc::ptr_eq(&road, self.felt.road()) {
            Simulation::on_felt_roads(&sc, &self.felt, run.travel.clone())?
        } else {
            Simulation::on_road_with(&sc, road, run.travel.clone())?
        };
        // where the run starts on its road (see MeasuredRun::profile)
        sim.x0 = self.x0;
        Ok(sim)
    }

    /// What sensor `c`'s virtual twin reads in simulation `sim`, drift taken out and
    /// limited to the band as the measured channel is, with the slope taken out (unit/s).
    pub fn simulated(&self, sim: &Channels, c: usize) -> (Vec<f64>, f64) {
        let (flat, b) = self.prepared(sim, c);
        (shaped(&flat, 0.0, self.run.fs, Some(self.band)), b)
    }

    /// What sensor `c`'s virtual twin reads in simulation `sim`, before the band limit:
    /// the line through its scored window taken out (unit/s, its slope), and its samples
    /// before [`settled_from`] the window blended into the measured channel's (with the
    /// channel's polarity) by a raised cosine over [`BLEND_SECONDS`].
    ///
    /// The model starts at rest where the vehicle was already driving, so a simulation's
    /// first seconds differ from the measurement by a transient the warm-up leaves out of
    /// every score. The band limit is a mask of the whole record's spectrum, whose lower
    /// edge's kernel falls off only as 1/t: that transient would spread from the start
    /// into the scored window and wrap around into its last seconds. On an independent
    /// null's held-out run at 1 kHz, every channel's residual rose over the window's last
    /// 15 s to 7–40× its middle level at 0.4 Hz (the band's lower edge), read as a
    /// mechanism that is not stationary. Nothing before the blend is scored, nor shifted
    /// into the window by any delay searched.
    pub(crate) fn prepared(&self, sim: &Channels, c: usize) -> (Vec<f64>, f64) {
        let raw = self.run.sensors[c].si_over(sim, &self.run.travel);
        let (mut flat, b) = detrend_over(&raw, self.run.fs, &self.window);
        let lead = &self.lead[c];
        let ramp = ((BLEND_SECONDS * self.run.fs).round() as usize).clamp(1, lead.len().max(1));
        let polarity = self.priors[c].polarity;
        let start = lead.len().saturating_sub(ramp);
        for (k, (s, m)) in flat.iter_mut().zip(lead).enumerate() {
            let a = if k < start {
                0.0
            } else {
                (0.5 * std::f64::consts::PI * (k - start) as f64 / ramp as f64)
                    .sin()
                    .powi(2)
            };
            *s = a * *s + (1.0 - a) * polarity * m;
        }
        (flat, b)
    }

    /// Each channel's polarity and coarse delay as simulation `sim` makes them
    /// ([`coarse`]).
    pub(crate) fn priors_for(&self, sim: &Channels) -> Vec<Prior> {
        (0..self.measured.len())
            .map(|c| {
                let (s, _) = self.simulated(sim, c);
                coarse(&self.measured[c], &s, &self.window, self.run.fs)
            })
            .collect()
    }

    /// Sets each channel's polarity and coarse delay from simulation `sim`
    /// ([`Self::priors_for`]).
    pub(crate) fn set_priors(&mut self, sim: &Channels) {
        self.priors = self.priors_for(sim);
    }

    /// The weighted sum of per-channel values `v` (the cost's form).
    pub fn weighted(&self, v: &[f64]) -> f64 {
        v.iter().zip(&self.weights).map(|(a, w)| a * w).sum()
    }
}
/// Length (s) of the raised cosine over which a simulation's start is blended into the
/// measured channel ([`Case::prepared`]).
pub const BLEND_SECONDS: f64 = 1.0;

/// The first sample a delay of up to [`MAX_DELAY`] + [`FINE_DELAY`] can shift into
/// scored `window` at rate `fs` (Hz): before it, a simulation is blended into the
/// measurement ([`Case::prepared`]).
pub(crate) fn settled_from(window: &Range<usize>, fs: f64) -> usize {
    window
        .start
        .saturating_sub(((MAX_DELAY + FINE_DELAY) * fs).ceil() as usize)
}

/// The multiple of the run's rate every model output is sampled at before its anti-alias
/// filter and decimation, as a logger takes a run. A kink in a force law (a stop, a damper
/// that switches between compression and rebound, dry friction, a wheel that lifts off)
/// spreads the response past any Nyquist frequency, its harmonics falling off as f⁻²:
/// point samples at the run's rate fold those between 0.5 and 1 of it into the band. A
/// noise-free damper-asymmetry twin, on a road the measured profile resolves, diagnosed
/// at its own truth: the wheel accelerometers left 2.0 % NRMSE sampled at the run's rate
/// (0.5 % for a twin with no effect), 0.7 % at twice it and 0.3 % at four times. Every
/// hypothesis is sampled alike, so none gains from the filter alone.
pub const OVERSAMPLE: usize = 2;

/// How far (s) a masked stretch is widened either way: the band limit, whose lowest edge
/// is `band_low` (Hz), smears a bridged stretch over about one period of it.
pub(crate) fn mask_smear(band_low: f64) -> f64 {
    1.0 / band_low
}
