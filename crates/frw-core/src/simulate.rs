//! Running a scenario: the model, the road under each station, RK4, and streaming output.

use std::sync::Arc;

use crate::channels::{Channels, Recorder, Sample, Sink, Tee};
use crate::error::{Error, Result};
use crate::integrate::{Rhs, max_stable_step, rk4_step, rk4_step_from};
use crate::modal::LinearModel;
use crate::road::{FeltRoads, Profile};
use crate::scenario::Scenario;
use crate::travel::Travel;
use crate::vehicle::{DOF, Model, STATE_LEN, STATE_NAMES, STATIONS, State};

/// What a finished run reports besides its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInfo {
    /// Integration steps taken.
    pub steps: u64,
    /// Samples emitted.
    pub samples: u64,
    /// Whether the sink stopped the run early.
    pub stopped: bool,
}

/// What a sample reads of the road and the travel at its time.
pub(crate) struct SampleRoads {
    felt: ([f64; STATIONS], [f64; STATIONS]),
    recorded: [f64; STATIONS],
    travel: (f64, f64, f64),
}

/// The road under the stations at the last time an RK4 stage asked for, kept for the
/// next stage. RK4's middle stages share their time, and a step's last stage is most
/// often (about 3 steps in 4 with dt = 0.5 ms) the next step's first to the bit, so the
/// road and the travel are read about twice per step instead of four times, with the same
/// result.
#[derive(Debug)]
pub(crate) struct StageRoad {
    t: u64,
    zr: [f64; STATIONS],
    vr: [f64; STATIONS],
}

impl Default for StageRoad {
    fn default() -> Self {
        StageRoad {
            t: f64::NAN.to_bits(),
            zr: [0.0; STATIONS],
            vr: [0.0; STATIONS],
        }
    }
}

impl StageRoad {
    /// The felt road's elevation (m) and rate (m/s) under each station of `sim` at time t.
    #[inline]
    pub(crate) fn at(&mut self, sim: &Simulation, t: f64) -> (&[f64; STATIONS], &[f64; STATIONS]) {
        if t.to_bits() != self.t {
            (self.zr, self.vr) = sim.road_at(t);
            self.t = t.to_bits();
        }
        (&self.zr, &self.vr)
    }
}

/// The equations of motion of a run, with the road under its stations: the right-hand
/// side of its RK4 steps.
struct Equations<'a, const EFFECTS: bool> {
    sim: &'a Simulation,
    road: StageRoad,
}

impl<const EFFECTS: bool> Rhs<STATE_LEN> for Equations<'_, EFFECTS> {
    #[inline(always)]
    fn eval(&mut self, t: f64, y: &State, dy: &mut State) {
        let (zr, vr) = self.road.at(self.sim, t);
        self.sim.model.equations::<EFFECTS>(y, zr, vr, None, dy);
    }
}

/// A prepared run: compiled model, road, and time stepping.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The compiled model.
    pub model: Model,
    /// The road profile (shared, never copied): what the `road_i` channels record.
    pub road: Arc<Profile>,
    /// The road the wheels feel: `road` itself, or averaged over the contact patch
    /// ([`crate::effects::Patch`]).
    pub felt_road: Arc<Profile>,
    /// Travel along the course: distance, speed and acceleration over time.
    pub travel: Travel,
    /// RK4 step (s).
    pub dt: f64,
    /// Number of steps.
    pub steps: u64,
    /// Steps per output sample.
    pub decimation: u64,
    /// Position (m) of the hull centre of mass on the road at t = 0.
    pub x0: f64,
    /// Largest RK4-stable step of the linearised model (s).
    pub max_stable_dt: f64,
    /// The scenario's obstacles, for the shock criterion (they are already in `road`).
    pub obstacles: Vec<crate::road::Obstacle>,
    /// The scenario's virtual sensors, logged beside the dictionary channels.
    pub sensors: Vec<crate::sensors::Sensor>,
    /// How the comfort figures' absorbed-power filter is made digital.
    pub power_filter: crate::comfort::PowerFilter,
}

impl Simulation {
    /// Prepares `sc`. `road` is a measured profile, or `None` to synthesise the scenario's
    /// road (with its fade-in). The rear station starts over the profile's first sample.
    pub fn new(sc: &Scenario, road: Option<Profile>) -> Result<Self> {
        let l = sc.vehicle.stations;
        let wheelbase = l[0] - l[STATIONS - 1];
        let mut road = match road {
            Some(p) => p,
            None => {
                sc.validate()?;
                let spec = sc.road.spec();
                let length = wheelbase + sc.distance()? + 1.0;
                let mut p = if sc.road.flat {
                    spec.flat(length)?
                } else {
                    spec.synthesize(length)?
                };
                if sc.road.lead_in > 0.0 {
                    p.fade_in(wheelbase, sc.road.lead_in);
                }
                p
            }
        };
        // obstacles count from the front station's start: the rear one is over x_start
        let origin = road.x_start() + wheelbase;
        road.add_obstacles(&sc.road.obstacles, origin);
        Self::on_road(sc, Arc::new(road))
    }

