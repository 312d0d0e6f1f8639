//! The vehicle's travel along the course: distance x(t) (m), speed v(t) (m/s) and
//! longitudinal acceleration a(t) (m/s²), from a constant speed or a speed profile.
//!
//! A profile is a table of (t_k, v_k), the speed linear between knots, so the distance
//! is exact: `x(t) = x_k + v_k·τ + a_k·τ²/2` with τ = t − t_k and a_k the segment's
//! slope. The road is read by travelled distance everywhere (`frw run`, the diagnosis,
//! sweeps and Python), so a varying speed changes the wheels' input frequency along the
//! run as it does on a real course.
//!
//! In a scenario, `[run] speed` is a number (m/s), a table `{ t = [...], v = [...] }`
//! (s, m/s), or `{ file = "speed.csv" }`, a CSV with columns `t, v` that the front end
//! reads relative to the scenario file.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// `[run] speed`: constant, a (t, v) table, or a file the front end reads.
#[derive(Debug, Clone, PartialEq)]
pub enum Speed {
    /// Constant speed (m/s).
    Constant(f64),
    /// Speed linear between knots (t in s, v in m/s).
    Profile {
        /// Knot times (s), increasing.
        t: Vec<f64>,
        /// Speed at each knot (m/s), ≥ 0.
        v: Vec<f64>,
    },
    /// A CSV of `t, v` not yet read (path relative to the scenario file).
    File(String),
}

impl Default for Speed {
    fn default() -> Self {
        Speed::Constant(10.0)
    }
}

impl std::fmt::Display for Speed {
    /// `10` for a constant speed (m/s), `8–12 (profile)` for a profile.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Speed::Constant(v) => write!(f, "{v}"),
            Speed::Profile { v, .. } => {
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                write!(f, "{lo}–{hi} (profile)")
            }
            Speed::File(p) => write!(f, "from {p}"),
        }
    }
}

impl From<f64> for Speed {
    fn from(v: f64) -> Self {
        Speed::Constant(v)
    }
}

/// The table forms of [`Speed`] as written in TOML or JSON.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct SpeedTable {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    t: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    v: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    file: Option<String>,
}

