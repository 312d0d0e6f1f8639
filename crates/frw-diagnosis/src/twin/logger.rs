//! Logger-style twins: the same kind of hidden truth as [`super::make_case`], written the
//! way a ride test's data logger writes it, together with the same runs in the ideal
//! layout, so the two can be diagnosed side by side.
//!
//! Both runs drive one course (a synthetic road, written as its own `x, z` file) at
//! start distances the files do not say, at a speed that varies by ±20 % along the run
//! (a sine over 1.3 periods of the run, random phase). The logger records at
//! [`LOGGER_RATE`] with its own names and units: the seat accelerometer (x = 0.5 m, in g
//! with gravity) for the hull's, the pitch gyro in deg/s, potentiometers in mm with a
//! zero offset, wheel accelerometers in g, load cells in kN, and the speed in km/h; the
//! fit run loses 2 s of every channel (rows missing). The ideal-layout version is the
//! same truth on the same course, sampled at the twin's rate with dictionary names, SI
//! units, the hull accelerometer at the centre of mass, the road under the front station
//! and the speed as a column.

use std::sync::Arc;

use rand::RngExt;

use super::{OVERSAMPLE, RECORDABLE, Truth, TwinOptions, draw_truth, record, simulate_truth};
use crate::diagnose::compare::decimate;
use crate::error::{Error, Result};
use crate::measurement::{
    AlignSpec, Between, CourseSpec, DropoutSpec, LoggerSpec, MeasurementSpec, Role, RunSpec,
    SpeedKind, SpeedSpec, TimeSpec,
};
use crate::twin::{Answer, Hidden};
use frw_core::channels::Columns;
use frw_core::scenario::Scenario;
use frw_core::sensors::{G, Kind, SensorSpec};
use frw_core::simulate::Simulation;
use frw_core::travel::Speed;

/// The logger's sample rate (Hz).
pub const LOGGER_RATE: f64 = 1000.0;
/// The seat accelerometer's position (m ahead of the centre of mass).
pub const SEAT_X: f64 = 0.5;
/// Length of the fit run's dropout (s).
pub const DROPOUT: f64 = 2.0;

/// A logger-style case.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggerCase {
    /// The fit and held-out runs as the logger writes them.
    pub runs: [Columns; 2],
    /// The course profile: x (m), z (m).
    pub course: (Vec<f64>, Vec<f64>),
    /// The measurement description of the runs (files `<id>_fit.csv`,
    /// `<id>_holdout.csv`, `<id>_course.csv`).
    pub spec: MeasurementSpec,
    /// The same runs in the ideal layout.
    pub ideal: [Columns; 2],
    /// The true starts of the front station on the course (m), for scoring the
    /// alignment (not in the files).
    pub starts: [f64; 2],
}

/// The logger's name, sensor description and SI → raw conversion of a recordable
/// channel.
fn logger_sensor(name: &str) -> (String, SensorSpec) {
    let spec = |name: &str, kind: Kind| SensorSpec {
        column: Some(name.to_string()),
        ..SensorSpec::new(&name.to_lowercase(), kind)
    };
    let station = name
        .rsplit('_')
        .next()
        .and_then(|s| s.parse::<usize>().ok());
    match name {
        "body_acc" => {
            let mut s = spec("ACC_SEAT_Z", Kind::Seat);
            s.x = Some(SEAT_X);
            s.unit = Some("g".into());
            s.gravity = true;
            ("ACC_SEAT_Z".into(), s)
        }
        "pitch_rate" => {
            let mut s = spec("GYRO_PITCH", Kind::PitchRate);
            s.unit = Some("deg/s".into());
            ("GYRO_PITCH".into(), s)
        }
        n if n.starts_with("defl_") => {
            let col = format!("POT_{}", station.expect("station"));
            let mut s = spec(&col, Kind::Deflection);
            s.station = station;
            s.unit = Some("mm".into());
            (col, s)
        }
        n if n.starts_with("wheel_acc_") => {
            let col = format!("ACC_WHEEL_{}", station.expect("station"));
            let mut s = spec(&col, Kind::Channel);
            s.channel = Some(n.to_string());
            s.unit = Some("g".into());
            (col, s)
        }
        _ => {
            let col = format!("LOAD_{}", station.expect("station"));
            let mut s = spec(&col, Kind::WheelLoad);
            s.station = station;
            s.unit = Some("kN".into());
            (col, s)
        }
    }
}