    /// Prepares `sc` on a shared road (e.g. another run's, to compare on the same road).
    pub fn on_road(sc: &Scenario, road: Arc<Profile>) -> Result<Self> {
        Self::on_road_with(sc, road, sc.travel()?)
    }

    /// As [`Simulation::on_road`], driven by `travel` instead of the scenario's speed:
    /// a measured run's speed profile, built once and shared by every simulation of it.
    pub fn on_road_with(sc: &Scenario, road: Arc<Profile>, travel: Travel) -> Result<Self> {
        Self::on_felt_roads(sc, &FeltRoads::new(road), travel)
    }

    /// As [`Simulation::on_road_with`], on `roads`' road, the contact patch's average
    /// taken from `roads` (computed there once for every simulation that asks).
    pub fn on_felt_roads(sc: &Scenario, roads: &FeltRoads, travel: Travel) -> Result<Self> {
        let model = sc.model()?;
        let road = Arc::clone(roads.road());
        let felt_road = roads.felt(model.effects.patch.map(|p| p.length));
        let max_stable_dt = check_step(&model, sc.run.dt)?;
        let l = model.params.stations;
        let x0 = road.x_start() - l[STATIONS - 1];
        let need_to = x0 + l[0] + travel.distance(sc.run.duration);
        if need_to > road.x_end() + 1e-9 {
            return Err(Error::RoadTooShort {
                have_from: road.x_start(),
                have_to: road.x_end(),
                need_from: road.x_start(),
                need_to,
            });
        }
        Ok(Simulation {
            model,
            road,
            felt_road,
            travel,
            dt: sc.run.dt,
            steps: sc.steps(),
            decimation: sc.decimation()?,
            x0,
            max_stable_dt,
            obstacles: sc.road.obstacles.clone(),
            sensors: sc.virtual_sensors()?,
            power_filter: sc.comfort.absorbed_power_filter,
        })
    }

    /// Road elevation (m) and rate (m/s) the wheel at each station feels at time t.
    #[inline]
    pub fn road_at(&self, t: f64) -> ([f64; STATIONS], [f64; STATIONS]) {
        self.under_stations(&self.felt_road, t)
    }

    /// Road elevation (m) under each station at time t, as recorded.
    pub fn road_under(&self, t: f64) -> [f64; STATIONS] {
        self.under_stations(&self.road, t).0
    }

    #[inline(always)]
    fn under_stations(&self, road: &Profile, t: f64) -> ([f64; STATIONS], [f64; STATIONS]) {
        let mut z = [0.0; STATIONS];
        let mut v = [0.0; STATIONS];
        let (d, speed, _) = self.travel.at(t);
        let x = self.x0 + d;
        for i in 0..STATIONS {
            let (zi, slope) = road.eval(x + self.model.params.stations[i]);
            z[i] = zi;
            v[i] = speed * slope;
        }
        (z, v)
    }

    /// The roads of a sample at time t: felt (elevation, rate), recorded, and the travel.
    /// The felt road comes through `stage`, whose next RK4 stage reads it again.
    pub(crate) fn roads_at(&self, t: f64, stage: &mut StageRoad) -> SampleRoads {
        let (zr, vr) = stage.at(self, t);
        let (zr, vr) = (*zr, *vr);
        SampleRoads {
            felt: (zr, vr),
            recorded: if Arc::ptr_eq(&self.road, &self.felt_road) {
                zr
            } else {
                self.road_under(t)
            },
            travel: self.travel.at(t),
        }
    }

    /// The sample of state `y` at step `step` (time t) on `roads` ([`Self::roads_at`]),
    /// which members of an ensemble share.
    pub(crate) fn sample_on(&self, step: u64, t: f64, y: &State, roads: &SampleRoads) -> Sample {
        self.sample_and_rates(step, t, y, roads).0
    }

    /// [`Self::sample_on`] with the state's rates f(t, y), which the sample's
    /// accelerations come from: the first stage of the RK4 step from it.
    fn sample_and_rates(
        &self,
        step: u64,
        t: f64,
        y: &State,
        roads: &SampleRoads,
    ) -> (Sample, State) {
        let (zr, vr) = &roads.felt;
        let mut dy = [0.0; STATE_LEN];
        let f = self.model.derivatives(y, zr, vr, &mut dy);
        let recorded = roads.recorded;
        let mut s = Sample {
            step,
            t,
            ..Default::default()
        };
        s.body = [y[0], y[DOF], dy[DOF]];
        s.pitch = [y[1], y[DOF + 1], dy[DOF + 1]];
        for i in 0..STATIONS {
            s.wheel_z[i] = y[2 + i];
            s.wheel_vz[i] = y[DOF + 2 + i];
            s.wheel_acc[i] = dy[DOF + 2 + i];
            s.defl[i] = f.defl[i];
            s.load[i] = f.load[i];
            s.dyn_load[i] = f.load[i] - self.model.op.static_load[i];
            s.contact[i] = f64::from(u8::from(f.contact[i]));
            s.road[i] = recorded[i];
        }
        let (x, v, a) = roads.travel;
        s.travel = [self.x0 + x, v, a];
        (s, dy)
    }

