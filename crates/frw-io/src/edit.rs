//! Scenario edits: the shortcut names of scenario keys, and a scenario with some values
//! changed, validated like a file. A sweep makes each grid point this way, and Python's
//! `Scenario.with_` makes its copies this way.

use crate::error::{Error, Result};
use crate::scenario_file::ScenarioFile;

/// Shortcut names → dotted scenario keys, for sweep axes and Python keywords. `class`
/// and `road_class` both name `road.class` (`class` is a keyword in Python).
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("name", "name"),
    ("mode", "mode"),
    ("hull_mass", "vehicle.hull_mass"),
    ("pitch_inertia", "vehicle.pitch_inertia"),
    ("wheel_mass", "vehicle.wheel_mass"),
    ("suspension_stiffness", "vehicle.suspension_stiffness"),
    ("suspension_damping", "vehicle.suspension_damping"),
    ("wheel_damping", "vehicle.wheel_damping"),
    ("stations", "vehicle.stations"),
    ("gravity", "vehicle.gravity"),
    ("law", "wheel.law"),
    ("k", "wheel.k"),
    ("k1", "wheel.k1"),
    ("k2", "wheel.k2"),
    ("contact", "wheel.contact"),
    ("class", "road.class"),
    ("road_class", "road.class"),
    ("method", "road.method"),
    ("seed", "road.seed"),
    ("dx", "road.dx"),
    ("cutoff", "road.cutoff"),
    ("lead_in", "road.lead_in"),
    ("profile", "road.profile"),
    ("speed", "run.speed"),
    ("duration", "run.duration"),
    ("dt", "run.dt"),
    ("output_rate", "run.output_rate"),
    ("seat_x", "comfort.seat_x"),
];

/// Resolves `name` (a shortcut, or a dotted key such as `road.class`) to a dotted key of
/// the scenario `base`. A dotted key the scenario does not write (an optional value) is
/// left to validation; `what` names the key in messages ("axis", "scenario key").
pub fn resolve_key(
    name: &str,
    base: &toml::Table,
    what: &str,
) -> std::result::Result<String, String> {
    let key = SHORTCUTS
        .iter()
        .find(|(s, _)| *s == name)
        .map_or(name, |(_, k)| *k)
        .to_string();
    let mut node = base;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        match node.get(*part) {
            Some(toml::Value::Table(t)) if !last => node = t,
            Some(toml::Value::Table(_)) => {
                return Err(format!("{what} `{name}` names a section, not a value"));
            }
            Some(_) if last => return Ok(key),
            None if parts.len() > 1 || key == "name" => return Ok(key),
            _ => break,
        }
    }
    let all = all_keys(base);
    let near = frw_core::channels::nearest(
        &key,
        all.iter()
            .map(String::as_str)
            .chain(SHORTCUTS.iter().map(|s| s.0)),
    );
    Err(format!(
        "unknown {what} `{name}`{}",
        near.map(|n| format!(" (did you mean `{n}`?)"))
            .unwrap_or_default()
    ))
}

fn all_keys(t: &toml::Table) -> Vec<String> {
    let mut out = vec![];
    for (k, v) in t {
        match v {
            toml::Value::Table(sub) => {
                out.extend(all_keys(sub).into_iter().map(|s| format!("{k}.{s}")))
            }
            _ => out.push(k.clone()),
        }
    }
    out
}

/// Sets a dotted key in a TOML table, making the sections it needs.
fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> std::result::Result<(), String> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let leaf = parts.pop().unwrap_or(key);
    let mut node = table;
    for p in parts {
        node = node
            .entry(p)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{key}`: `{p}` is a value, not a section"))?;
    }
    node.insert(leaf.to_string(), value);
    Ok(())
}

impl ScenarioFile {
    /// The scenario as a TOML table, as written (keys it leaves out absent).
    pub fn table(&self) -> Result<toml::Table> {
        toml::from_str(&self.text)
            .map_err(|e| crate::located::toml_error(&self.text, &self.path, &e))
    }

    /// The scenario as a TOML table with every key explicit: what [`resolve_key`] reads.
    pub fn keys(&self) -> Result<toml::Table> {
        let text = crate::scenario_file::to_toml(&self.scenario);
        toml::from_str(&text).map_err(|e| crate::located::toml_error(&text, &self.path, &e))
    }

    /// A copy with the values at the dotted `keys` changed, validated like a file (and
    /// `road.profile` resolved against the same directory). Setting `wheel.law` drops the
    /// other law's coefficients unless they are set too.
    pub fn with_values(&self, values: &[(String, toml::Value)]) -> Result<ScenarioFile> {
        let mut table = self.table()?;
        for (k, v) in values {
            set(&mut table, k, v.clone()).map_err(Error::Input)?;
            if k == "wheel.law"
                && let Some(w) = table.get_mut("wheel").and_then(toml::Value::as_table_mut)
            {
                for c in ["k", "k1", "k2"] {
                    if !values.iter().any(|(kk, _)| kk == &format!("wheel.{c}")) {
                        w.remove(c);
                    }
                }
            }
        }
        let text = toml::to_string(&table)
            .map_err(|e| Error::Input(format!("{}: {e}", self.path.display())))?;
        ScenarioFile::parse(&text, &self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> ScenarioFile {
        ScenarioFile::parse(
            "[wheel]\nlaw = \"linear\"\nk = 2.0e6\n",
            std::path::Path::new("<t>"),
        )
        .unwrap()
    }

    #[test]
    fn shortcuts_and_dotted_keys_resolve_and_typos_get_a_suggestion() {
        let t = base().keys().unwrap();
        assert_eq!(resolve_key("speed", &t, "axis").unwrap(), "run.speed");
        assert_eq!(resolve_key("road_class", &t, "axis").unwrap(), "road.class");
        assert_eq!(resolve_key("wheel.k", &t, "axis").unwrap(), "wheel.k");
        // written nowhere in the file, but dotted: validation judges it
        assert_eq!(resolve_key("road.seed", &t, "axis").unwrap(), "road.seed");
        let e = resolve_key("sped", &t, "axis").unwrap_err();
        assert!(
            e.contains("unknown axis `sped`") && e.contains("did you mean `speed`"),
            "{e}"
        );
        let e = resolve_key("wheel", &t, "scenario key").unwrap_err();
        assert!(e.contains("names a section"), "{e}");
    }

    #[test]
    fn switching_the_law_drops_the_other_laws_coefficients() {
        let b = base();
        let q = b
            .with_values(&[("wheel.law".into(), toml::Value::String("quadratic".into()))])
            .unwrap();
        assert_eq!(q.scenario.wheel.k, None);
        let e = b
            .with_values(&[("run.speed".into(), toml::Value::Float(-1.0))])
            .unwrap_err()
            .to_string();
        assert!(e.contains("run.speed"), "{e}");
        let unknown = b
            .with_values(&[("vehicle.hull_mas".into(), toml::Value::Float(1.0))])
            .unwrap_err()
            .to_string();
        assert!(unknown.contains("hull_mass"), "{unknown}");
    }
}
