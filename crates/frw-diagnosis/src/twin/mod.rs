//! `frw twin`: measured-like runs from a hidden truth, to check the diagnosis blind.
//!
//! A truth model is the nominal scenario with
//! - every base parameter (m_b, I, k_s, c_s, the wheel law's coefficients, c_w) off by a
//!   factor drawn uniformly in [0.95, 1.05];
//! - one hidden effect at a random magnitude within the documented default range
//!   ([`Hidden::ranges`]), or none, or one outside the diagnosis library: a first
//!   free–free bending mode of the hull, or a velocity-squared wheel damper; or a
//!   sensor fault on one channel (a delay of 20–200 ms with a gain error, or a flipped
//!   polarity);
//!
//! and the measurement records at ten times the file rate, low-passes at 0.4 of the file
//! rate and decimates (an anti-alias filter), then adds, per channel, a sensor delay uniform in [0, 4] ms, a gain in
//! [0.98, 1.02], an offset, and coloured noise (white noise through a first-order
//! low-pass at 20 Hz) of 2 % of the channel's RMS. A case is a fit run and a held-out
//! run on different roads (seeds) and speeds. The answer is kept apart from the runs.

pub mod logger;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::Serialize;

use crate::diagnose::candidates::{Effect, apply_recal, recal_params};
use crate::diagnose::compare::{decimate, delayed};
use crate::error::{Error, Result};
use frw_core::channels::Columns;
use frw_core::integrate::rk4_step;
use frw_core::road::RoadClass;
use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;
use frw_core::vehicle::{DOF, STATE_LEN, STATIONS};

/// Every channel a twin can record: [`MEASURED`], then the five wheel loads (N).
pub const RECORDABLE: [&str; 17] = [
    "body_acc",
    "pitch_rate",
    "defl_1",
    "defl_2",
    "defl_3",
    "defl_4",
    "defl_5",
    "wheel_acc_1",
    "wheel_acc_2",
    "wheel_acc_3",
    "wheel_acc_4",
    "wheel_acc_5",
    "load_1",
    "load_2",
    "load_3",
    "load_4",
    "load_5",
];

/// Channels a twin run records by default, besides `t`, `speed` and `road_1`: hull
/// accelerometer and gyro, five suspension displacement sensors, five wheel
/// accelerometers.
pub const MEASURED: &[&str] = RECORDABLE.split_at(12).0;

/// The hidden truth of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Hidden {
    /// No effect: only parameter errors and sensor artefacts.
    None,
    /// One of the diagnosis library's effects.
    Effect(Effect),
    /// Two of them together (e.g. the paper's worked example, preload + contact loss).
    Pair(Effect, Effect),
    /// A hull bending mode, outside the library.
    HullBending,
    /// A velocity-squared wheel damper, `c2·δ̇·|δ̇|` on top of the linear one, outside the
    /// library.
    QuadraticWheelDamper,
    /// One channel's sensor delayed by 20–200 ms, with a gain error of up to ±8 %.
    SensorDelay,
    /// One channel's sensor with its polarity flipped.
    SensorPolarity,
}

impl Hidden {
    /// Its name in answer files (a pair joined by `+`).
    pub fn name(self) -> String {
        match self {
            Hidden::None => "none".into(),
            Hidden::Effect(e) => e.name().into(),
            Hidden::Pair(a, b) => format!("{}+{}", a.name(), b.name()),
            Hidden::HullBending => "hull_bending".into(),
            Hidden::QuadraticWheelDamper => "quadratic_wheel_damper".into(),
            Hidden::SensorDelay => "sensor_delay".into(),
            Hidden::SensorPolarity => "sensor_polarity".into(),
        }
    }

    /// The hidden effect named `s` (`a+b` for a pair).
    pub fn parse(s: &str) -> Result<Hidden> {
        Self::named(s).ok_or_else(|| {
            Error::param(
                "effects",
                s,
                "is not a hidden effect",
                "give none, hull_bending, quadratic_wheel_damper, sensor_delay, sensor_polarity, a candidate name or two joined by +",
            )
        })
    }