    /// Runs from static equilibrium, streaming every `decimation`-th sample to `sink`.
    pub fn run(&self, sink: &mut impl Sink) -> Result<RunInfo> {
        self.run_from([0.0; STATE_LEN], sink)
    }

    /// Runs from the initial deviation state `y0`.
    pub fn run_from(&self, y0: State, sink: &mut impl Sink) -> Result<RunInfo> {
        if self.model.effects.in_equations() {
            self.run_with::<true>(y0, sink)
        } else {
            self.run_with::<false>(y0, sink)
        }
    }

    /// [`Self::run_from`] with the equations compiled into the loop, without the effects'
    /// branches when `EFFECTS` is false.
    fn run_with<const EFFECTS: bool>(&self, y0: State, sink: &mut impl Sink) -> Result<RunInfo> {
        let mut y = y0;
        let mut rhs = Equations::<EFFECTS> {
            sim: self,
            road: StageRoad::default(),
        };
        let mut samples = 0;
        for step in 0..=self.steps {
            let t = step as f64 * self.dt;
            // a sample's rates are the step's first stage (the same road, the same
            // equations), so the step takes them instead of evaluating them again
            let mut k1 = None;
            if step.is_multiple_of(self.decimation) {
                samples += 1;
                let roads = self.roads_at(t, &mut rhs.road);
                let (sample, dy) = self.sample_and_rates(step, t, &y, &roads);
                if sink.record(&sample).is_break() {
                    return Ok(RunInfo {
                        steps: step,
                        samples,
                        stopped: true,
                    });
                }
                k1 = Some(dy);
            }
            if step == self.steps {
                break;
            }
            match &k1 {
                Some(k1) => rk4_step_from(&mut rhs, t, &mut y, self.dt, k1),
                None => rk4_step(&mut rhs, t, &mut y, self.dt),
            }
            // one branch-free pass per step; the search for the culprit only on divergence
            if y.iter().fold(false, |bad, v| bad | !v.is_finite())
                && let Some(j) = y.iter().position(|v| !v.is_finite())
            {
                return Err(Error::Diverged {
                    t: t + self.dt,
                    step: step + 1,
                    state: STATE_NAMES[j].to_string(),
                    value: y[j],
                });
            }
        }
        Ok(RunInfo {
            steps: self.steps,
            samples,
            stopped: false,
        })
    }

    /// Runs and keeps every sample in memory.
    pub fn run_collect(&self) -> Result<Channels> {
        self.run_keeping(None)
    }

    /// Runs and keeps every sample of the columns named `keep` in memory (all with
    /// `None`), the others empty ([`Recorder`]).
    pub fn run_keeping(&self, keep: Option<&[&str]>) -> Result<Channels> {
        let mut rec = Recorder::new(keep, (self.steps / self.decimation + 1) as usize);
        self.run(&mut rec)?;
        Ok(rec.into_channels())
    }

    /// Runs, streaming statistics and comfort (seat `seat_x` m ahead of the centre of
    /// mass) besides `sink`; nothing of the run is kept in memory.
    pub fn summarize(&self, seat_x: f64, sink: &mut impl Sink) -> Result<crate::metrics::Summary> {
        let mut acc = self.accumulator(seat_x)?;
        self.run(&mut Tee(&mut acc, sink))?;
        acc.finish()
    }

    /// The streaming statistics, comfort and shock of this run's samples, the seat
    /// `seat_x` m ahead of the centre of mass.
    pub(crate) fn accumulator(&self, seat_x: f64) -> Result<crate::metrics::Accumulator> {
        let l = self.model.params.stations;
        Ok(
            crate::metrics::Accumulator::new(self.output_rate(), seat_x, self.power_filter)?
                .with_obstacles(&self.obstacles, &self.travel, l[0] - l[STATIONS - 1]),
        )
    }

    /// Output sample rate (Hz).
    pub fn output_rate(&self) -> f64 {
        1.0 / (self.dt * self.decimation as f64)
    }
}

/// Refuses a step beyond the RK4 stability bound of the model linearised at its operating
/// point; returns that bound (s).
pub fn check_step(model: &Model, dt: f64) -> Result<f64> {
    let lams = LinearModel::new(model).eigenvalues();
    let (hmax, lam) = max_stable_step(&lams);
    if dt > hmax {
        return Err(Error::StepTooLarge {
            dt,
            max_stable_dt: hmax,
            lambda_max: lam.norm(),
            f_max_hz: lam.norm() / (2.0 * std::f64::consts::PI),
            bound: hmax * lam.norm(),
        });
    }
    Ok(hmax)
}

#[cfg(test)]
mod tests;
