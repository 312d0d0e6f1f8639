//! Ensemble integration: many parameter sets of the model driven over the same road at
//! the same speed, in lockstep.
//!
//! A sweep over vehicle parameters and a fit's Jacobian and line search run the same
//! road again and again with different masses, stiffnesses and dampings. Run one at a
//! time, each run evaluates the road under every station at every RK4 stage and steps a
//! 14-element state through scalar code. Here the members go [`LANES`] at a time through
//! one loop: the state is stored structure-of-arrays (`y[state][lane]`), the road and
//! the travel are evaluated once per stage for all of them, and the equations of motion
//! are straight-line arithmetic over fixed-width lanes, which the compiler turns into
//! vector instructions (no `unsafe`, no intrinsics).
//!
//! **Same numbers.** The lanes perform the operations of [`Model::derivatives`] and
//! [`rk4_step`](crate::integrate::rk4_step) in the same order, so every member's run is
//! the one [`Simulation::run`] gives, bit for bit (up to the sign of a zero: a linear
//! wheel's force is computed as the quadratic law's with k2 = 0). Samples are built by
//! the member's own [`Simulation`], so they are exactly the single run's.
//!
//! **Who can join.** Members share the step, the number of steps and samples, the start,
//! the travel, the stations and the road the wheels feel ([`compatible`]). Their models
//! may differ in anything else, the mechanisms of `[effects]` among them: a group where
//! any member has one inside the equations of motion steps them all through the
//! equations with effects, each lane's absent mechanisms at values that add a zero (no
//! stop travel is ever reached, a rebound ratio of one, no friction force, no track or
//! rubber), as [`Model::derivatives`](crate::vehicle::Model::derivatives) compiles them.

use std::sync::Arc;

use crate::channels::Sink;
use crate::channels::{Channels, Recorder};
use crate::effects::tanh_lanes;
use crate::error::{Error, Result};
use crate::metrics::{Accumulator, Summary};
use crate::simulate::{RunInfo, Simulation, StageRoad};
use crate::vehicle::{DOF, STATE_LEN, STATE_NAMES, STATIONS, State};
use crate::wheel::{Contact, WheelLaw};

/// Members stepped together in the narrow group of lanes: four f64 fill a 256-bit vector.
/// A fit's few Jacobian columns go four to a group, two groups for two cores; more than
/// four members go [`WIDE`] to a group.
pub const LANES: usize = 4;

/// The width of a group when more members than [`LANES`] remain: eight lanes ran 9 %
/// faster than two groups of four on eight members (a sweep's chunk).
pub const WIDE: usize = 8;

type LaneState<const W: usize> = [[f64; W]; STATE_LEN];

/// Whether `b` can run in an ensemble with `a` (see the module docs).
pub fn compatible(a: &Simulation, b: &Simulation) -> bool {
    a.dt == b.dt
        && a.steps == b.steps
        && a.decimation == b.decimation
        && a.x0 == b.x0
        && a.travel == b.travel
        && a.model.params.stations == b.model.params.stations
        && (Arc::ptr_eq(&a.felt_road, &b.felt_road) || a.felt_road == b.felt_road)
}

/// The parameters of one group of lanes, station by station.
struct Params<const W: usize> {
    hull_mass: [f64; W],
    pitch_inertia: [f64; W],
    ks: [[f64; W]; STATIONS],
    cs: [[f64; W]; STATIONS],
    mw: [[f64; W]; STATIONS],
    delta0: [[f64; W]; STATIONS],
    static_load: [[f64; W]; STATIONS],
    k1: [[f64; W]; STATIONS],
    k2: [[f64; W]; STATIONS],
    cw: [[f64; W]; STATIONS],
    /// All bits set where the track can pull (bilateral contact), none where it cannot:
    /// a mask the contact force is and-ed with, kept as integers so that the lanes need
    /// no conversion from bytes (a `[bool; W]` cost 14 % of an ensemble's time).
    bilateral: [[u64; W]; STATIONS],
    /// The mechanisms of `[effects]`, lane by lane ([`Mechanisms`]).
    effects: Mechanisms<W>,
}