    /// Every case [`make_case`] makes when none is named: none, every library effect
    /// that applies to `nominal`, and a hull bending mode outside the library.
    pub fn defaults(nominal: &Scenario) -> Vec<Hidden> {
        std::iter::once(Hidden::None)
            .chain(
                Effect::ALL
                    .into_iter()
                    .filter(|e| e.applies(nominal, &[]))
                    .map(Hidden::Effect),
            )
            .chain(std::iter::once(Hidden::HullBending))
            .collect()
    }

    fn named(s: &str) -> Option<Hidden> {
        match s {
            "none" => Some(Hidden::None),
            "hull_bending" => Some(Hidden::HullBending),
            "quadratic_wheel_damper" => Some(Hidden::QuadraticWheelDamper),
            "sensor_delay" => Some(Hidden::SensorDelay),
            "sensor_polarity" => Some(Hidden::SensorPolarity),
            _ => match s.split_once('+') {
                Some((a, b)) => Some(Hidden::Pair(Effect::parse(a)?, Effect::parse(b)?)),
                None => Effect::parse(s).map(Hidden::Effect),
            },
        }
    }

    /// The library effects it holds.
    pub fn effects(self) -> Vec<Effect> {
        match self {
            Hidden::Effect(e) => vec![e],
            Hidden::Pair(a, b) => vec![a, b],
            Hidden::None
            | Hidden::HullBending
            | Hidden::QuadraticWheelDamper
            | Hidden::SensorDelay
            | Hidden::SensorPolarity => vec![],
        }
    }

    /// Default magnitude ranges: (parameter, low, high, unit). Stop travels are in
    /// multiples of the truth model's RMS suspension deflection without stops.
    pub(crate) fn ranges(self) -> Vec<(&'static str, f64, f64, &'static str)> {
        match self {
            Hidden::Pair(a, b) => [Hidden::Effect(a).ranges(), Hidden::Effect(b).ranges()].concat(),
            Hidden::None
            | Hidden::Effect(Effect::Preload)
            | Hidden::Effect(Effect::ContactLoss)
            | Hidden::SensorPolarity => vec![],
            Hidden::Effect(Effect::BumpStop) => vec![
                ("compression", 1.0, 1.6, "× RMS deflection"),
                ("rebound", 1.2, 2.0, "× RMS deflection"),
                ("stiffness", 4e5, 1.2e6, "N/m"),
            ],
            Hidden::Effect(Effect::DamperAsymmetry) => vec![("rebound_ratio", 2.0, 3.0, "")],
            Hidden::Effect(Effect::Friction) => vec![("force", 400.0, 900.0, "N")],
            Hidden::Effect(Effect::TrackCoupling) => vec![("stiffness", 1.5e5, 4e5, "N/m")],
            Hidden::Effect(Effect::ContactPatch) => vec![("length", 0.25, 0.45, "m")],
            Hidden::Effect(Effect::RubberDamping) => vec![("loss_time", 2e-3, 4e-3, "s")],
            Hidden::HullBending => vec![
                ("frequency", 8.0, 14.0, "Hz"),
                ("damping_ratio", 0.03, 0.06, ""),
            ],
            Hidden::QuadraticWheelDamper => vec![("c2", 5e3, 2e4, "N*s^2/m^2")],
            Hidden::SensorDelay => vec![("delay", 0.02, 0.2, "s"), ("gain_error", -0.08, 0.08, "")],
        }
    }
}

