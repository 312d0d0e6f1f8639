//! The channel dictionary of `docs/model.md`: one set of names for MCAP fields, CSV columns,
//! Python keys and report tables, and the per-sample record the simulator emits.

use std::ops::ControlFlow;

use crate::vehicle::STATIONS;

/// Number of channels, `t` included.
pub const N_CHANNELS: usize = 7 + 7 * STATIONS;

/// Channel names in their canonical order (`t` first).
pub const NAMES: [&str; N_CHANNELS] = [
    "t",
    "body_z",
    "body_vz",
    "body_acc",
    "pitch",
    "pitch_rate",
    "pitch_acc",
    "wheel_z_1",
    "wheel_z_2",
    "wheel_z_3",
    "wheel_z_4",
    "wheel_z_5",
    "wheel_acc_1",
    "wheel_acc_2",
    "wheel_acc_3",
    "wheel_acc_4",
    "wheel_acc_5",
    "defl_1",
    "defl_2",
    "defl_3",
    "defl_4",
    "defl_5",
    "load_1",
    "load_2",
    "load_3",
    "load_4",
    "load_5",
    "dyn_load_1",
    "dyn_load_2",
    "dyn_load_3",
    "dyn_load_4",
    "dyn_load_5",
    "contact_1",
    "contact_2",
    "contact_3",
    "contact_4",
    "contact_5",
    "road_1",
    "road_2",
    "road_3",
    "road_4",
    "road_5",
];

/// SI unit of each channel, in [`NAMES`] order.
pub fn unit(name: &str) -> &'static str {
    let stem = name
        .trim_end_matches(|c: char| c.is_ascii_digit())
        .trim_end_matches('_');
    match stem {
        "t" => "s",
        "body_z" | "wheel_z" | "defl" | "road" => "m",
        "body_vz" => "m/s",
        "body_acc" | "wheel_acc" => "m/s^2",
        "pitch" => "rad",
        "pitch_rate" => "rad/s",
        "pitch_acc" => "rad/s^2",
        "load" | "dyn_load" => "N",
        "contact" => "1",
        _ => "",
    }
}

/// Index of a channel name in [`NAMES`].
pub fn index(name: &str) -> Option<usize> {
    NAMES.iter().position(|n| *n == name)
}

/// The valid name nearest to `name` by edit distance, for "did you mean" hints.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    // At equal distance, a candidate that holds the name's letters in order wins: a
    // dropped letter (`sped` for `speed`, not `seed`) is the commonest slip.
    candidates
        .into_iter()
        .min_by_key(|c| (levenshtein(name, c), !is_subsequence(name, c)))
}

/// Whether `a`'s characters appear in `b` in order.
fn is_subsequence(a: &str, b: &str) -> bool {
    let mut rest = b.chars();
    a.chars().all(|ca| rest.any(|cb| cb == ca))
}

/// Levenshtein edit distance between two strings.
pub fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// One output sample: every channel of the dictionary at time `t`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Integration step counter of this sample.
    pub step: u64,
    /// Time (s) = step·dt.
    pub t: f64,
    /// Hull heave (m), acceleration…: `[z, vz, acc]`.
    pub body: [f64; 3],
    /// Hull pitch `[θ (rad), θ̇ (rad/s), θ̈ (rad/s²)]`.
    pub pitch: [f64; 3],
    /// Wheel heave (m).
    pub wheel_z: [f64; STATIONS],
    /// Wheel vertical velocity (m/s); not a dictionary channel, kept for the 3-D view.
    pub wheel_vz: [f64; STATIONS],
    /// Wheel acceleration (m/s²).
    pub wheel_acc: [f64; STATIONS],
    /// Suspension deflection (m), compression positive.
    pub defl: [f64; STATIONS],
    /// Total contact force (N).
    pub load: [f64; STATIONS],
    /// Contact force minus the static load (N).
    pub dyn_load: [f64; STATIONS],
    /// 1 while the wheel touches the track.
    pub contact: [f64; STATIONS],
    /// Road elevation under each station (m).
    pub road: [f64; STATIONS],
    /// The travel `[x (m), v (m/s), a (m/s²)]` of the hull along the course; not a
    /// dictionary channel, kept for the virtual sensors and the 3-D view.
    pub travel: [f64; 3],
}

impl Sample {
    /// All channels in [`NAMES`] order.
    pub fn values(&self) -> [f64; N_CHANNELS] {
        let mut v = [0.0; N_CHANNELS];
        v[0] = self.t;
        v[1..4].copy_from_slice(&self.body);
        v[4..7].copy_from_slice(&self.pitch);
        for (g, arr) in [
            &self.wheel_z,
            &self.wheel_acc,
            &self.defl,
            &self.load,
            &self.dyn_load,
            &self.contact,
            &self.road,
        ]
        .into_iter()
        .enumerate()
        {
            v[7 + g * STATIONS..7 + (g + 1) * STATIONS].copy_from_slice(arr);
        }
        v
    }
}

/// A whole run in memory, column by column (the [`Sink`] for analysis).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Channels {
    /// One column per entry of [`NAMES`].
    pub columns: Vec<Vec<f64>>,
}