/// The mechanisms inside the equations of motion, lane by lane, each absent one at the
/// value that adds a zero ([`crate::effects`] has their laws).
struct Mechanisms<const W: usize> {
    /// Bump-stop free travel in compression and rebound (m; infinite without a stop) and
    /// stiffness (N/m).
    stop_compression: [f64; W],
    stop_rebound: [f64; W],
    stop_stiffness: [f64; W],
    /// Damper rebound over compression ratio (1 without asymmetry).
    rebound_ratio: [f64; W],
    /// Friction force (N; 0 without friction) and its velocity scale (m/s).
    friction_force: [f64; W],
    friction_scale: [f64; W],
    /// Track coupling stiffness (N/m; 0 without).
    track: [f64; W],
    /// The rubber's loss time of each wheel (s; 0 without).
    loss_time: [[f64; W]; STATIONS],
    /// Which of them some lane has.
    any: Any,
}

impl<const W: usize> Params<W> {
    /// The parameters of `sims` in lanes (fewer than [`LANES`] repeat the last).
    fn of(sims: &[&Simulation]) -> Self {
        let m = |l: usize| &sims[l.min(sims.len() - 1)].model;
        let lane = |f: &dyn Fn(usize) -> f64| -> [f64; W] { std::array::from_fn(f) };
        let station = |f: &dyn Fn(usize, usize) -> f64| -> [[f64; W]; STATIONS] {
            std::array::from_fn(|i| std::array::from_fn(|l| f(i, l)))
        };
        let law = |i: usize, l: usize| match m(l).wheels[i].law {
            WheelLaw::Linear { k } => (k, 0.0),
            WheelLaw::Quadratic { k1, k2 } => (k1, k2),
        };
        Params {
            hull_mass: lane(&|l| m(l).params.hull_mass),
            pitch_inertia: lane(&|l| m(l).params.pitch_inertia),
            ks: station(&|i, l| m(l).params.suspension_stiffness.0[i]),
            cs: station(&|i, l| m(l).params.suspension_damping.0[i]),
            mw: station(&|i, l| m(l).params.wheel_mass.0[i]),
            delta0: station(&|i, l| m(l).op.delta0[i]),
            static_load: station(&|i, l| m(l).op.static_load[i]),
            k1: station(&|i, l| law(i, l).0),
            k2: station(&|i, l| law(i, l).1),
            cw: station(&|i, l| m(l).wheels[i].damping),
            bilateral: std::array::from_fn(|i| {
                std::array::from_fn(|l| match m(l).wheels[i].contact {
                    Contact::Bilateral => u64::MAX,
                    Contact::Unilateral => 0,
                })
            }),
            effects: {
                let e = |l: usize| &m(l).effects;
                let stop = |l: usize| e(l).bump_stop;
                let friction = |l: usize| e(l).friction;
                Mechanisms {
                    stop_compression: lane(&|l| stop(l).map_or(f64::INFINITY, |b| b.compression)),
                    stop_rebound: lane(&|l| stop(l).map_or(f64::INFINITY, |b| b.rebound)),
                    stop_stiffness: lane(&|l| stop(l).map_or(0.0, |b| b.stiffness)),
                    rebound_ratio: lane(&|l| e(l).damper.map_or(1.0, |d| d.rebound_ratio)),
                    friction_force: lane(&|l| friction(l).map_or(0.0, |f| f.force)),
                    friction_scale: lane(&|l| friction(l).map_or(1.0, |f| f.velocity_scale)),
                    track: lane(&|l| e(l).track.map_or(0.0, |t| t.stiffness)),
                    loss_time: station(&|i, l| m(l).wheels[i].loss_time),
                    any: Any {
                        stop: sims.iter().any(|s| s.model.effects.bump_stop.is_some()),
                        damper: sims.iter().any(|s| s.model.effects.damper.is_some()),
                        friction: sims.iter().any(|s| s.model.effects.friction.is_some()),
                        track: sims.iter().any(|s| s.model.effects.track.is_some()),
                        rubber: sims.iter().any(|s| s.model.effects.rubber.is_some()),
                    },
                }
            },
        }
    }

