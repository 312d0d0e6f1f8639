//! Measurement descriptions: a TOML file that says what a ride test's files hold
//! (`frw_diagnosis::measurement`), read with errors that name the file, line and key, and the
//! files it names read into the runs the diagnosis takes.
//!
//! ```toml
//! scenario = "m113.toml"            # the nominal model
//! [course]
//! profile = "course.csv"            # z(x) from the profilometer (x, z in m)
//! [speed]
//! source = "speed"                  # constant | speed | distance | gnss
//! column = "VEH_SPEED"
//! unit = "km/h"
//! [[sensors]]
//! name = "seat_z"
//! column = "ACC_SEAT_Z"             # CSV column, or "/topic.field" in an MCAP
//! kind = "seat"                     # vertical_acc | seat | longitudinal_acc | pitch_rate | ...
//! x = 0.5
//! unit = "g"
//! gravity = true
//! [[runs]]
//! name = "r1"
//! file = "run1.csv"
//! role = "fit"                      # fit | holdout
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;

use frw_core::channels::Columns;
use frw_core::road::Profile;
use frw_core::scenario::Scenario;
use frw_diagnosis::diagnose::Options;
use frw_diagnosis::measurement::{
    MeasurementDiagnosis, MeasurementSpec, RawRun, Series, course_profile, diagnose_measurement,
};

use crate::error::{Error, Result};
use crate::located::{locate_entry, toml_error};

/// Measurement descriptions larger than this are refused (they are hand-written text).
pub const MAX_DESCRIPTION_BYTES: u64 = 1 << 20;

/// A measurement description with the text and path it came from.
#[derive(Debug, Clone)]
pub struct MeasurementFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// The TOML text.
    pub text: String,
    /// The parsed description.
    pub spec: MeasurementSpec,
}