impl Serialize for Speed {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Speed::Constant(v) => s.serialize_f64(*v),
            Speed::Profile { t, v } => SpeedTable {
                t: Some(t.clone()),
                v: Some(v.clone()),
                file: None,
            }
            .serialize(s),
            Speed::File(f) => SpeedTable {
                t: None,
                v: None,
                file: Some(f.clone()),
            }
            .serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Speed {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Speed;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a speed in m/s, a table { t = [...], v = [...] }, or { file = \"speed.csv\" }",
                )
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Speed, E> {
                Ok(Speed::Constant(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Speed, E> {
                Ok(Speed::Constant(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Speed, E> {
                Ok(Speed::Constant(v as f64))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<Speed, A::Error> {
                use serde::de::Error as _;
                let tab =
                    SpeedTable::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                match tab {
                    SpeedTable {
                        t: Some(t),
                        v: Some(v),
                        file: None,
                    } => Ok(Speed::Profile { t, v }),
                    SpeedTable {
                        t: None,
                        v: None,
                        file: Some(f),
                    } => Ok(Speed::File(f)),
                    _ => Err(A::Error::custom(
                        "give either both `t` (s) and `v` (m/s), or `file` (a CSV of t, v)",
                    )),
                }
            }
        }
        d.deserialize_any(V)
    }
}

impl Speed {
    /// The travel this speed describes, checked (`key` names it in messages).
    pub fn travel(&self, key: &str) -> Result<Travel> {
        match self {
            Speed::Constant(v) => {
                crate::error::require_positive(key, *v)?;
                Ok(Travel::Constant(*v))
            }
            Speed::Profile { t, v } => Ok(Travel::Profile(Arc::new(SpeedProfile::new(
                t.clone(),
                v.clone(),
                key,
            )?))),
            Speed::File(f) => Err(Error::param(
                key,
                f,
                "the speed file has not been read",
                "load the scenario from its file (frw run, frw.Scenario.load) so the path can be resolved",
            )),
        }
    }

    /// The constant speed (m/s), or an error naming `key` for a profile (the frequency
    /// domain needs one speed).
    pub fn constant(&self, key: &str) -> Result<f64> {
        match self {
            Speed::Constant(v) => Ok(*v),
            _ => Err(Error::param(
                key,
                "a profile",
                "a frequency-domain response needs one constant speed",
                "give run.speed as a number (m/s)",
            )),
        }
    }
}

/// A checked speed profile with its distance at each knot.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    t: Vec<f64>,
    v: Vec<f64>,
    /// Distance travelled at each knot from t = 0 (m).
    x: Vec<f64>,
    /// The first knot and the spacing (s) when the knots are evenly spaced (a speed
    /// channel's samples), so a time's segment is found by division, not a search.
    even: Option<(f64, f64)>,
}

impl SpeedProfile {
    /// Checks the table: at least two knots, t increasing and starting at or before 0,
    /// every v finite and ≥ 0, some v > 0.
    pub fn new(t: Vec<f64>, v: Vec<f64>, key: &str) -> Result<Self> {
        let bad = |what: String, hint: &str| Err(Error::param(key, "a profile", &what, hint));
        if t.len() != v.len() {
            return bad(
                format!("{} times but {} speeds", t.len(), v.len()),
                "give one speed per time",
            );
        }
        if t.len() < 2 {
            return bad(
                "fewer than two knots".into(),
                "give at least the start and the end",
            );
        }
        if !(t[0] <= 0.0) {
            return bad(
                format!("starts at t = {} s, after the run's start", t[0]),
                "start the profile at t = 0",
            );
        }
        if let Some(k) = (1..t.len()).find(|&k| !(t[k] > t[k - 1] && t[k].is_finite())) {
            return bad(
                format!("time does not increase at knot {} (t = {} s)", k + 1, t[k]),
                "sort the knots by t and drop duplicates",
            );
        }
        if let Some(k) = v.iter().position(|s| !(s.is_finite() && *s >= 0.0)) {
            return bad(
                format!("speed {} m/s at knot {} is not >= 0", v[k], k + 1),
                "give speeds in m/s, >= 0",
            );
        }
        if !v.iter().any(|&s| s > 0.0) {
            return bad(
                "the vehicle never moves".into(),
                "give a speed > 0 somewhere",
            );
        }
        let mut x = Vec::with_capacity(t.len());
        x.push(-v[0] * t[0]);
        for k in 1..t.len() {
            x.push(x[k - 1] + 0.5 * (v[k] + v[k - 1]) * (t[k] - t[k - 1]));
        }
        // distance counted from t = 0
        let x_at_0 = {
            let k = t.partition_point(|&tk| tk <= 0.0).saturating_sub(1);
            let tau = -t[k];
            let a = (v[k + 1] - v[k]) / (t[k + 1] - t[k]);
            x[k] + v[k] * tau + 0.5 * a * tau * tau
        };
        x.iter_mut().for_each(|xk| *xk -= x_at_0);
        let h = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
        let even = t
            .windows(2)
            .all(|p| ((p[1] - p[0]) - h).abs() <= 1e-6 * h)
            .then_some((t[0], h));
        Ok(SpeedProfile { t, v, x, even })
    }

    /// Last time the profile covers (s).
    pub fn end(&self) -> f64 {
        *self.t.last().expect("two knots")
    }

    /// Knot times (s).
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// Knot speeds (m/s).
    pub fn speeds(&self) -> &[f64] {
        &self.v
    }

    /// The segment holding t: the number of knots at or before t, less one, kept
    /// within the table. For even knots the division's guess is corrected against the
    /// knots themselves, so it is the search's answer to the bit.
    #[inline]
    fn segment(&self, t: f64) -> usize {
        let n = self.t.len();
        let at_or_before = match self.even {
            Some((t0, h)) => {
                let mut c = ((t - t0) / h + 1.0).floor().clamp(0.0, n as f64) as usize;
                while c < n && self.t[c] <= t {
                    c += 1;
                }
                while c > 0 && self.t[c - 1] > t {
                    c -= 1;
                }
                c
            }
            None => self.t.partition_point(|&tk| tk <= t),
        };
        at_or_before.clamp(1, n - 1) - 1
    }

    /// (x, v, a) at time t (m, m/s, m/s²); held at the last knot's speed past the end.
    #[inline]
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let k = self.segment(t);
        let a = (self.v[k + 1] - self.v[k]) / (self.t[k + 1] - self.t[k]);
        let tau = t - self.t[k];
        if t > self.end() {
            let n = self.t.len() - 1;
            return (self.x[n] + self.v[n] * (t - self.end()), self.v[n], 0.0);
        }
        (
            self.x[k] + self.v[k] * tau + 0.5 * a * tau * tau,
            self.v[k] + a * tau,
            a,
        )
    }
}

/// A run's motion along the course, evaluated at every RK4 stage.
#[derive(Debug, Clone, PartialEq)]
pub enum Travel {
    /// Constant speed (m/s).
    Constant(f64),
    /// A speed profile.
    Profile(Arc<SpeedProfile>),
}

impl Travel {
    /// Distance from the start (m), speed (m/s) and acceleration (m/s²) at time t (s).
    #[inline]
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        match self {
            Travel::Constant(v) => (v * t, *v, 0.0),
            Travel::Profile(p) => p.at(t),
        }
    }

    /// Distance travelled by time t (m).
    #[inline]
    pub fn distance(&self, t: f64) -> f64 {
        self.at(t).0
    }

    /// First time (s) the distance reaches `x` (m), by bisection (the distance never
    /// decreases); `None` if it is not reached by `t_max`.
    pub fn time_at(&self, x: f64, t_max: f64) -> Option<f64> {
        if let Travel::Constant(v) = self {
            let t = x / v;
            return (t <= t_max).then_some(t.max(0.0));
        }
        if self.distance(t_max) < x {
            return None;
        }
        let (mut lo, mut hi) = (0.0, t_max);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.distance(mid) < x {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(hi)
    }

    /// Refuses a profile that ends before `duration` (s), naming the distances.
    pub(crate) fn covers(&self, duration: f64, key: &str) -> Result<()> {
        if let Travel::Profile(p) = self
            && p.end() < duration - 1e-9
        {
            return Err(Error::param(
                key,
                "a profile",
                &format!(
                    "it ends at t = {} s ({:.1} m travelled), but the run lasts {duration} s",
                    p.end(),
                    self.distance(p.end())
                ),
                "extend the profile to the run's duration, or shorten run.duration",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn even_knots_find_the_segment_the_search_finds() {
        // a speed channel at 200 Hz from t = -0.1 s (knot times as a logger's grid makes
        // them: k/fs, not sums of steps)
        let t: Vec<f64> = (0..2001).map(|k| -0.1 + k as f64 / 200.0).collect();
        let v: Vec<f64> = t.iter().map(|t| 10.0 + (0.7 * t).sin()).collect();
        let p = SpeedProfile::new(t.clone(), v, "speed").unwrap();
        assert!(p.even.is_some());
        let searched = |x: f64| t.partition_point(|&tk| tk <= x).clamp(1, t.len() - 1) - 1;
        let mut probes: Vec<f64> = t.clone();
        probes.extend(t.iter().map(|x| x.next_up()));
        probes.extend(t.iter().map(|x| x.next_down()));
        probes.extend((0..5000).map(|k| -1.0 + k as f64 * 0.00237));
        for x in probes {
            assert_eq!(p.segment(x), searched(x), "t = {x}");
        }
        // uneven knots keep the search
        let q = SpeedProfile::new(vec![0.0, 1.0, 3.0], vec![1.0, 2.0, 2.0], "speed").unwrap();
        assert!(q.even.is_none());
    }

    #[test]
    fn a_profile_integrates_the_speed_exactly() {
        // 10 m/s to 14 m/s over 4 s, then 14 m/s
        let p =
            SpeedProfile::new(vec![0.0, 4.0, 10.0], vec![10.0, 14.0, 14.0], "run.speed").unwrap();
        let (x, v, a) = p.at(2.0);
        assert!((x - (10.0 * 2.0 + 0.5 * 1.0 * 4.0)).abs() < 1e-12);
        assert!((v - 12.0).abs() < 1e-12 && (a - 1.0).abs() < 1e-12);
        let (x, v, a) = p.at(6.0);
        assert!((x - (48.0 + 28.0)).abs() < 1e-12, "{x}");
        assert!((v - 14.0).abs() < 1e-12 && a == 0.0);
        let tr = Travel::Profile(Arc::new(p));
        let t = tr.time_at(76.0, 10.0).unwrap();
        assert!((t - 6.0).abs() < 1e-9, "{t}");
        assert!(tr.time_at(1e4, 10.0).is_none());
    }

    #[test]
    fn bad_profiles_are_refused_with_the_place() {
        let e = |t: Vec<f64>, v: Vec<f64>| {
            SpeedProfile::new(t, v, "run.speed")
                .unwrap_err()
                .to_string()
        };
        assert!(e(vec![0.0, 1.0], vec![1.0]).contains("2 times but 1 speeds"));
        assert!(e(vec![0.0, 2.0, 2.0], vec![1.0; 3]).contains("knot 3"));
        assert!(e(vec![1.0, 2.0], vec![1.0; 2]).contains("t = 1 s"));
        assert!(e(vec![0.0, 2.0], vec![1.0, -1.0]).contains("knot 2"));
        let tr = Speed::Profile {
            t: vec![0.0, 5.0],
            v: vec![10.0, 10.0],
        }
        .travel("run.speed")
        .unwrap();
        let e = tr.covers(30.0, "run.speed").unwrap_err().to_string();
        assert!(e.contains("ends at t = 5 s (50.0 m travelled)"), "{e}");
    }

    #[test]
    fn speed_reads_a_number_a_table_or_a_file() {
        #[derive(Deserialize)]
        struct R {
            speed: Speed,
        }
        let r: R = toml::from_str("speed = 12").unwrap();
        assert_eq!(r.speed, Speed::Constant(12.0));
        let r: R = toml::from_str("speed = { t = [0, 10], v = [8.0, 12.0] }").unwrap();
        assert!(matches!(r.speed, Speed::Profile { .. }));
        let r: R = toml::from_str("speed = { file = \"v.csv\" }").unwrap();
        assert_eq!(r.speed, Speed::File("v.csv".into()));
        let e = toml::from_str::<R>("speed = { t = [0, 10] }")
            .err()
            .unwrap();
        assert!(e.to_string().contains("both `t`"), "{e}");
        let e = toml::from_str::<R>("speed = { tt = [0, 10] }")
            .err()
            .unwrap();
        assert!(e.to_string().contains("tt"), "{e}");
    }
}