/// How the twin makes its runs.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TwinOptions {
    /// Duration of each run (s).
    pub duration: f64,
    /// Sample rate of the files (Hz).
    pub rate: f64,
    /// Road class of both runs.
    pub class: RoadClass,
    /// Speed range of the fit run (m/s).
    pub fit_speed: (f64, f64),
    /// Speed range of the held-out run (m/s).
    pub holdout_speed: (f64, f64),
    /// Relative RMS of the sensor noise.
    pub noise: f64,
    /// Largest base-parameter error (fraction).
    pub param_error: f64,
    /// Channels recorded (from [`RECORDABLE`]).
    pub channels: Vec<String>,
    /// A test condition `(class, speed m/s)`: the truth is drawn from the options above
    /// as ever (the same seed, the same truth), but both runs drive this road class at
    /// this speed (the held-out run 10 % faster), on roads of their own — the twin of a
    /// test a next-test plan proposes ([`crate::plan`]).
    pub test: Option<(RoadClass, f64)>,
}

impl TwinOptions {
    /// Refuses options no diagnosis could use: runs too short for its lowest band, a
    /// rate no logger has, a noise that is not a fraction of the signal.
    pub fn validate(&self) -> Result<()> {
        if !(self.duration >= 20.0 && self.duration.is_finite()) {
            return Err(Error::param(
                "duration",
                self.duration,
                "is too short: the diagnosis needs at least 20 s after a 3 s warm-up",
                "give at least 20 s",
            ));
        }
        if !(self.rate >= 50.0 && self.rate <= 5000.0) {
            return Err(Error::param(
                "rate",
                self.rate,
                "is not a logger rate",
                "give 50 to 5000 Hz",
            ));
        }
        if !(self.noise >= 0.0 && self.noise <= 0.5) {
            return Err(Error::param(
                "noise",
                self.noise,
                "is not a fraction of each channel's RMS",
                "give 0 to 0.5",
            ));
        }
        Ok(())
    }
}

impl Default for TwinOptions {
    fn default() -> Self {
        TwinOptions {
            duration: 60.0,
            rate: 200.0,
            class: RoadClass::E,
            fit_speed: (8.0, 11.0),
            holdout_speed: (12.0, 15.0),
            noise: 0.02,
            param_error: 0.05,
            channels: MEASURED.iter().map(|c| c.to_string()).collect(),
            test: None,
        }
    }
}

/// What a case hides, for scoring.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Answer {
    /// The hidden effect's name.
    pub effect: String,
    /// Its magnitude, parameter by parameter.
    pub magnitude: Vec<(String, f64)>,
    /// Base-parameter factors (recalibration keys).
    pub base_factors: Vec<(String, f64)>,
    /// Sensor (channel, delay s, gain) of each measured channel.
    pub sensors: Vec<(String, f64, f64)>,
    /// The channel with a sensor fault, for the sensor truths.
    pub fault_channel: Option<String>,
    /// Seeds and speeds of the fit and held-out runs.
    pub runs: Vec<(u64, f64)>,
    /// The truth scenario (without the hull bending and the quadratic wheel damper, which
    /// scenarios cannot express).
    pub truth: Scenario,
}

/// The free–free first bending mode shape of a uniform beam of length `len` centred on
/// the centre of mass, at `x` ahead of it, scaled to 1 at the ends.
pub(crate) fn bending_shape(x: f64, len: f64) -> f64 {
    let (b, s) = (4.730_040_745, 0.982_502_215);
    let u = b * (x / len + 0.5);
    0.5 * (u.cosh() + u.cos() - s * (u.sinh() + u.sin()))
}

/// Hull length for the bending mode (m): an M113-class hull.
pub const HULL_LENGTH: f64 = 4.9;

/// A case's truth and its sensors, before any run is made.
struct Truth {
    answer: Answer,
    /// Indices in [`RECORDABLE`] of the channels recorded.
    picked: Vec<usize>,
    /// Each recorded channel's sensor (delay s, gain).
    sensors: Vec<(f64, f64)>,
    extra: Extra,
    rng: ChaCha20Rng,
}