impl Channels {
    /// An empty recorder with room for `capacity` samples.
    pub fn with_capacity(capacity: usize) -> Self {
        Channels {
            columns: (0..N_CHANNELS)
                .map(|_| Vec::with_capacity(capacity))
                .collect(),
        }
    }

    /// Appends one sample.
    pub fn push(&mut self, s: &Sample) {
        if self.columns.is_empty() {
            self.columns = vec![Vec::new(); N_CHANNELS];
        }
        for (col, v) in self.columns.iter_mut().zip(s.values()) {
            col.push(v);
        }
    }

    /// The column of a channel, by name.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        index(name)
            .and_then(|i| self.columns.get(i))
            .map(Vec::as_slice)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Whether no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A recorder of some of the dictionary's columns only: a run read for a few channels (a
/// fit's simulations, read for the channels it compares) writes those alone. A run's
/// columns are written once each, so at a fit's rates (every step a sample) their memory
/// traffic costs as much as the steps do; the others are left empty in
/// [`Recorder::into_channels`].
#[derive(Debug, Clone)]
pub struct Recorder {
    /// Indices into [`NAMES`] of the columns kept, ascending.
    keep: Vec<usize>,
    /// Their samples, in the order of `keep`.
    columns: Vec<Vec<f64>>,
}

impl Recorder {
    /// A recorder of the columns named `keep` (every one when `keep` is `None`), with
    /// room for `capacity` samples. Names outside the dictionary are ignored.
    pub fn new(keep: Option<&[&str]>, capacity: usize) -> Self {
        let mut keep: Vec<usize> = match keep {
            Some(names) => names.iter().filter_map(|n| index(n)).collect(),
            None => (0..N_CHANNELS).collect(),
        };
        keep.sort_unstable();
        keep.dedup();
        let columns = keep.iter().map(|_| Vec::with_capacity(capacity)).collect();
        Recorder { keep, columns }
    }

    /// The run as [`Channels`]: the columns kept, and the others empty.
    pub fn into_channels(self) -> Channels {
        let mut columns = vec![Vec::new(); N_CHANNELS];
        for (i, col) in self.keep.into_iter().zip(self.columns) {
            columns[i] = col;
        }
        Channels { columns }
    }
}

impl Sink for Recorder {
    fn record(&mut self, sample: &Sample) -> ControlFlow<()> {
        let v = sample.values();
        for (col, &i) in self.columns.iter_mut().zip(&self.keep) {
            col.push(v[i]);
        }
        ControlFlow::Continue(())
    }
}

/// Named columns of equal length: a CSV table, a log read back, a twin run. (The
/// simulation's own output is [`Channels`], indexed by the dictionary.)
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Columns {
    /// Column names, in order.
    pub names: Vec<String>,
    /// Columns, same order.
    pub columns: Vec<Vec<f64>>,
}

impl Columns {
    /// A column by name.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_units_known() {
        for (i, n) in NAMES.iter().enumerate() {
            assert_eq!(index(n), Some(i));
            assert!(!unit(n).is_empty(), "{n}");
        }
        assert_eq!(unit("dyn_load_3"), "N");
        assert_eq!(unit("wheel_acc_5"), "m/s^2");
    }

    #[test]
    fn sample_values_land_in_their_columns() {
        let s = Sample {
            t: 1.5,
            body: [1.0, 2.0, 3.0],
            defl: [0.1, 0.2, 0.3, 0.4, 0.5],
            road: [9.0; 5],
            ..Default::default()
        };
        let v = s.values();
        assert_eq!(v[index("t").unwrap()], 1.5);
        assert_eq!(v[index("body_acc").unwrap()], 3.0);
        assert_eq!(v[index("defl_4").unwrap()], 0.4);
        assert_eq!(v[index("road_5").unwrap()], 9.0);
    }

    #[test]
    fn nearest_name_suggests_a_fix() {
        assert_eq!(nearest("body_ac", NAMES), Some("body_acc"));
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        // one edit from both; the dropped letter wins whichever comes first
        assert_eq!(nearest("sped", ["seed", "speed"]), Some("speed"));
        assert_eq!(nearest("sped", ["speed", "seed"]), Some("speed"));
    }
}

/// Where a run's samples go. Return `ControlFlow::Break(())` to stop the run early (the
/// sink keeps its own error, e.g. a failed write).
pub trait Sink {
    /// Receives one output sample.
    fn record(&mut self, sample: &Sample) -> ControlFlow<()>;
}

impl Sink for Channels {
    fn record(&mut self, sample: &Sample) -> ControlFlow<()> {
        self.push(sample);
        ControlFlow::Continue(())
    }
}

impl<F: FnMut(&Sample) -> ControlFlow<()>> Sink for F {
    fn record(&mut self, sample: &Sample) -> ControlFlow<()> {
        self(sample)
    }
}

/// Sends every sample to two sinks; stops when either stops.
#[derive(Debug)]
pub struct Tee<'a, A: Sink, B: Sink>(pub &'a mut A, pub &'a mut B);

impl<A: Sink, B: Sink> Sink for Tee<'_, A, B> {
    fn record(&mut self, sample: &Sample) -> ControlFlow<()> {
        self.0.record(sample)?;
        self.1.record(sample)
    }
}