impl MeasurementFile {
    /// Reads and parses a description (unknown keys refused, with the nearest valid one).
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::atomic::read_text_limited(path, MAX_DESCRIPTION_BYTES, "description")?;
        Self::parse(&text, path)
    }

    /// Parses TOML text; `path` is used in messages and to resolve the files.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let spec: MeasurementSpec = toml::from_str(text).map_err(|e| toml_error(text, path, &e))?;
        let me = MeasurementFile {
            path: path.to_path_buf(),
            text: text.to_string(),
            spec,
        };
        me.spec.validate(0.5).map_err(|e| me.located(e))?;
        Ok(me)
    }

    /// A description built in code, its file names relative to directory `base`.
    pub fn from_spec(spec: MeasurementSpec, base: &Path) -> Result<Self> {
        let me = MeasurementFile {
            path: base.join("<measurement>"),
            text: toml::to_string(&spec).unwrap_or_default(),
            spec,
        };
        me.spec.validate(0.5).map_err(|e| me.located(e))?;
        Ok(me)
    }

    /// A file named in the description, resolved against its directory.
    pub fn resolve(&self, rel: &str) -> PathBuf {
        self.path.parent().unwrap_or(Path::new(".")).join(rel)
    }

    /// The scenario the description names, if any.
    pub fn scenario_path(&self) -> Option<PathBuf> {
        self.spec.scenario.as_deref().map(|s| self.resolve(s))
    }

    /// A diagnosis error with the key's line in this file.
    fn located(&self, e: frw_diagnosis::Error) -> Error {
        if let frw_diagnosis::Error::Model(frw_core::Error::InvalidParameter {
            key,
            value,
            reason,
            hint,
        }) = &e
        {
            let (line, column) = locate_entry(&self.text, key);
            return Error::Scenario {
                path: self.path.clone(),
                line,
                column,
                message: format!("invalid value for `{key}`: {value} ({reason})"),
                hint: Some(hint.clone()),
            };
        }
        Error::Diagnosis(e)
    }

    /// Reads the course profile and every run's file.
    pub fn data(&self) -> Result<(Arc<Profile>, Vec<RawRun>)> {
        let spec = &self.spec;
        let cpath = self.resolve(&spec.course.profile);
        let missing = |what: &str, key: &str, p: &Path| {
            let (line, column) = locate_entry(&self.text, key);
            Error::Scenario {
                path: self.path.clone(),
                line,
                column,
                message: format!("{what} {} does not exist", p.display()),
                hint: Some("paths are relative to the description's directory".into()),
            }
        };
        if !cpath.exists() {
            return Err(missing("the course profile", "course.profile", &cpath));
        }
        let table = crate::csv::read_table(&cpath)?;
        let col = |n: &str| {
            table.get(n).ok_or_else(|| {
                Error::csv(
                    &cpath,
                    1,
                    format!(
                        "the course needs a column `{n}`; found {}",
                        table.names.join(", ")
                    ),
                )
            })
        };
        let course = course_profile(
            &spec.course,
            col(&spec.course.x_column)?,
            col(&spec.course.z_column)?,
        )
        .map_err(|e| Error::csv(&cpath, 0, e.to_string()))?;
        let columns = self.columns()?;
        let mut raw = Vec::with_capacity(spec.runs.len());
        for (i, r) in spec.runs.iter().enumerate() {
            let p = self.resolve(&r.file);
            if !p.exists() {
                return Err(missing("the run file", &format!("runs[{i}].file"), &p));
            }
            raw.push(RawRun {
                file: p.display().to_string(),
                series: self.read_run(&p, &columns)?,
            });
        }
        Ok((Arc::new(course), raw))
    }

    /// Diagnoses `nominal` on the described runs (`frw_diagnosis::measurement::diagnose_measurement`).
    pub fn diagnose(&self, nominal: &Scenario, opt: &Options) -> Result<MeasurementDiagnosis> {
        self.spec
            .validate(nominal.comfort.seat_x)
            .map_err(|e| self.located(e))?;
        let (course, raw) = self.data()?;
        diagnose_measurement(&self.spec, nominal, course, &raw, opt).map_err(|e| self.located(e))
    }

    /// The columns a run file must hold: every sensor's, then the speed source's.
    fn columns(&self) -> Result<Vec<String>> {
        let speed = self.spec.speed_columns().map_err(|e| self.located(e))?;
        Ok(self
            .spec
            .sensors
            .iter()
            .map(|s| s.column.clone().expect("validated"))
            .chain(speed.into_iter().map(|c| c.0))
            .collect())
    }

    /// One file's series for `columns` (CSV with the time column, or MCAP fields).
    fn read_run(&self, p: &Path, columns: &[String]) -> Result<Vec<Series>> {
        if crate::mcap_log::is_mcap(p) {
            return crate::mcap_fields::read_fields(p, columns);
        }
        self.series_of(&crate::csv::read_logger_table(p)?, p, columns)
    }

    /// A logger CSV from any reader (`path` names it in errors: the fuzz target's
    /// entry), as one run's series for the description: its sensors', then its speed
    /// source's (empty cells read as missing).
    pub fn parse_run(&self, reader: impl std::io::BufRead, path: &Path) -> Result<RawRun> {
        let table = crate::csv::parse_logger_table(reader, path)?;
        Ok(RawRun {
            file: path.display().to_string(),
            series: self.series_of(&table, path, &self.columns()?)?,
        })
    }

    /// `columns` of logger table `t` (read from `p`) with the time column, scaled to s.
    fn series_of(&self, t: &Columns, p: &Path, columns: &[String]) -> Result<Vec<Series>> {
        let scale = self.spec.time.scale().map_err(|e| self.located(e))?;
        let get = |n: &str| {
            t.get(n).ok_or_else(|| {
                let near = frw_core::channels::nearest(n, t.names.iter().map(String::as_str))
                    .map_or(String::new(), |s| format!(" (did you mean `{s}`?)"));
                Error::csv(
                    p,
                    1,
                    format!("no column `{n}`{near}; the file has {}", t.names.join(", ")),
                )
            })
        };
        let time: Vec<f64> = get(&self.spec.time.column)?
            .iter()
            .map(|v| v * scale)
            .collect();
        if let Some(k) = time.iter().position(|v| !v.is_finite()) {
            return Err(Error::csv(
                p,
                k + 2,
                format!("the time column `{}` is empty", self.spec.time.column),
            ));
        }
        columns
            .iter()
            .map(|c| {
                Ok(Series {
                    t: time.clone(),
                    v: get(c)?.to_vec(),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[course]
profile = "course.csv"
[speed]
source = "speed"
column = "V"
unit = "km/h"
[[sensors]]
name = "seat"
column = "A"
kind = "seat"
unit = "g"
gravity = true
[[sensors]]
name = "pot"
column = "P"
kind = "deflection"
station = 2
unit = "mm"
[[runs]]
name = "r1"
file = "r1.csv"
role = "fit"
"#;

    fn err(text: &str) -> String {
        MeasurementFile::parse(text, Path::new("m.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn the_bundled_example_parses() {
        let p =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/measurement_example.toml");
        let m = MeasurementFile::load(&p).unwrap();
        assert_eq!(m.spec.sensors.len(), 4);
        assert_eq!(m.spec.road, None);
        // its commented `road` key, given, says what the option says
        let text = std::fs::read_to_string(&p).unwrap();
        let on = text.replace("# road = \"estimate\"", "road = \"estimate\"");
        assert_ne!(on, text);
        let m = MeasurementFile::parse(&on, &p).unwrap();
        assert_eq!(
            m.spec.road,
            Some(frw_diagnosis::diagnose::RoadSource::Estimate)
        );
        let e = MeasurementFile::parse(&on.replace("road = \"estimate\"", "road = \"guess\""), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("road") && e.contains("estimate"), "{e}");
        assert!(
            m.scenario_path()
                .unwrap()
                .ends_with("diagnose_nominal.toml")
        );
    }

    #[test]
    fn a_logger_file_is_read_and_gridded_or_refused_with_its_span() {
        let m = MeasurementFile::parse(GOOD, Path::new("d/m.toml")).unwrap();
        let sensors = m.spec.validate(0.5).unwrap();
        let speed = m.spec.speed_columns().unwrap();
        let rows: String = (0..200)
            .map(|k| {
                // the deflection's cells are empty from 1.0 to 1.2 s
                let p = if (100..120).contains(&k) {
                    String::new()
                } else {
                    "2.0".into()
                };
                format!("{},1.0,{p},36\n", k as f64 / 100.0)
            })
            .collect();
        let csv = format!("t,A,P,V\n{rows}");
        let raw = m.parse_run(csv.as_bytes(), Path::new("r1.csv")).unwrap();
        let g = frw_diagnosis::measurement::on_grid(&m.spec, &sensors, &speed, &raw, "r1").unwrap();
        assert_eq!((g.len, g.channels.len()), (200, 2));
        assert!((g.fs - 100.0).abs() < 1e-6 && (g.speed[50] - 10.0).abs() < 1e-9);
        assert_eq!(g.dropouts.len(), 1);
        assert!(!g.ok[110] && g.ok[90] && g.ok[130]);
        // one stray time stamp: a grid of 1e11 samples is refused, not allocated
        let stray = format!("{csv}1e9,1.0,2.0,36\n");
        let raw = m.parse_run(stray.as_bytes(), Path::new("r1.csv")).unwrap();
        let e =
            frw_diagnosis::measurement::on_grid(&m.spec, &sensors, &speed, &raw, "r1").unwrap_err();
        assert!(e.to_string().contains("over 50000000 samples"), "{e}");
    }

    #[test]
    fn a_good_description_parses() {
        let m = MeasurementFile::parse(GOOD, Path::new("d/m.toml")).unwrap();
        assert_eq!(m.spec.sensors.len(), 2);
        assert_eq!(m.resolve("r1.csv"), Path::new("d/r1.csv"));
        assert_eq!(
            m.spec.course.between,
            frw_diagnosis::measurement::Between::Linear
        );
        let bl = GOOD.replace(
            "profile = \"course.csv\"",
            "profile = \"course.csv\"\nbetween = \"band-limited\"",
        );
        let m = MeasurementFile::parse(&bl, Path::new("d/m.toml")).unwrap();
        assert_eq!(
            m.spec.course.between,
            frw_diagnosis::measurement::Between::BandLimited
        );
    }

    #[test]
    fn bad_descriptions_name_the_line_and_key() {
        let e = err(&GOOD.replace("unit = \"mm\"", "unit = \"g\""));
        assert!(
            e.contains("m.toml:19") && e.contains("sensors[1].unit"),
            "{e}"
        );
        assert!(e.contains("mm"), "{e}");
        let e = err(&GOOD.replace("station = 2", "statoin = 2"));
        assert!(
            e.contains("m.toml:18") && e.contains("did you mean `station`"),
            "{e}"
        );
        let e = err(&GOOD.replace(
            "role = \"fit\"",
            "role = \"fit\"\nwindows = [[0.0, 10.0], [5.0, 20.0]]",
        ));
        assert!(
            e.contains("runs[0].windows[1]") && e.contains("overlaps windows[0]"),
            "{e}"
        );
        let e = err(&GOOD.replace("column = \"V\"\n", ""));
        assert!(e.contains("speed.column"), "{e}");
        let e = err(&GOOD.replace(
            "profile = \"course.csv\"",
            "profile = \"course.csv\"\nbetween = \"cubic\"",
        ));
        assert!(e.contains("m.toml:4") && e.contains("band-limited"), "{e}");
        // the course's own noise and footprint: physical values only, with the key
        let course = |extra: &str| {
            err(&GOOD.replace(
                "profile = \"course.csv\"",
                &format!("profile = \"course.csv\"\n{extra}"),
            ))
        };
        let e = course("noise = -0.3");
        assert!(e.contains("m.toml:4") && e.contains("course.noise"), "{e}");
        let e = course("footprint = 0.0");
        assert!(
            e.contains("m.toml:4") && e.contains("course.footprint"),
            "{e}"
        );
        let e = course("footprint = \"wide\"");
        assert!(e.contains("m.toml:4") && e.contains("footprint"), "{e}");
    }

    #[test]
    fn a_course_s_noise_and_footprint_are_read() {
        let text = GOOD.replace(
            "profile = \"course.csv\"",
            "profile = \"course.csv\"\nz_unit = \"mm\"\nnoise = 0.3\nfootprint = 0.1",
        );
        let m = MeasurementFile::parse(&text, Path::new("m.toml")).unwrap();
        assert_eq!(m.spec.course.noise, Some(0.3));
        assert_eq!(m.spec.course.footprint, Some(0.1));
    }
}
