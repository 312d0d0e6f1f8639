//! `frw diagnose` and `frw twin`: each a request, the one function that runs it
//! ([`diagnose`], [`twin`]) and its report — the diagnosis with the files it wrote, and
//! the twin cases written.

use std::path::PathBuf;
use std::time::Instant;

use frw_diagnosis::diagnose::{Diagnosis, Options};
use frw_diagnosis::measurement::RunPrep;
use frw_diagnosis::plan::{Evidence, NextTest, Plan, next_test};
use frw_diagnosis::twin::logger::make_logger_case;
use frw_diagnosis::twin::{Hidden, TwinOptions, make_case};
use frw_io::mcap_log::Encoding;
use frw_io::measured::{read_measured, write_logger_case, write_twin_case};
use frw_io::measurement::MeasurementFile;
use frw_io::scenario_file::{ScenarioFile, to_toml};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Where the corrected scenario goes unless asked otherwise.
pub const CORRECTED: &str = "corrected.toml";
/// The best next test as a scenario under the leading hypothesis, beside the corrected
/// scenario.
pub const NEXT_TEST: &str = "next_test.toml";
/// The best next test as a measurement plan, beside the corrected scenario.
pub const NEXT_TEST_PLAN: &str = "next_test_plan.toml";

/// The measured data a diagnosis is given.
#[derive(Debug, Clone, PartialEq)]
pub enum Measured {
    /// Runs in the ideal layout (CSV or MCAP): the fit run, and the held-out one (by
    /// default the fit run's last 40 %).
    Runs {
        /// Measured run to fit on.
        fit: PathBuf,
        /// Held-out measured run.
        holdout: Option<PathBuf>,
    },
    /// A measurement description (TOML): logger files, sensors, speed source, course.
    Description(PathBuf),
}

/// What `frw diagnose` is asked for. From keys (Python's, a JSON request) it reads
/// `fit` and `holdout`, or `measurement`, beside the fields below.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "DiagnoseKeys")]
pub struct DiagnoseRequest {
    /// The nominal model (scenario TOML); `None`: the measurement description's
    /// `scenario`.
    pub model: Option<PathBuf>,
    /// The measured data.
    pub measured: Measured,
    /// How to diagnose ([`Options::default`] unless asked otherwise).
    pub options: Options,
    /// Where to write the corrected scenario (`corrected.toml` by default).
    pub corrected: PathBuf,
    /// Where to write the held-out run, measured and as the three models predict it, as
    /// an MCAP log.
    pub log: Option<PathBuf>,
    /// The log's message encoding.
    pub encoding: Encoding,
    /// Conditions a next test may vary: with a plan, the candidates are ranked and the
    /// best test written beside the corrected scenario ([`NEXT_TEST`], [`NEXT_TEST_PLAN`]).
    pub plan: Option<Plan>,
}

/// The keys of a [`DiagnoseRequest`].
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct DiagnoseKeys {
    model: Option<PathBuf>,
    fit: Option<PathBuf>,
    holdout: Option<PathBuf>,
    measurement: Option<PathBuf>,
    options: Options,
    corrected: PathBuf,
    log: Option<PathBuf>,
    encoding: Encoding,
    plan: Option<Plan>,
}

impl Default for DiagnoseKeys {
    fn default() -> Self {
        let r = DiagnoseRequest::new(Measured::Description(PathBuf::new()));
        DiagnoseKeys {
            model: r.model,
            fit: None,
            holdout: None,
            measurement: None,
            options: r.options,
            corrected: r.corrected,
            log: r.log,
            encoding: r.encoding,
            plan: r.plan,
        }
    }
}

impl TryFrom<DiagnoseKeys> for DiagnoseRequest {
    type Error = String;
    fn try_from(k: DiagnoseKeys) -> std::result::Result<Self, String> {
        let measured = match (k.fit, k.holdout, k.measurement) {
            (Some(fit), holdout, None) => Measured::Runs { fit, holdout },
            (None, None, Some(m)) => Measured::Description(m),
            (None, None, None) => {
                return Err(
                    "give a fit run (`fit`) or a measurement description (`measurement`)".into(),
                );
            }
            _ => return Err("give fit/holdout runs or a measurement description, not both".into()),
        };
        Ok(DiagnoseRequest {
            model: k.model,
            measured,
            options: k.options,
            corrected: k.corrected,
            log: k.log,
            encoding: k.encoding,
            plan: k.plan,
        })
    }
}

impl DiagnoseRequest {
    /// A request for `measured` with every default: the description's model, the
    /// default options, `corrected.toml`, no log.
    pub fn new(measured: Measured) -> Self {
        DiagnoseRequest {
            model: None,
            measured,
            options: Options::default(),
            corrected: PathBuf::from(CORRECTED),
            log: None,
            encoding: Encoding::default(),
            plan: None,
        }
    }
}

