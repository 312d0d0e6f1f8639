//! A diagnosis as an MCAP log: the held-out run measured and as each model predicts it,
//! for overlaying in Foxglove where the gap happens (`configs/foxglove_layout.json`'s
//! second tab).
//!
//! Topics, each a flat record `frw.Traces` with the same fields (`t`, then the measured
//! channels under their names, in their units), at the analysis rate over the scored
//! window ([`frw_diagnosis::diagnose::Traces`]):
//! - `/measured`: the measured channels, in the analysed band;
//! - `/nominal`, `/recalibrated`, `/corrected`: the three models' predictions, each
//!   channel's sensor model (delay, gain, offset) applied;
//! - `/residual`: measured − corrected.
//!
//! Metadata: `frw` (version), `diagnosis` (verdict, effects, confidence, the weights,
//! costs, message, the limited speeds with their bands) and `fitted_params` (each
//! parameter of the chosen model, `key` → value in its unit, `key.sigma`,
//! `key.interval` and `key.identified`).

use std::collections::BTreeMap;
use std::path::Path;

use frw_diagnosis::diagnose::{Diagnosis, Traces};

use crate::error::{Error, Result};
use crate::mcap_log::{Batch, Encoding, LogWriter, Record};

/// The topics, in the order written.
pub const TOPICS: [&str; 5] = [
    "/measured",
    "/nominal",
    "/recalibrated",
    "/corrected",
    "/residual",
];

/// Writes diagnosis `d` to `path` in `encoding` (atomically). Returns the number of
/// messages written.
pub fn write(path: &Path, d: &Diagnosis, encoding: Encoding) -> Result<u64> {
    let tr: &Traces = &d.traces;
    if tr.t.is_empty() {
        return Err(Error::mcap(
            path,
            "the diagnosis has no held-out traces to log",
        ));
    }
    let mut fields = vec!["t"];
    fields.extend(tr.channels.iter().map(String::as_str));
    let record = Record::new(encoding, "frw.Traces", &fields);
    let mut log = LogWriter::open(path)?;
    let ids = TOPICS
        .iter()
        .map(|t| log.add_record(t, &record))
        .collect::<Result<Vec<u16>>>()?;
    let residual: Vec<Vec<f64>> = tr
        .measured
        .iter()
        .zip(&tr.corrected)
        .map(|(m, c)| m.iter().zip(c).map(|(a, b)| a - b).collect())
        .collect();
    let rows = [
        &tr.measured,
        &tr.nominal,
        &tr.recalibrated,
        &tr.corrected,
        &residual,
    ];
    let fs = d.analysis_rate;
    let first = (tr.t[0] * fs).round() as u64;
    let mut batch = Batch::default();
    let mut values = vec![0.0; fields.len()];
    for (k, &t) in tr.t.iter().enumerate() {
        // log time from the sample counter
        let time = ((first + k as u64) as f64 * 1e9 / fs).round() as u64;
        values[0] = t;
        for (&id, row) in ids.iter().zip(rows) {
            for (v, ch) in values[1..].iter_mut().zip(row.iter()) {
                *v = ch[k];
            }
            record.write(&values, &mut batch.bytes);
            batch.seal(id, time);
        }
        if batch.index.len() >= 4096 {
            log.write(&batch)?;
            batch.clear();
        }
    }
    log.write(&batch)?;
    log.finish(&metadata(d))
}

/// The metadata records of a diagnosis log.
fn metadata(d: &Diagnosis) -> BTreeMap<String, BTreeMap<String, String>> {
    let v = &d.verdict;
    let kind = serde_json::to_value(v.kind)
        .ok()
        .and_then(|k| k.as_str().map(str::to_string))
        .unwrap_or_default();
    let diagnosis = BTreeMap::from([
        ("verdict".to_string(), kind),
        ("effects".to_string(), v.effects.join(",")),
        ("confidence".to_string(), v.confidence.to_string()),
        ("low_confidence".to_string(), v.low_confidence.to_string()),
        (
            "weights".to_string(),
            v.weights
                .iter()
                .map(|w| format!("{}={}", w.hypothesis, w.weight))
                .collect::<Vec<_>>()
                .join(" "),
        ),
        ("interval_level".to_string(), d.level.to_string()),
        (
            "limited_speeds".to_string(),
            d.limits
                .iter()
                .map(|b| b.sentence(&d.options.limits.speeds))
                .collect::<Vec<_>>()
                .join("; "),
        ),
        ("message".to_string(), v.message.clone()),
        ("fit_run".to_string(), d.fit_run.clone()),
        ("holdout_run".to_string(), d.holdout_run.clone()),
        (
            "nominal_cost".to_string(),
            d.shrink.nominal_cost.to_string(),
        ),
        (
            "recalibrated_cost".to_string(),
            d.shrink.null_cost.to_string(),
        ),
        (
            "corrected_cost".to_string(),
            d.shrink.chosen_cost.to_string(),
        ),
        (
            "band_hz".to_string(),
            format!("{} {}", d.band[0], d.band[1]),
        ),
        ("analysis_rate_hz".to_string(), d.analysis_rate.to_string()),
    ]);
    let mut params = BTreeMap::new();
    for p in &d.params {
        params.insert(p.key.clone(), p.value.to_string());
        params.insert(format!("{}.sigma", p.key), p.sigma.to_string());
        params.insert(
            format!("{}.interval", p.key),
            format!("{} {}", p.interval[0], p.interval[1]),
        );
        params.insert(format!("{}.identified", p.key), p.identified.to_string());
        params.insert(format!("{}.unit", p.key), p.unit.clone());
    }
    BTreeMap::from([
        (
            "frw".to_string(),
            BTreeMap::from([("version".to_string(), frw_core::VERSION.to_string())]),
        ),
        ("diagnosis".to_string(), diagnosis),
        ("fitted_params".to_string(), params),
    ])
}