/// Builds case `seed`: the truth, then its two runs.
pub fn make_case(
    nominal: &Scenario,
    hidden: Hidden,
    seed: u64,
    opt: &TwinOptions,
) -> Result<(Answer, [Columns; 2])> {
    let Truth {
        answer,
        picked,
        sensors,
        extra,
        mut rng,
    } = draw_truth(nominal, hidden, seed, opt)?;
    let mut answer = answer;
    let mut at = opt.clone();
    if let Some((class, v)) = opt.test {
        at.class = class;
        for (k, run) in answer.runs.iter_mut().enumerate() {
            *run = (run.0 + 7919, v * (1.0 + 0.1 * k as f64));
        }
    }
    let mut out = Vec::new();
    for &(road_seed, speed) in &answer.runs {
        let mut sc = answer.truth.clone();
        configure(&mut sc, (road_seed, speed), &at);
        let sim = Simulation::new(&sc, None)?;
        let clean = simulate_truth(&sim, extra, 0.0)?;
        out.push(measure(clean, &picked, &sensors, opt, speed, &mut rng));
    }
    let [a, b]: [Columns; 2] = out.try_into().expect("two runs");
    Ok((answer, [a, b]))
}

/// The truth of case `seed`: base-parameter errors, the hidden effect's magnitude, the
/// sensors, and the two runs' road seeds and speeds.
fn draw_truth(nominal: &Scenario, hidden: Hidden, seed: u64, opt: &TwinOptions) -> Result<Truth> {
    nominal.validate()?;
    opt.validate()?;
    let effects = hidden.effects();
    for (k, e) in effects.iter().enumerate() {
        if !e.applies(nominal, &effects[..k]) {
            return Err(Error::input(format!(
                "effect `{}` does not apply to this nominal model (preload needs mode = \"paper\", contact_loss bilateral contact in physical mode or after preload, and no effect may already be on)",
                e.name()
            )));
        }
    }
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let mut truth = nominal.clone();
    let base = recal_params(nominal);
    let factors: Vec<f64> = base
        .iter()
        .map(|_| 1.0 + opt.param_error * (2.0 * rng.random::<f64>() - 1.0))
        .collect();
    apply_recal(&mut truth, &factors);
    let ranges = hidden.ranges();
    let draws: Vec<f64> = ranges
        .iter()
        .map(|r| r.1 + (r.2 - r.1) * rng.random::<f64>())
        .collect();
    let runs_spec = [
        (rng.random::<u64>() % 1_000_000, opt.fit_speed),
        (rng.random::<u64>() % 1_000_000, opt.holdout_speed),
    ]
    .map(|(s, (lo, hi))| (s, lo + (hi - lo) * rng.random::<f64>()));
    let mut magnitude: Vec<(String, f64)> = ranges
        .iter()
        .zip(&draws)
        .map(|(r, v)| (r.0.to_string(), *v))
        .collect();
    let mut at = 0;
    for e in effects {
        let n = Hidden::Effect(e).ranges().len();
        let d = &draws[at..at + n];
        let values = match e {
            Effect::BumpStop => {
                // travel in multiples of the RMS deflection on the fit run's road
                let mut probe = truth.clone();
                configure(&mut probe, runs_spec[0], opt);
                let ch = Simulation::new(&probe, None)?.run_collect()?;
                let rms = (1..=STATIONS)
                    .map(|i| {
                        frw_core::spectra::rms(ch.get(&format!("defl_{i}")).expect("dictionary"))
                    })
                    .sum::<f64>()
                    / STATIONS as f64;
                magnitude[at].1 = d[0] * rms;
                magnitude[at + 1].1 = d[1] * rms;
                vec![d[0] * rms, d[1] * rms, d[2]]
            }
            _ => d.to_vec(),
        };
        e.apply(&mut truth, &values);
        at += n;
    }
    truth.validate()?;
    let picked: Vec<usize> = opt
        .channels
        .iter()
        .map(|c| {
            RECORDABLE.iter().position(|r| r == c).ok_or_else(|| {
                Error::input(format!(
                    "the twin cannot record channel `{c}`; it records {}",
                    RECORDABLE.join(", ")
                ))
            })
        })
        .collect::<Result<_>>()?;
    if picked.is_empty() {
        return Err(Error::input(
            "the twin needs at least one channel to record".into(),
        ));
    }
    let mut channels: Vec<(f64, f64)> = picked
        .iter()
        .map(|_| {
            (
                0.004 * rng.random::<f64>(),
                1.0 + 0.02 * (2.0 * rng.random::<f64>() - 1.0),
            )
        })
        .collect();
    let fault_channel = match hidden {
        Hidden::SensorDelay | Hidden::SensorPolarity => {
            let k = (rng.random::<u64>() % picked.len() as u64) as usize;
            let (delay, gain) = &mut channels[k];
            if hidden == Hidden::SensorDelay {
                *delay += draws[0];
                *gain *= 1.0 + draws[1];
            } else {
                *gain = -*gain;
            }
            Some(RECORDABLE[picked[k]].to_string())
        }
        _ => None,
    };
    let extra = match hidden {
        Hidden::HullBending => Extra::Bending(draws[0], draws[1]),
        Hidden::QuadraticWheelDamper => Extra::WheelDamper(draws[0]),
        _ => Extra::None,
    };
    let answer = Answer {
        effect: hidden.name(),
        magnitude,
        base_factors: base
            .iter()
            .zip(&factors)
            .map(|(p, f)| (p.key.to_string(), *f))
            .collect(),
        sensors: picked
            .iter()
            .zip(&channels)
            .map(|(&k, (d, g))| (RECORDABLE[k].to_string(), *d, *g))
            .collect(),
        fault_channel,
        runs: runs_spec.to_vec(),
        truth,
    };
    Ok(Truth {
        answer,
        picked,
        sensors: channels,
        extra,
        rng,
    })
}