    /// The state derivative of every lane: [`crate::vehicle::Model::derivatives`],
    /// operation for operation, for the road `zr` (m) and its rate `vr` (m/s) under each
    /// station, which all lanes share; with `EFFECTS` false, no lane has a mechanism
    /// inside the equations, and theirs are compiled out.
    #[inline(always)]
    fn derivatives<const EFFECTS: bool>(
        &self,
        stations: &[f64; STATIONS],
        y: &LaneState<W>,
        zr: &[f64; STATIONS],
        vr: &[f64; STATIONS],
        dy: &mut LaneState<W>,
    ) {
        let (zb, th, vb, om) = (V(y[0]), V(y[1]), V(y[DOF]), V(y[DOF + 1]));
        let mut fb = V([0.0; W]);
        let mut mb = V([0.0; W]);
        let e = &self.effects;
        for i in 0..STATIONS {
            let li = V([stations[i]; W]);
            let (zw, vw) = (V(y[2 + i]), V(y[DOF + 2 + i]));
            let defl = zw - zb - li * th;
            let rate = vw - vb - li * om;
            let mut fs = V(self.ks[i]) * defl + V(self.cs[i]) * rate;
            let delta = V(self.delta0[i]) + V([zr[i]; W]) - zw;
            let mut cw = V(self.cw[i]);
            let mut track = V([0.0; W]);
            if EFFECTS {
                fs = fs + e.suspension(defl, rate, V(self.cs[i]));
                if e.any.rubber {
                    let tangent = V(self.k1[i]) + V([2.0; W]) * V(self.k2[i]) * delta.abs();
                    cw = cw + V(e.loss_time[i]) * tangent;
                }
                if e.any.track {
                    let k = V(e.track);
                    if i > 0 {
                        track = track + k * (V(y[2 + i - 1]) - zw);
                    }
                    if i + 1 < STATIONS {
                        track = track + k * (V(y[2 + i + 1]) - zw);
                    }
                }
            }
            let f = V(self.k1[i]) * delta
                + V(self.k2[i]) * delta * delta.abs()
                + cw * (V([vr[i]; W]) - vw);
            let fc = f.contact(delta, &self.bilateral[i]);
            fb = fb + fs;
            mb = mb + li * fs;
            dy[2 + i] = vw.0;
            dy[DOF + 2 + i] = ((fc - V(self.static_load[i]) - fs + track) / V(self.mw[i])).0;
        }
        dy[0] = vb.0;
        dy[1] = om.0;
        dy[DOF] = (fb / V(self.hull_mass)).0;
        dy[DOF + 1] = (mb / V(self.pitch_inertia)).0;
    }
}

impl<const W: usize> Mechanisms<W> {
    /// [`crate::effects::Effects::suspension_force`] lane by lane: the stops', the damper
    /// asymmetry's and the friction's force (N, upward on the hull), added in its order.
    /// Each runs only if some lane has it (an absent one adds a zero), the stops and the
    /// damper as selects the compiler keeps in vector lanes, the friction's `exp` apart.
    #[inline(always)]
    fn suspension(&self, defl: V<W>, v: V<W>, c_s: V<W>) -> V<W> {
        let mut f = V([0.0; W]);
        if self.any.stop {
            f = f + V(std::array::from_fn(|l| {
                let d = defl.0[l];
                let bump = self.stop_stiffness[l] * (d - self.stop_compression[l]);
                let rebound = self.stop_stiffness[l] * (d + self.stop_rebound[l]);
                if d > self.stop_compression[l] {
                    bump
                } else if d < -self.stop_rebound[l] {
                    rebound
                } else {
                    0.0
                }
            }));
        }
        if self.any.damper {
            f = V(std::array::from_fn(|l| {
                let extra = (self.rebound_ratio[l] - 1.0) * c_s.0[l] * v.0[l];
                if v.0[l] < 0.0 { f.0[l] + extra } else { f.0[l] }
            }));
        }
        if self.any.friction {
            let x: [f64; W] = std::array::from_fn(|l| v.0[l] / self.friction_scale[l]);
            f = f + V(self.friction_force) * V(tanh_lanes(x));
        }
        f
    }
}

/// Which mechanisms some lane of a group has.
#[derive(Clone, Copy)]
struct Any {
    stop: bool,
    damper: bool,
    friction: bool,
    track: bool,
    rubber: bool,
}

/// One value per lane, with lane-wise arithmetic the compiler keeps in vector registers.
#[derive(Clone, Copy)]
struct V<const W: usize>([f64; W]);

