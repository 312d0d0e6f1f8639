//! Stage 7: the conclusions that matter, with a band. The ride-limited speed (the seat's
//! absorbed power reaching 6 W, and a_w limits where asked) and each obstacle's
//! shock-limited speed (2.5 g at the seat), found as `frw sweep` finds them — the
//! criterion at each swept speed on the corrected scenario's own road, and the first
//! crossing by linear interpolation ([`crossing`]) — for the corrected model and for
//! [`Limits::draws`] draws of its values from their uncertainty ([`Spread`]). The band
//! is the 5th to 95th percentile of the draws' crossings.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::diagnose::candidates::Structure;
use crate::error::{Error, Result};
use frw_core::channels::Sample;
use frw_core::comfort::{Crossing, crossing};
use frw_core::ensemble::{self, LANES};
use frw_core::metrics::Summary;
use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;

/// Which limited speeds to report, and how the band is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Limit on the seat's absorbed power (W); 6 W in NRMM practice. `None`: not asked.
    pub absorbed_power: Option<f64>,
    /// Limits on the seat's weighted RMS acceleration a_w (m/s²).
    pub a_w: Vec<f64>,
    /// Limit on the seat's shock peak over each obstacle (g); 2.5 g in NRMM practice.
    /// Reported only for a model with obstacles.
    pub shock: Option<f64>,
    /// Speeds swept (m/s), ascending.
    pub speeds: Vec<f64>,
    /// Draws of the fitted values for the band (0: the corrected model alone).
    pub draws: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            absorbed_power: Some(6.0),
            a_w: vec![],
            shock: Some(2.5),
            speeds: (1..=15).map(|k| 2.0 * k as f64).collect(),
            draws: 8,
        }
    }
}

impl Limits {
    /// Checks the limits and the speeds; the message names the key.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, want: &str| {
            Err(Error::input(format!(
                "diagnosis option `limits.{key}`: {want}"
            )))
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.absorbed_power.is_some_and(|p| !positive(p)) {
            return bad(
                "absorbed_power",
                "a positive limit in W (6.0 in NRMM practice)",
            );
        }
        if self.a_w.iter().any(|&a| !positive(a)) {
            return bad("a_w", "positive limits in m/s^2");
        }
        if self.shock.is_some_and(|g| !positive(g)) {
            return bad("shock", "a positive limit in g (2.5 in NRMM practice)");
        }
        if self.speeds.len() < 2
            || !self.speeds.windows(2).all(|w| w[0] < w[1])
            || !self.speeds.iter().all(|&v| positive(v))
        {
            return bad("speeds", "at least two positive speeds in m/s, ascending");
        }
        Ok(())
    }

    fn asked(&self) -> bool {
        self.absorbed_power.is_some() || !self.a_w.is_empty() || self.shock.is_some()
    }
}

/// The chosen model's uncertainty, to propagate: its structure on the nominal model, its
/// values in fit coordinates with their covariance, and each value's between-run spread
/// (1 σ, fit coordinates).
#[derive(Debug, Clone)]
pub struct Spread {
    pub(crate) structure: Structure,
    pub(crate) unit: Vec<f64>,
    pub(crate) cov: DMatrix<f64>,
    pub(crate) between: Vec<f64>,
}

impl Spread {
    /// `n` scenarios of `nominal` with the values drawn jointly from a normal of the
    /// fitted covariance plus the between-run spread, in fit coordinates (where a log-
    /// scaled value is normal in its logarithm), clamped to the bounds; seeded by `seed`.
    /// An unidentified direction spans its whole range.
    pub fn draws(&self, nominal: &Scenario, n: usize, seed: u64) -> Vec<Scenario> {
        let k = self.unit.len();
        let mut cov = self.cov.map(|v| if v.is_finite() { v } else { 1.0 });
        for (i, b) in self.between.iter().enumerate() {
            cov[(i, i)] += b * b;
        }
        let cov = 0.5 * (&cov + cov.transpose());
        let eig = cov.symmetric_eigen();
        let root =
            &eig.eigenvectors * DMatrix::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let z = DVector::from_fn(k, |_, _| StandardNormal.sample(&mut rng));
                let du = &root * z;
                let values: Vec<f64> = self
                    .structure
                    .params
                    .iter()
                    .enumerate()
                    .map(|(i, p)| p.from_unit((self.unit[i] + du[i]).clamp(0.0, 1.0)))
                    .collect();
                self.structure.scenario(nominal, &values)
            })
            .collect()
    }
}

/// One limited speed of the corrected model, with its band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedBand {
    /// `absorbed_power`, `a_w` or `shock`.
    pub criterion: String,
    /// The obstacle, for `shock`: its shape, size (m) and place (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<String>,
    /// The limit.
    pub limit: f64,
    /// Its unit (`W`, `m/s^2`, `g`).
    pub unit: String,
    /// Where the corrected model reaches it.
    pub speed: Crossing,
    /// The 5th and 95th percentiles of where the draws reach it.
    pub band: [Crossing; 2],
    /// The band's level (0.90).
    pub level: f64,
    /// Draws the band is taken over.
    pub draws: usize,
}