fn configure(sc: &mut Scenario, (seed, speed): (u64, f64), opt: &TwinOptions) {
    sc.road.class = opt.class;
    sc.road.seed = seed;
    sc.road.profile = None;
    sc.run.speed = speed.into();
    sc.run.duration = opt.duration;
    sc.run.dt = 1.0 / (OVERSAMPLE as f64 * opt.rate);
    sc.run.output_rate = OVERSAMPLE as f64 * opt.rate;
}

/// The truth is integrated and recorded at this multiple of the file rate (a 0.5 ms
/// step at 200 Hz), then low-passed at 0.4 of the file rate and decimated, as a
/// data-acquisition system's anti-alias filter does.
pub const OVERSAMPLE: usize = 10;

/// Low-passes `x` (at the oversampled rate) at 0.4 of the file rate and decimates it.
fn anti_alias(x: &[f64], fs_file: f64) -> Vec<f64> {
    decimate(x, OVERSAMPLE, OVERSAMPLE as f64 * fs_file, 0.4 * fs_file)
}

/// Clean truth channels at every step: times (s), road under the front station (m),
/// [`RECORDABLE`] columns, then the vertical acceleration at the seat (m/s²).
type Clean = (Vec<f64>, Vec<f64>, Vec<Vec<f64>>);

/// A mechanism of the truth outside the scenario's reach.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Extra {
    None,
    /// A hull bending mode: (frequency Hz, damping ratio).
    Bending(f64, f64),
    /// A velocity-squared wheel damper: c2 (N·s²/m²).
    WheelDamper(f64),
}