/// A diagnosis run by [`diagnose`], with the files it wrote.
#[derive(Debug, Clone)]
pub struct Diagnosed {
    /// The nominal model's file.
    pub model: PathBuf,
    /// The diagnosis.
    pub diagnosis: Diagnosis,
    /// For a measurement description: how each run was aligned and cut.
    pub measurement: Option<Vec<RunPrep>>,
    /// The corrected scenario written.
    pub corrected: PathBuf,
    /// The MCAP log written, if asked for.
    pub log: Option<PathBuf>,
    /// The Foxglove layout written beside it.
    pub layout: Option<PathBuf>,
    /// Wall time of the diagnosis itself (s).
    pub seconds: f64,
    /// With a plan: the next test ranked, and the scenario and measurement plan written.
    pub next_test: Option<(NextTest, PathBuf, PathBuf)>,
    /// Each estimated road as a course profile, beside the corrected scenario.
    pub road_files: Vec<PathBuf>,
}

impl Diagnosed {
    /// The report of `frw diagnose --json`; `report` is the HTML report's index a front
    /// end wrote beside it.
    pub fn report(&self, report: Option<PathBuf>) -> DiagnoseReport<'_> {
        DiagnoseReport {
            diagnosis: &self.diagnosis,
            corrected_path: self.corrected.clone(),
            log: self.log.clone(),
            layout: self.layout.clone(),
            report,
            seconds: self.seconds,
            measurement: self.measurement.as_deref(),
            road_files: self.road_files.clone(),
            next_test: self.next_test.as_ref().map(|(nt, s, p)| NextTestReport {
                next_test: nt,
                scenario: s.clone(),
                plan: p.clone(),
            }),
        }
    }
}

/// Runs `frw diagnose`: reads the model and the measured data, validates the options,
/// diagnoses, and writes the corrected scenario (with a header naming what corrected it)
/// and the log, each atomically.
pub fn diagnose(req: &DiagnoseRequest) -> Result<Diagnosed> {
    req.options.validate()?;
    let mf = match &req.measured {
        Measured::Description(p) => Some(MeasurementFile::load(p)?),
        Measured::Runs { .. } => None,
    };
    let model = match (
        &req.model,
        mf.as_ref().and_then(MeasurementFile::scenario_path),
    ) {
        (Some(m), _) => m.clone(),
        (None, Some(m)) => m,
        (None, None) => {
            return Err(Error::Input(
                "no nominal model: give --model, or `scenario` in the measurement description"
                    .into(),
            ));
        }
    };
    let sf = ScenarioFile::load(&model)?;
    let start = Instant::now();
    let (d, measurement) = match (&mf, &req.measured) {
        (Some(mf), _) => {
            let md = mf
                .diagnose(&sf.scenario, &req.options)
                .map_err(|e| Error::during("diagnosing", &mf.path, e.into()))?;
            (md.diagnosis, Some(md.runs))
        }
        (None, Measured::Runs { fit, holdout }) => {
            let speed = sf.scenario.run.speed.constant("run.speed").ok();
            let fit_run = read_measured(fit, speed)?;
            let holdout = holdout
                .as_deref()
                .map(|p| read_measured(p, speed))
                .transpose()?;
            let d = frw_diagnosis::diagnose(&sf.scenario, fit_run, holdout, &req.options)
                .map_err(|e| Error::during("diagnosing", fit, e.into()))?;
            (d, None)
        }
        (None, Measured::Description(_)) => unreachable!("a description is loaded above"),
    };
    let seconds = start.elapsed().as_secs_f64();
    let header = format!(
        "# frw diagnose: {} corrected ({}), fitted on {}, held out {}\n",
        model.display(),
        if d.verdict.effects.is_empty() {
            "recalibration".to_string()
        } else {
            d.verdict.effects.join(" + ")
        },
        d.fit_run,
        d.holdout_run
    );
    let bands: String = d
        .limits
        .iter()
        .map(|b| format!("# {}\n", b.sentence(&req.options.limits.speeds)))
        .collect();
    let text = header + &bands + &to_toml(&d.corrected);
    frw_io::atomic::write_atomic(&req.corrected, |w| w.write_all(text.as_bytes()))?;
    let road_files = write_roads(&d, &req.corrected)?;
    let (log, layout) = match &req.log {
        Some(p) => {
            frw_io::diagnosis_log::write(p, &d, req.encoding)?;
            (Some(p.clone()), Some(frw_io::layout::write_beside(p)?))
        }
        None => (None, None),
    };
    let next_test = match &req.plan {
        Some(plan) => {
            let nt = next_test(&sf.scenario, &Evidence::of(&d), plan)?;
            let dir = req.corrected.parent().unwrap_or(std::path::Path::new(""));
            let (scenario, plan_path) = (dir.join(NEXT_TEST), dir.join(NEXT_TEST_PLAN));
            write_next_test(&nt, &scenario, &plan_path)?;
            Some((nt, scenario, plan_path))
        }
        None => None,
    };
    Ok(Diagnosed {
        model,
        diagnosis: d,
        measurement,
        corrected: req.corrected.clone(),
        log,
        layout,
        seconds,
        next_test,
        road_files,
    })
}