/// Builds logger-style case `seed` (files named after `id`).
pub fn make_logger_case(
    nominal: &Scenario,
    hidden: Hidden,
    seed: u64,
    opt: &TwinOptions,
    id: &str,
) -> Result<(Answer, LoggerCase)> {
    let Truth {
        answer,
        picked,
        sensors,
        extra,
        mut rng,
    } = draw_truth(nominal, hidden, seed, opt)?;
    if !(opt.rate <= LOGGER_RATE && (LOGGER_RATE / opt.rate).fract() == 0.0) {
        return Err(Error::input(format!(
            "a logger twin's ideal layout needs a rate dividing {LOGGER_RATE} Hz, not {} Hz",
            opt.rate
        )));
    }
    let l = nominal.vehicle.stations;
    // both runs on one course, at starts nobody wrote down
    let speeds: Vec<f64> = answer.runs.iter().map(|r| r.1).collect();
    let dist: Vec<f64> = speeds.iter().map(|v| v * opt.duration * 1.25).collect();
    let s1 = 40.0 + 20.0 * rng.random::<f64>();
    let s2 = s1 + dist[0] + 30.0 + 20.0 * rng.random::<f64>();
    let length = s2 + dist[1] + 40.0;
    let mut course_sc = answer.truth.clone();
    course_sc.road.class = opt.class;
    course_sc.road.seed = answer.runs[0].0;
    let course = course_sc.road.spec().synthesize(length)?;
    let course = Arc::new(course);
    let fs_in = OVERSAMPLE as f64 * LOGGER_RATE;
    let mut runs = Vec::new();
    let mut ideal = Vec::new();
    for (k, (&start, &v)) in [s1, s2].iter().zip(&speeds).enumerate() {
        let phase = std::f64::consts::TAU * rng.random::<f64>();
        let period = opt.duration / 1.3;
        let knots: Vec<f64> = (0..=(opt.duration / 0.25).ceil() as usize)
            .map(|j| j as f64 * 0.25)
            .collect();
        let profile: Vec<f64> = knots
            .iter()
            .map(|t| v * (1.0 + 0.2 * (std::f64::consts::TAU * t / period + phase).sin()))
            .collect();
        let mut sc = answer.truth.clone();
        sc.road.profile = None;
        sc.run.speed = Speed::Profile {
            t: knots.clone(),
            v: profile,
        };
        sc.run.duration = opt.duration;
        sc.run.dt = 1.0 / fs_in;
        sc.run.output_rate = fs_in;
        let mut sim = Simulation::on_road(&sc, course.clone())?;
        sim.x0 = start - l[0];
        let (t, road, clean) = simulate_truth(&sim, extra, SEAT_X)?;
        let true_speed: Vec<f64> = t.iter().map(|&t| sim.travel.at(t).1).collect();
        // the logger
        let tl: Vec<f64> = t.iter().step_by(OVERSAMPLE).copied().collect();
        let speed_l = decimate(&true_speed, OVERSAMPLE, fs_in, 0.4 * LOGGER_RATE);
        let mut names = vec!["TIME".to_string(), "VEH_SPEED".to_string()];
        let mut cols = vec![
            tl.clone(),
            speed_l
                .iter()
                .map(|v| 3.6 * v + 0.05 * rng.sample::<f64, _>(rand_distr::StandardNormal))
                .collect::<Vec<f64>>(),
        ];
        for (&c, &sensor) in picked.iter().zip(&sensors) {
            let (col, spec) = logger_sensor(RECORDABLE[c]);
            let src = if c == 0 {
                &clean[RECORDABLE.len()]
            } else {
                &clean[c]
            };
            let rates = (fs_in, LOGGER_RATE, 0.4 * opt.rate);
            let si = record(src, rates, sensor, opt.noise, &mut rng);
            let unit = frw_core::sensors::unit(spec.unit.as_deref().unwrap_or("1"), "unit")?.1;
            let zero = if spec.kind == Kind::Deflection {
                10.0 * (2.0 * rng.random::<f64>() - 1.0)
            } else {
                0.0
            };
            let g = if spec.gravity { G } else { 0.0 };
            cols.push(si.iter().map(|x| (x + g) / unit + zero).collect());
            names.push(col);
        }
        if k == 0 {
            // the fit run drops out for 2 s late in the run
            // (after the 24 s a default diagnosis needs, so the part before it is used)
            let t0 = (opt.duration * (0.72 + 0.08 * rng.random::<f64>()))
                .max(25.0)
                .min(opt.duration - DROPOUT - 0.5);
            let keep: Vec<bool> = tl.iter().map(|&t| !(t > t0 && t < t0 + DROPOUT)).collect();
            for c in &mut cols {
                *c = c
                    .iter()
                    .zip(&keep)
                    .filter(|(_, k)| **k)
                    .map(|(v, _)| *v)
                    .collect();
            }
        }
        runs.push(Columns {
            names,
            columns: cols,
        });
        // the ideal layout of the same truth
        let fs = opt.rate;
        let step = (fs_in / fs).round() as usize;
        let ti: Vec<f64> = t.iter().step_by(step).copied().collect();
        let mut names = vec!["t".to_string(), "speed".into(), "road_1".into()];
        let mut cols = vec![
            ti,
            decimate(&true_speed, step, fs_in, 0.4 * fs),
            decimate(&road, step, fs_in, 0.4 * fs),
        ];
        for (&c, &sensor) in picked.iter().zip(&sensors) {
            cols.push(record(
                &clean[c],
                (fs_in, fs, 0.4 * fs),
                sensor,
                opt.noise,
                &mut rng,
            ));
            names.push(RECORDABLE[c].to_string());
        }
        ideal.push(Columns {
            names,
            columns: cols,
        });
    }
    let x: Vec<f64> = (0..course.z().len())
        .map(|k| course.x_start() + k as f64 * course.dx())
        .collect();
    let spec = MeasurementSpec {
        road: None,
        scenario: None,
        course: CourseSpec {
            profile: format!("{id}_course.csv"),
            x_column: "x".into(),
            z_column: "z".into(),
            unit: "m".into(),
            x_unit: None,
            z_unit: None,
            dx: None,
            // the truth drove the course's linear interpolant
            between: Between::Linear,
            noise: None,
            footprint: None,
        },
        speed: SpeedSpec {
            source: SpeedKind::Speed,
            value: None,
            column: Some("VEH_SPEED".into()),
            unit: Some("km/h".into()),
            latitude: None,
            longitude: None,
            smoothing: 0.0,
        },
        time: TimeSpec {
            column: "TIME".into(),
            unit: "s".into(),
        },
        align: AlignSpec::default(),
        logger: LoggerSpec::default(),
        dropouts: DropoutSpec::default(),
        sensors: picked
            .iter()
            .map(|&c| logger_sensor(RECORDABLE[c]).1)
            .collect(),
        runs: ["fit", "holdout"]
            .iter()
            .map(|tag| RunSpec {
                name: tag.to_string(),
                file: format!("{id}_{tag}.csv"),
                role: if *tag == "fit" {
                    Role::Fit
                } else {
                    Role::Holdout
                },
                start: None,
                windows: vec![],
                exclude: vec![],
            })
            .collect(),
    };
    let [a, b]: [Columns; 2] = runs.try_into().expect("two runs");
    let [c, d]: [Columns; 2] = ideal.try_into().expect("two runs");
    let z = course.z().to_vec();
    Ok((
        answer,
        LoggerCase {
            runs: [a, b],
            course: (x, z),
            spec,
            ideal: [c, d],
            starts: [s1, s2],
        },
    ))
}