/// The truth's clean channels at every RK4 step: `(t, road_1, [RECORDABLE])`.
///
/// Accelerations are five-point central differences of the velocity states: a smooth
/// derivative, as a sensor with an analog prefilter sees it, rather than point samples
/// of a force that jumps with the piecewise-linear road's slope (which would alias into
/// every band), and flat to 2·10⁻⁵ in the analysed band. With [`Extra::Bending`], a hull bending mode q of modal
/// mass m_b/4 (the shape above, unit at the ends) is driven by the suspension forces; it
/// deforms the hull above each station (so the suspension deflections) and moves the
/// hull accelerometer at the centre of mass by φ(0)·q. With [`Extra::WheelDamper`], each
/// wheel also feels `c2·δ̇·|δ̇|` (upward, δ̇ the tyre compression rate), and its load
/// includes it.
fn simulate_truth(sim: &Simulation, extra: Extra, seat_x: f64) -> Result<Clean> {
    let (f, zeta, on) = match extra {
        Extra::Bending(f, z) => (f, z, true),
        _ => (1.0, 0.0, false),
    };
    let c2 = match extra {
        Extra::WheelDamper(c) => c,
        _ => 0.0,
    };
    let model = &sim.model;
    let l = model.params.stations;
    let phi: [f64; STATIONS] = std::array::from_fn(|i| bending_shape(l[i], HULL_LENGTH));
    let phi0 = bending_shape(0.0, HULL_LENGTH);
    let mq = model.params.hull_mass / 4.0;
    let w = 2.0 * std::f64::consts::PI * f;
    const N: usize = STATE_LEN + 2;
    let deriv = |t: f64, y: &[f64; N], dy: &mut [f64; N]| -> frw_core::vehicle::StationForces {
        let (zr, vr) = sim.road_at(t);
        let rigid: [f64; STATE_LEN] = std::array::from_fn(|k| y[k]);
        let (q, qd) = (y[STATE_LEN], y[STATE_LEN + 1]);
        let hull = [phi.map(|p| p * q), phi.map(|p| p * qd)];
        let mut d = [0.0; STATE_LEN];
        let mut sf = model.derivatives_deformed(&rigid, &zr, &vr, &hull, &mut d);
        if c2 != 0.0 {
            for i in 0..STATIONS {
                let rate = vr[i] - y[DOF + 2 + i];
                let force = c2 * rate * rate.abs();
                d[DOF + 2 + i] += force / model.params.wheel_mass.0[i];
                sf.load[i] += force;
            }
        }
        dy[..STATE_LEN].copy_from_slice(&d);
        dy[STATE_LEN] = qd;
        dy[STATE_LEN + 1] = if on {
            let modal_force: f64 = (0..STATIONS).map(|i| phi[i] * sf.suspension[i]).sum();
            modal_force / mq - 2.0 * zeta * w * qd - w * w * q
        } else {
            0.0
        };
        sf
    };
    let n = sim.steps as usize + 1;
    let mut y = [0.0; N];
    let mut t_out = Vec::with_capacity(n);
    let mut road = Vec::with_capacity(n);
    // velocities whose differences are the accelerations: hull at the sensor, wheels
    let mut vel: Vec<Vec<f64>> = (0..=STATIONS).map(|_| Vec::with_capacity(n)).collect();
    let mut cols: Vec<Vec<f64>> = (0..=RECORDABLE.len())
        .map(|_| Vec::with_capacity(n))
        .collect();
    let phi_seat = bending_shape(seat_x, HULL_LENGTH);
    let mut seat_vel = Vec::with_capacity(n);
    for step in 0..n {
        let t = step as f64 * sim.dt;
        let mut dy = [0.0; N];
        let sf = deriv(t, &y, &mut dy);
        t_out.push(t);
        road.push(sim.road_under(t)[0]);
        vel[0].push(y[DOF] + phi0 * y[STATE_LEN + 1]);
        seat_vel.push(y[DOF] + seat_x * y[DOF + 1] + phi_seat * y[STATE_LEN + 1]);
        cols[1].push(y[DOF + 1]);
        for i in 0..STATIONS {
            cols[2 + i].push(sf.defl[i]);
            vel[1 + i].push(y[DOF + 2 + i]);
            cols[2 + 2 * STATIONS + i].push(sf.load[i]);
        }
        if step + 1 == n {
            break;
        }
        rk4_step(
            &mut |t, y: &[f64; N], dy: &mut [f64; N]| {
                deriv(t, y, dy);
            },
            t,
            &mut y,
            sim.dt,
        );
        if y.iter().any(|v| !v.is_finite()) {
            return Err(Error::input(format!(
                "the twin's truth diverged at t = {t} s"
            )));
        }
    }
    // the five-point stencil (its gain falls by (ω·dt)⁴/30, 2·10⁻⁵ at 50 Hz with a 0.5 ms
    // step; the two-point difference's (ω·dt)²/6 was 0.4 %, which a fit read as less
    // wheel damping), two-point at the ends
    let diff = |v: &[f64]| -> Vec<f64> {
        let n = v.len();
        (0..n)
            .map(|k| {
                if k >= 2 && k + 2 < n {
                    (v[k - 2] - 8.0 * v[k - 1] + 8.0 * v[k + 1] - v[k + 2]) / (12.0 * sim.dt)
                } else {
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                    (v[b] - v[a]) / ((b - a) as f64 * sim.dt)
                }
            })
            .collect()
    };
    cols[0] = diff(&vel[0]);
    cols[RECORDABLE.len()] = diff(&seat_vel);
    for i in 0..STATIONS {
        cols[2 + STATIONS + i] = diff(&vel[1 + i]);
    }
    Ok((t_out, road, cols))
}

