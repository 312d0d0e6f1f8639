//! Where in a TOML file a key or a parse error stands: line and column, found in the
//! file's text, and the located error that names them with a hint (the nearest valid
//! key for an unknown one). Scenario files, measurement descriptions and scenario edits
//! all report through it.

use std::path::Path;

use frw_core::channels::levenshtein;

use crate::error::Error;

/// 1-based (line, column) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Finds the line of a dotted key such as `vehicle.hull_mass` or `vehicle.wheel_mass[2]`
/// (table headers tracked line by line); (0, 0) if the key is not written in the file.
pub(crate) fn locate(text: &str, dotted: &str) -> (usize, usize) {
    let dotted = dotted.split('[').next().unwrap_or(dotted);
    let (section, key) = match dotted.rsplit_once('.') {
        Some((s, k)) => (s, k),
        None => ("", dotted),
    };
    let mut current = String::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if let Some(h) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
            current = h.trim().to_string();
            continue;
        }
        let Some((k, _)) = line.split_once('=') else {
            continue;
        };
        let k = k.trim().trim_matches('"');
        let full = if current.is_empty() {
            k.to_string()
        } else {
            format!("{current}.{k}")
        };
        if full == format!("{section}.{key}")
            || (section.is_empty() && current.is_empty() && k == key)
            || full == dotted
        {
            let col = raw.find(k).map_or(1, |c| c + 1);
            return (i + 1, col);
        }
    }
    (0, 0)
}

/// The located error of a TOML parse failure `e` of `text` read from `path`.
pub(crate) fn toml_error(text: &str, path: &Path, e: &toml::de::Error) -> Error {
    let (line, column) = e.span().map_or((0, 0), |s| line_col(text, s.start));
    let source_line = text
        .lines()
        .nth(line.saturating_sub(1))
        .map(str::trim)
        .filter(|l| line > 0 && !l.is_empty());
    let message = match source_line {
        Some(l) => format!("{} (in `{l}`)", e.message().trim()),
        None => e.message().trim().to_string(),
    };
    let hint = unknown_field_hint(&message).or_else(|| {
        if message.contains("invalid type") {
            Some("check the value's type: numbers without quotes, names in quotes, per-station values as a number or [5 numbers]".into())
        } else {
            None
        }
    });
    Error::Scenario {
        path: path.to_path_buf(),
        line,
        column,
        message,
        hint,
    }
}

/// For serde's "unknown field `x`, expected one of `a`, `b`" message: the nearest valid key.
fn unknown_field_hint(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    let (bad, tail) = rest.split_once('`')?;
    let candidates: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
    let best = candidates.iter().min_by_key(|c| levenshtein(bad, c))?;
    Some(format!(
        "did you mean `{best}`? valid keys here: {}",
        candidates.join(", ")
    ))
}

/// (line, column) of a key such as `sensors[2].unit` or `runs[0].windows[1]` (the k-th
/// `[[array]]` table, then the key in it), or any dotted key as [`locate`] finds it.
pub(crate) fn locate_entry(text: &str, key: &str) -> (usize, usize) {
    let Some((array, rest)) = key.split_once('[') else {
        return locate(text, key);
    };
    let Some((idx, field)) = rest.split_once("].") else {
        return locate(text, array);
    };
    let Ok(idx) = idx.parse::<usize>() else {
        return (0, 0);
    };
    let field = field.split('[').next().unwrap_or(field);
    let header = format!("[[{array}]]");
    let mut seen = 0usize;
    let mut inside = false;
    let mut table_line = (0, 0);
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            if line.starts_with(&header) {
                inside = seen == idx;
                if inside {
                    table_line = (i + 1, 1);
                }
                seen += 1;
            } else {
                inside = false;
            }
            continue;
        }
        if inside
            && let Some((k, _)) = line.split_once('=')
            && k.trim().trim_matches('"') == field
        {
            return (i + 1, raw.find(field).map_or(1, |c| c + 1));
        }
    }
    table_line
}