macro_rules! lanewise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const W: usize> std::ops::$trait for V<W> {
            type Output = V<W>;
            #[inline(always)]
            fn $method(self, o: V<W>) -> V<W> {
                V(std::array::from_fn(|l| self.0[l] $op o.0[l]))
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<const W: usize> V<W> {
    #[inline(always)]
    fn abs(self) -> V<W> {
        V(self.0.map(f64::abs))
    }

    /// The contact force: `self` where the wheel touches or the track can pull, else 0
    /// ([`crate::wheel::Wheel::contact_force`]), without a branch.
    #[inline(always)]
    fn contact(self, delta: V<W>, bilateral: &[u64; W]) -> V<W> {
        V(std::array::from_fn(|l| {
            let touching = u64::from((delta.0[l] > 0.0) & (self.0[l] > 0.0)).wrapping_neg();
            f64::from_bits(self.0[l].to_bits() & (bilateral[l] | touching))
        }))
    }
}

/// `y + h·k` lane by lane, as [`crate::integrate::rk4_step`] forms its stages.
#[inline(always)]
fn stage<const W: usize>(y: &LaneState<W>, h: f64, k: &LaneState<W>, out: &mut LaneState<W>) {
    for i in 0..STATE_LEN {
        for l in 0..W {
            out[i][l] = y[i][l] + h * k[i][l];
        }
    }
}

/// How a member stands while the group steps.
enum Member {
    Running,
    Done(Result<RunInfo>),
}

/// Runs every simulation of `sims` (pairwise [`compatible`]) from static equilibrium,
/// streaming each one's samples to its sink in `sinks`. One result per member, as
/// [`Simulation::run`] would give it: a member that diverges or whose sink stops does not
/// stop the others.
pub fn run<S: Sink>(sims: &[Simulation], sinks: &mut [S]) -> Result<Vec<Result<RunInfo>>> {
    if sims.len() != sinks.len() {
        return Err(Error::InvalidInput(format!(
            "an ensemble of {} simulations needs as many sinks, got {}",
            sims.len(),
            sinks.len()
        )));
    }
    if let Some(k) = (1..sims.len()).find(|&k| !compatible(&sims[0], &sims[k])) {
        return Err(Error::InvalidInput(format!(
            "simulation {k} cannot share an ensemble with simulation 0: they differ in step, \
             length, start, travel, stations or the road the wheels feel"
        )));
    }
    let mut out = Vec::with_capacity(sims.len());
    let (mut sims, mut sinks) = (sims, sinks);
    while !sims.is_empty() {
        let n = sims
            .len()
            .min(if sims.len() > LANES { WIDE } else { LANES });
        let (group, rest) = sims.split_at(n);
        let (group_sinks, rest_sinks) = sinks.split_at_mut(n);
        if n > LANES {
            out.extend(run_group::<S, WIDE>(group, group_sinks));
        } else {
            out.extend(run_group::<S, LANES>(group, group_sinks));
        }
        (sims, sinks) = (rest, rest_sinks);
    }
    Ok(out)
}

/// Runs up to `W` compatible members in lockstep, through the equations with effects if
/// any member has a mechanism inside them.
fn run_group<S: Sink, const W: usize>(
    sims: &[Simulation],
    sinks: &mut [S],
) -> Vec<Result<RunInfo>> {
    if sims.iter().any(|s| s.model.effects.in_equations()) {
        run_lanes::<S, W, true>(sims, sinks)
    } else {
        run_lanes::<S, W, false>(sims, sinks)
    }
}

/// [`run_group`] with the effects compiled in when `EFFECTS` is true.
fn run_lanes<S: Sink, const W: usize, const EFFECTS: bool>(
    sims: &[Simulation],
    sinks: &mut [S],
) -> Vec<Result<RunInfo>> {
    let refs: Vec<&Simulation> = sims.iter().collect();
    let p = Params::<W>::of(&refs);
    let lead = &sims[0];
    let stations = lead.model.params.stations;
    let (dt, steps, decimation) = (lead.dt, lead.steps, lead.decimation);
    let mut state: Vec<Member> = sims.iter().map(|_| Member::Running).collect();
    let mut samples = vec![0u64; sims.len()];
    let mut y: LaneState<W> = [[0.0; W]; STATE_LEN];
    let zero: LaneState<W> = [[0.0; W]; STATE_LEN];
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (zero, zero, zero, zero, zero);
    let mut road = StageRoad::default();
    for step in 0..=steps {
        let t = step as f64 * dt;
        if step.is_multiple_of(decimation) {
            // the members share the road and the travel (checked by `compatible`)
            let roads = lead.roads_at(t, &mut road);
            for (m, sim) in sims.iter().enumerate() {
                if !matches!(state[m], Member::Running) {
                    continue;
                }
                samples[m] += 1;
                let ym: State = std::array::from_fn(|i| y[i][m]);
                if sinks[m]
                    .record(&sim.sample_on(step, t, &ym, &roads))
                    .is_break()
                {
                    state[m] = Member::Done(Ok(RunInfo {
                        steps: step,
                        samples: samples[m],
                        stopped: true,
                    }));
                }
            }
        }
        if step == steps || state.iter().all(|s| matches!(s, Member::Done(_))) {
            break;
        }
        let (zr, vr) = road.at(lead, t);
        p.derivatives::<EFFECTS>(&stations, &y, zr, vr, &mut k1);
        stage(&y, 0.5 * dt, &k1, &mut tmp);
        let (zr, vr) = road.at(lead, t + 0.5 * dt);
        p.derivatives::<EFFECTS>(&stations, &tmp, zr, vr, &mut k2);
        stage(&y, 0.5 * dt, &k2, &mut tmp);
        let (zr, vr) = road.at(lead, t + 0.5 * dt);
        p.derivatives::<EFFECTS>(&stations, &tmp, zr, vr, &mut k3);
        stage(&y, dt, &k3, &mut tmp);
        let (zr, vr) = road.at(lead, t + dt);
        p.derivatives::<EFFECTS>(&stations, &tmp, zr, vr, &mut k4);
        for i in 0..STATE_LEN {
            for l in 0..W {
                y[i][l] += dt / 6.0 * (k1[i][l] + 2.0 * k2[i][l] + 2.0 * k3[i][l] + k4[i][l]);
            }
        }
        let finite = y.iter().flatten().fold(true, |ok, v| ok & v.is_finite());
        for (m, s) in state.iter_mut().enumerate() {
            if finite || !matches!(s, Member::Running) {
                continue;
            }
            if let Some(j) = (0..STATE_LEN).find(|&j| !y[j][m].is_finite()) {
                *s = Member::Done(Err(Error::Diverged {
                    t: t + dt,
                    step: step + 1,
                    state: STATE_NAMES[j].to_string(),
                    value: y[j][m],
                }));
            }
        }
    }
    state
        .into_iter()
        .zip(samples)
        .map(|(s, samples)| match s {
            Member::Done(r) => r,
            Member::Running => Ok(RunInfo {
                steps,
                samples,
                stopped: false,
            }),
        })
        .collect()
}

/// Runs every member and keeps its samples ([`Simulation::run_collect`]).
pub fn run_collect(sims: &[Simulation]) -> Result<Vec<Result<Channels>>> {
    run_keeping(sims, None)
}

/// Runs every member and keeps its samples of the columns named `keep` (all with
/// `None`), the others empty ([`Simulation::run_keeping`]).
pub fn run_keeping(sims: &[Simulation], keep: Option<&[&str]>) -> Result<Vec<Result<Channels>>> {
    let mut sinks: Vec<Recorder> = sims
        .iter()
        .map(|s| Recorder::new(keep, (s.steps / s.decimation + 1) as usize))
        .collect();
    let infos = run(sims, &mut sinks)?;
    Ok(infos
        .into_iter()
        .zip(sinks)
        .map(|(r, rec)| r.map(|_| rec.into_channels()))
        .collect())
}

/// Runs every member with streaming statistics and comfort, the seat of member k
/// `seat_x[k]` m ahead of its centre of mass ([`Simulation::summarize`]).
pub fn summarize(sims: &[Simulation], seat_x: &[f64]) -> Result<Vec<Result<Summary>>> {
    let mut accs = sims
        .iter()
        .zip(seat_x)
        .map(|(s, &x)| s.accumulator(x))
        .collect::<Result<Vec<Accumulator>>>()?;
    let infos = run(sims, &mut accs)?;
    Ok(infos
        .into_iter()
        .zip(accs)
        .map(|(r, acc)| r.and_then(|_| acc.finish()))
        .collect())
}

#[cfg(test)]
mod tests;
