//! Reading a configuration: the file's text, TOML parsing, `key=value` overrides and the
//! typed sections.

use super::{ConfigError, ConfigProblem, OverrideError};
use std::path::Path;

/// Applies `section.key=value` overrides to a parsed table. `value` is read as a TOML value
/// (`0.5`, `[1, 2]`, `"text"`, `true`); a bare word that is not valid TOML is taken as a string.
/// Array-of-table entries are addressed by index: `force.0.amplitude=2`.
pub fn apply_overrides(
    table: &mut toml::Table,
    overrides: &[String],
    file: &str,
) -> Result<(), ConfigError> {
    for ov in overrides {
        let err = |key: &str, e: OverrideError| ConfigError {
            file: file.to_string(),
            key: key.to_string(),
            problem: Box::new(ConfigProblem::Override(e)),
        };
        let Some((path, raw)) = ov.split_once('=') else {
            return Err(err(ov, OverrideError::NoEquals));
        };
        let path = path.trim();
        let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
            Ok(mut t) => t.remove("v").expect("the key was just written"),
            // A value that opens an array, a table or a quoted string was meant as TOML: say
            // why it does not parse rather than take it as a bare word (a matrix key would then
            // read it as a file path).
            Err(source) if raw.trim_start().starts_with(['[', '{', '"', '\'']) => {
                return Err(err(
                    path.trim(),
                    OverrideError::InvalidValue {
                        value: raw.trim().to_string(),
                        source,
                    },
                ));
            }
            Err(_) => toml::Value::String(raw.trim().to_string()),
        };
        let parts: Vec<&str> = path.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err(path, OverrideError::EmptySegment));
        }
        set_in_table(table, &parts, value).map_err(|m| err(path, m))?;
    }
    Ok(())
}

fn set_in_table(t: &mut toml::Table, parts: &[&str], v: toml::Value) -> Result<(), OverrideError> {
    let (first, rest) = parts.split_first().expect("paths are non-empty");
    if rest.is_empty() {
        t.insert(first.to_string(), v);
        return Ok(());
    }
    let entry = t
        .entry(first.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    set_in_value(entry, rest, v, first)
}

fn set_in_value(
    cur: &mut toml::Value,
    parts: &[&str],
    v: toml::Value,
    parent: &str,
) -> Result<(), OverrideError> {
    match cur {
        toml::Value::Table(t) => set_in_table(t, parts, v),
        toml::Value::Array(a) => {
            let idx: usize = parts[0].parse().map_err(|_| OverrideError::NotAnIndex {
                segment: parts[0].to_string(),
                parent: parent.to_string(),
            })?;
            let len = a.len();
            let slot = a
                .get_mut(idx)
                .ok_or_else(|| OverrideError::IndexOutOfRange {
                    index: idx,
                    parent: parent.to_string(),
                    len,
                })?;
            if parts.len() == 1 {
                *slot = v;
                Ok(())
            } else {
                set_in_value(slot, &parts[1..], v, parts[0])
            }
        }
        _ => Err(OverrideError::NotATable {
            parent: parent.to_string(),
        }),
    }
}

/// Reads a TOML file into a table and applies the overrides.
pub fn load_table(path: &Path, overrides: &[String]) -> Result<(toml::Table, String), ConfigError> {
    let file = path.display().to_string();
    let text =
        crate::limits::read_bounded(path, crate::limits::max_input_bytes()).map_err(|source| {
            ConfigError {
                file: file.clone(),
                key: String::new(),
                problem: Box::new(ConfigProblem::Read { source }),
            }
        })?;
    parse_table(&text, &file, overrides)
}

/// Parses TOML text into a table and applies the overrides.
pub fn parse_table(
    text: &str,
    file: &str,
    overrides: &[String],
) -> Result<(toml::Table, String), ConfigError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|source| ConfigError {
        file: file.to_string(),
        key: String::new(),
        problem: Box::new(ConfigProblem::Parse { source }),
    })?;
    apply_overrides(&mut table, overrides, file)?;
    Ok((table, text.to_string()))
}

/// Deserialises a typed section set from a table; on error the message keeps the key that
/// serde names. When there are no overrides the original text is used, so the message also
/// points at the line.
pub fn typed<T: serde::de::DeserializeOwned>(
    table: &toml::Table,
    text: &str,
    file: &str,
    overridden: bool,
) -> Result<T, ConfigError> {
    let res = if overridden {
        toml::Value::Table(table.clone()).try_into::<T>()
    } else {
        toml::from_str::<T>(text)
    };
    res.map_err(|source| ConfigError {
        file: file.to_string(),
        key: String::new(),
        problem: Box::new(ConfigProblem::Layout { source }),
    })
}