impl SpeedBand {
    /// One line: "absorbed power 6 W at the seat: 14.21 m/s (12.93–15.10 m/s, 90 % of 8
    /// draws)"; a crossing outside the swept speeds reads "< 2.0" or "> 30.0".
    pub fn sentence(&self, speeds: &[f64]) -> String {
        let at = |c: Crossing| match c {
            Crossing::At(v) => format!("{v:.2}"),
            Crossing::BelowRange => format!("< {:.1}", speeds.first().copied().unwrap_or(0.0)),
            Crossing::NotReached => format!("> {:.1}", speeds.last().copied().unwrap_or(0.0)),
        };
        let what = match (self.criterion.as_str(), &self.obstacle) {
            ("absorbed_power", _) => format!("absorbed power {} W at the seat", self.limit),
            ("a_w", _) => format!("a_w {} m/s² at the seat", self.limit),
            (_, Some(o)) => format!("shock {} g at the seat over the {o}", self.limit),
            (c, None) => format!("{c} {} {}", self.limit, self.unit),
        };
        format!(
            "{what}: {} m/s ({}–{} m/s, {:.0} % of {} draws)",
            at(self.speed),
            at(self.band[0]),
            at(self.band[1]),
            100.0 * self.level,
            self.draws
        )
    }
}

/// Percentile `q` (0–1) of `c`, sorted ascending (nearest rank).
fn percentile(c: &[Crossing], q: f64) -> Crossing {
    let i = ((q * (c.len() - 1) as f64).round() as usize).min(c.len() - 1);
    c[i]
}

/// The figures of each of `scs` at each of `speeds` (per scenario, per speed), every
/// scenario on its own road at that speed; those at one speed run together in lockstep
/// where they can. A scenario that fails at some speed (a draw far out that diverges)
/// has `None`.
fn figures(scs: &[Scenario], speeds: &[f64]) -> Vec<Option<Vec<Summary>>> {
    let per_speed: Vec<Vec<Option<Summary>>> = speeds
        .par_iter()
        .map(|&v| {
            let sims: Vec<Option<Simulation>> = scs
                .iter()
                .map(|sc| {
                    let mut sc = sc.clone();
                    sc.run.speed = v.into();
                    Simulation::new(&sc, None).ok()
                })
                .collect();
            let alone = |s: &Simulation, x: f64| {
                s.summarize(x, &mut |_: &Sample| std::ops::ControlFlow::Continue(()))
                    .ok()
            };
            let ok: Vec<(usize, &Simulation)> = sims
                .iter()
                .enumerate()
                .filter_map(|(k, s)| s.as_ref().map(|s| (k, s)))
                .collect();
            let mut out: Vec<Option<Summary>> = vec![None; scs.len()];
            let together = ok.len() > 1
                && ok[1..]
                    .iter()
                    .all(|(_, s)| ensemble::compatible(ok[0].1, s));
            if together {
                for group in ok.chunks(LANES) {
                    let g: Vec<Simulation> = group.iter().map(|(_, s)| (*s).clone()).collect();
                    let x: Vec<f64> = group.iter().map(|(k, _)| scs[*k].comfort.seat_x).collect();
                    let r = ensemble::summarize(&g, &x)
                        .map(|r| r.into_iter().map(|s| s.ok()).collect::<Vec<_>>())
                        .unwrap_or_else(|_| g.iter().zip(&x).map(|(s, &x)| alone(s, x)).collect());
                    for ((k, _), s) in group.iter().zip(r) {
                        out[*k] = s;
                    }
                }
            } else {
                for (k, s) in ok {
                    out[k] = alone(s, scs[k].comfort.seat_x);
                }
            }
            out
        })
        .collect();
    (0..scs.len())
        .map(|k| per_speed.iter().map(|s| s[k].clone()).collect())
        .collect()
}

/// The limited speeds of `corrected` asked for by `limits`, each with the band of
/// `spread`'s draws (seeded by `seed`); none when nothing is asked.
pub fn speed_bands(
    corrected: &Scenario,
    spread: &Spread,
    nominal: &Scenario,
    limits: &Limits,
    seed: u64,
) -> Result<Vec<SpeedBand>> {
    if !limits.asked() {
        return Ok(vec![]);
    }
    let mut scs = vec![corrected.clone()];
    scs.extend(spread.draws(nominal, limits.draws, seed));
    let figs = figures(&scs, &limits.speeds);
    let Some(first) = figs[0].clone() else {
        return Err(Error::input(format!(
            "the corrected model could not be simulated at every speed of limits.speeds ({:?} m/s)",
            limits.speeds
        )));
    };
    let figs: Vec<Vec<Summary>> = figs.into_iter().flatten().collect();
    let speeds = &limits.speeds;
    let mut out = vec![];
    let mut band = |criterion: &str,
                    obstacle: Option<String>,
                    limit: f64,
                    unit: &str,
                    y: &dyn Fn(&Summary) -> Option<f64>| {
        let mut cross: Vec<Crossing> = figs
            .iter()
            .filter_map(|f| {
                let ys: Option<Vec<f64>> = f.iter().map(y).collect();
                ys.map(|ys| crossing(speeds, &ys, limit))
            })
            .collect();
        let central = cross.remove(0);
        cross.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        let band = if cross.is_empty() {
            [central, central]
        } else {
            [percentile(&cross, 0.05), percentile(&cross, 0.95)]
        };
        out.push(SpeedBand {
            criterion: criterion.into(),
            obstacle,
            limit,
            unit: unit.into(),
            speed: central,
            band,
            level: 0.90,
            draws: cross.len(),
        });
    };
    if let Some(p) = limits.absorbed_power {
        band("absorbed_power", None, p, "W", &|s| {
            Some(s.seat.absorbed_power)
        });
    }
    for &a in &limits.a_w {
        band("a_w", None, a, "m/s^2", &|s| Some(s.seat.a_w));
    }
    if let Some(g) = limits.shock {
        for (k, row) in first[0].shock.iter().enumerate() {
            let name = format!("{} {} m at {} m", row.shape, row.size, row.at);
            band("shock", Some(name), g, "g", &|s| {
                s.shock.get(k).map(|r| r.peak_g)
            });
        }
    }
    Ok(out)
}