/// What a sensor with `delay` (s) and `gain` logs of clean signal `x` (at `fs_in` Hz)
/// at `fs` Hz: anti-aliased and decimated, delayed, scaled, with an offset and coloured
/// noise of `noise` times its RMS below `band` Hz (the same band whatever the logging
/// rate, so a faster logger is not noisier in the analysed band).
fn record(
    x: &[f64],
    (fs_in, fs, band): (f64, f64, f64),
    (delay, gain): (f64, f64),
    noise: f64,
    rng: &mut ChaCha20Rng,
) -> Vec<f64> {
    let factor = (fs_in / fs).round() as usize;
    let rms = if band < 0.4 * fs {
        frw_core::spectra::rms(&decimate(x, factor, fs_in, band))
    } else {
        0.0
    };
    let x = decimate(x, factor, fs_in, 0.4 * fs);
    let a = (-2.0 * std::f64::consts::PI * 20.0 / fs).exp();
    let rms = if band < 0.4 * fs {
        rms
    } else {
        frw_core::spectra::rms(&x)
    };
    let mut coloured: Vec<f64> = Vec::with_capacity(x.len());
    let mut s = 0.0;
    for _ in 0..x.len() {
        s = a * s + (1.0 - a) * rng.sample::<f64, _>(rand_distr::StandardNormal);
        coloured.push(s);
    }
    let nr = frw_core::spectra::rms(&coloured).max(1e-300);
    let offset = 0.01 * rms * rng.sample::<f64, _>(rand_distr::StandardNormal);
    delayed(&x, delay, fs)
        .iter()
        .zip(&coloured)
        .map(|(v, n)| gain * v + noise * rms * n / nr + offset)
        .collect()
}

fn measure(
    (t, road, mut clean): Clean,
    picked: &[usize],
    sensors: &[(f64, f64)],
    opt: &TwinOptions,
    speed: f64,
    rng: &mut ChaCha20Rng,
) -> Columns {
    let fs = opt.rate;
    let t: Vec<f64> = t.into_iter().step_by(OVERSAMPLE).collect();
    let mut names = vec!["t".to_string(), "speed".into(), "road_1".into()];
    let mut columns = vec![t.clone(), vec![speed; t.len()], anti_alias(&road, fs)];
    for (&k, &sensor) in picked.iter().zip(sensors) {
        let x = std::mem::take(&mut clean[k]);
        let rates = (OVERSAMPLE as f64 * fs, fs, 0.4 * fs);
        columns.push(record(&x, rates, sensor, opt.noise, rng));
        names.push(RECORDABLE[k].to_string());
    }
    Columns { names, columns }
}