/// Writes each road of `d` estimated from the vehicle's channels as a course profile
/// beside `corrected`: `road_estimate_<k>.csv` (k from 1, fit runs first), columns `x`
/// and `z` (m, as `road.profile` reads them) and `z_sd`, the estimate's posterior error
/// rms over its resolved bands (m).
fn write_roads(d: &Diagnosis, corrected: &std::path::Path) -> Result<Vec<PathBuf>> {
    let dir = corrected.parent().unwrap_or(std::path::Path::new(""));
    d.roads
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let path = dir.join(format!("road_estimate_{}.csv", k + 1));
            let (x, z) = r.estimate.profile();
            let sd = vec![r.estimate.error_rms; x.len()];
            frw_io::csv::write_table(&path, &["x", "z", "z_sd"], &[&x, &z, &sd])?;
            Ok(path)
        })
        .collect()
}

/// Writes the best test of `nt`: as a scenario under the leading hypothesis (a ready
/// twin: `frw run` it, or drive it) and as a measurement plan, each atomically.
fn write_next_test(
    nt: &NextTest,
    scenario: &std::path::Path,
    plan: &std::path::Path,
) -> Result<()> {
    let best = &nt.ranking[0];
    let rehearsed = match &best.rehearsal {
        Some(r) if r.settled => "; its rehearsal settled it",
        Some(_) => "; no test rehearsed settled it",
        None => "",
    };
    let head = format!(
        "# frw diagnose --plan: the test that best tells {} apart (separation {:.3}; next best {:.3}{rehearsed})\n",
        nt.hypotheses.join(" from "),
        best.separation,
        nt.ranking.get(1).map_or(0.0, |r| r.separation)
    );
    let text = head.clone()
        + "# the scenario under the leading hypothesis, at the test's road and speed\n"
        + &to_toml(&nt.scenario);
    frw_io::atomic::write_atomic(scenario, |w| w.write_all(text.as_bytes()))?;
    let mut m = toml::map::Map::new();
    m.insert(
        "road_class".into(),
        toml::Value::String(format!("{:?}", best.class)),
    );
    m.insert("speed".into(), toml::Value::Float(best.speed));
    m.insert("duration".into(), toml::Value::Float(nt.duration));
    if let Some(h) = best.obstacle {
        m.insert("half_round_height".into(), toml::Value::Float(h));
        m.insert("half_round_at".into(), toml::Value::Float(20.0));
    }
    m.insert(
        "channels".into(),
        toml::Value::Array(
            nt.channels
                .iter()
                .cloned()
                .map(toml::Value::String)
                .collect(),
        ),
    );
    let mut t = toml::map::Map::new();
    t.insert("test".into(), toml::Value::Table(m));
    let body = toml::to_string(&toml::Value::Table(t)).map_err(|e| Error::Input(e.to_string()))?;
    let text = head
        + "# road_class: ISO 8608 class of the course; speed: m/s, held constant; duration: s of logging after 3 s settled;\n# channels: to log (dictionary names, docs/model.md); half_round_*: an obstacle of that height (m) laid that far (m) into the run\n"
        + &body;
    frw_io::atomic::write_atomic(plan, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

/// What `frw diagnose` reports: the diagnosis, and where its outputs went.
#[derive(Debug, Clone, Serialize)]
pub struct DiagnoseReport<'a> {
    /// The diagnosis.
    #[serde(flatten)]
    pub diagnosis: &'a Diagnosis,
    /// The corrected scenario's TOML file.
    pub corrected_path: PathBuf,
    /// The MCAP log of the held-out run, if written.
    pub log: Option<PathBuf>,
    /// The Foxglove layout beside it.
    pub layout: Option<PathBuf>,
    /// The report's index page, if written.
    pub report: Option<PathBuf>,
    /// Wall time (s).
    pub seconds: f64,
    /// For a measurement description: how each run was aligned and cut.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measurement: Option<&'a [RunPrep]>,
    /// With a plan: the next test, and where it was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_test: Option<NextTestReport<'a>>,
    /// Each estimated road written as a course profile (x, z, z_sd in m), in the order of
    /// `roads`.
    pub road_files: Vec<PathBuf>,
}

/// The next test of a diagnosis with a plan, and its files.
#[derive(Debug, Clone, Serialize)]
pub struct NextTestReport<'a> {
    /// The ranking.
    #[serde(flatten)]
    pub next_test: &'a NextTest,
    /// The best test as a scenario.
    pub scenario: PathBuf,
    /// The best test as a measurement plan.
    pub plan: PathBuf,
}

/// The files of one twin case.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TwinFiles {
    /// A logger-style case: its measurement description.
    Logger {
        /// The case's name.
        id: String,
        /// Its measurement description.
        measurement: PathBuf,
    },
    /// An ideal-layout case: the fit and held-out runs, and the answer.
    Ideal {
        /// The case's name.
        id: String,
        /// The fit run.
        fit: PathBuf,
        /// The held-out run.
        holdout: PathBuf,
        /// The hidden truth, kept apart.
        answer: PathBuf,
    },
}

/// What `frw twin` reports.
#[derive(Debug, Clone, Serialize)]
pub struct TwinReport {
    /// The nominal model.
    pub model: PathBuf,
    /// The output directory.
    pub out: PathBuf,
    /// `logger` for logger-style cases (absent for the ideal layout).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<&'static str>,
    /// The cases written.
    pub cases: Vec<TwinFiles>,
    /// How they were made.
    pub options: TwinOptions,
}

/// What `frw twin` is asked for.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TwinRequest {
    /// The nominal model (scenario TOML).
    pub model: PathBuf,
    /// Output directory (`runs/` and `answers/` are made in it).
    pub out: PathBuf,
    /// Hidden effects by name ([`Hidden::parse`]); empty: [`Hidden::defaults`].
    pub effects: Vec<String>,
    /// Cases per hidden effect.
    pub per_effect: usize,
    /// Seed of the first case.
    pub seed: u64,
    /// Logger-style cases (with their measurement descriptions) instead of the ideal
    /// layout.
    pub logger: bool,
    /// How the runs are made.
    pub options: TwinOptions,
}

impl Default for TwinRequest {
    /// Every hidden effect once, from seed 1, in the ideal layout, into `twin/`.
    fn default() -> Self {
        TwinRequest {
            model: PathBuf::new(),
            out: PathBuf::from("twin"),
            effects: vec![],
            per_effect: 1,
            seed: 1,
            logger: false,
            options: TwinOptions::default(),
        }
    }
}

/// Makes and writes the cases of `req`, in parallel; every option is checked before
/// the first case is made.
pub fn twin(req: TwinRequest) -> Result<TwinReport> {
    let sf = ScenarioFile::load(&req.model)?;
    let nominal = &sf.scenario;
    let hidden: Vec<Hidden> = if req.effects.is_empty() {
        Hidden::defaults(nominal)
    } else {
        req.effects
            .iter()
            .map(|n| Hidden::parse(n))
            .collect::<frw_diagnosis::Result<_>>()?
    };
    req.options.validate()?;
    let jobs: Vec<(String, Hidden, u64)> = hidden
        .iter()
        .flat_map(|h| (0..req.per_effect).map(move |_| *h))
        .enumerate()
        .map(|(i, h)| {
            (
                format!("case_{i:03}"),
                h,
                req.seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
            )
        })
        .collect();
    let opt = &req.options;
    fn making(id: &str, h: Hidden) -> impl FnOnce(frw_diagnosis::Error) -> Error + '_ {
        move |e| frw_diagnosis::Error::input(format!("making {id} ({}): {e}", h.name())).into()
    }
    let cases: Vec<TwinFiles> = jobs
        .par_iter()
        .map(|(id, h, seed)| -> Result<TwinFiles> {
            if req.logger {
                let (answer, case) =
                    make_logger_case(nominal, *h, *seed, opt, id).map_err(making(id, *h))?;
                Ok(TwinFiles::Logger {
                    id: id.clone(),
                    measurement: write_logger_case(&req.out, id, &answer, &case)?,
                })
            } else {
                let (answer, runs) = make_case(nominal, *h, *seed, opt).map_err(making(id, *h))?;
                let [fit, holdout, answer] = write_twin_case(&req.out, id, &answer, &runs)?;
                Ok(TwinFiles::Ideal {
                    id: id.clone(),
                    fit,
                    holdout,
                    answer,
                })
            }
        })
        .collect::<Result<_>>()?;
    Ok(TwinReport {
        model: req.model,
        out: req.out,
        layout: req.logger.then_some("logger"),
        cases,
        options: req.options,
    })
}
