//! Reading scenario and study JSON so that a wrong value is reported at its JSON path.
//!
//! serde's own messages lose the path inside an internally tagged enum (the whole scenario is
//! one: `"scenario": "retaining_wall"`), so a user would read `invalid type: string "many",
//! expected usize` without learning which field. Here the tag is read first and the variant's
//! struct is deserialised directly through `serde_path_to_error`, which names the field
//! (`packing.layers`). Files saved by spreadsheet programs or editors on Windows start with a
//! UTF-8 byte-order mark; it is accepted.

use crate::{ScenarioSpec, SCENARIO_NAMES};
use rodbox_core::InputError;
use serde::de::DeserializeOwned;
use serde_json::Value;

/// The text without a leading UTF-8 byte-order mark.
pub fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// Parses JSON text into a value, reporting a syntax error with its line and column.
pub fn parse_value(text: &str) -> Result<Value, InputError> {
    serde_json::from_str(strip_bom(text))
        .map_err(|e| InputError::Invalid { field: "(file)".into(), message: format!("not valid JSON: {e}") })
}

/// Deserialises `T` from a JSON value, naming the path of a wrong or unknown field; `prefix` is
/// prepended to the path (e.g. `base` for a study's base test).
pub fn from_value_at<T: DeserializeOwned>(v: Value, prefix: &str) -> Result<T, InputError> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let inner = e.path().to_string();
        let field = match (prefix.is_empty(), inner == ".") {
            (true, true) => "(top level)".to_string(),
            (true, false) => inner,
            (false, true) => prefix.to_string(),
            (false, false) => format!("{prefix}.{inner}"),
        };
        InputError::Invalid { field, message: e.into_inner().to_string() }
    })
}

impl ScenarioSpec {
    /// Parses a scenario file's text (BOM accepted), naming the JSON path of any wrong field. It
    /// does not validate ([`Scenario::validate`](crate::Scenario::validate) does). `packing.type = "csv"` paths are the
    /// caller's (the CLI resolves them relative to the file before calling
    /// [`ScenarioSpec::from_value`]).
    pub fn from_json_str(text: &str) -> Result<ScenarioSpec, InputError> {
        ScenarioSpec::from_value(parse_value(text)?)
    }

    /// As [`ScenarioSpec::from_json_str`], from a parsed value.
    pub fn from_value(mut v: Value) -> Result<ScenarioSpec, InputError> {
        let obj = v.as_object_mut().ok_or_else(|| InputError::Invalid {
            field: "(top level)".into(),
            message: "a scenario file is a JSON object with a `scenario` key".into(),
        })?;
        let tag = match obj.remove("scenario") {
            Some(Value::String(s)) => s,
            Some(other) => {
                return Err(InputError::Invalid {
                    field: "scenario".into(),
                    message: format!("expected one of {SCENARIO_NAMES:?}, got {other}"),
                })
            }
            None => {
                return Err(InputError::Invalid {
                    field: "scenario".into(),
                    message: format!("missing; give one of {SCENARIO_NAMES:?}"),
                })
            }
        };
        ScenarioSpec::from_tagged(&tag, v).unwrap_or_else(|| {
            Err(InputError::Invalid {
                field: "scenario".into(),
                message: format!("`{tag}` is not a scenario; give one of {SCENARIO_NAMES:?}"),
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wrong_type_names_its_path() {
        let e = ScenarioSpec::from_json_str(r#"{"scenario": "retaining_wall", "layers": "many"}"#).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("`layers`") && s.contains("many"), "{s}");
        let e = ScenarioSpec::from_json_str(r#"{"scenario": "biaxial", "model": {"gravity": [0, "x"]}}"#).unwrap_err();
        assert!(e.to_string().contains("model.gravity"), "{e}");
    }

    #[test]
    fn unknown_keys_and_tags_are_named() {
        let e = ScenarioSpec::from_json_str(r#"{"scenario": "retaining_wall", "colums": 3}"#).unwrap_err();
        assert!(e.to_string().contains("colums"), "{e}");
        let e = ScenarioSpec::from_json_str(r#"{"scenario": "wall"}"#).unwrap_err();
        assert!(e.to_string().contains("`scenario`") && e.to_string().contains("retaining_wall"), "{e}");
        let e = ScenarioSpec::from_json_str(r#"{"layers": 3}"#).unwrap_err();
        assert!(e.to_string().contains("scenario"), "{e}");
        let e = ScenarioSpec::from_json_str("[1, 2]").unwrap_err();
        assert!(e.to_string().contains("JSON object"), "{e}");
    }

    #[test]
    fn a_byte_order_mark_is_accepted() {
        let plain = ScenarioSpec::from_json_str(r#"{"scenario": "retaining_wall", "columns": 12}"#).unwrap();
        let bom = ScenarioSpec::from_json_str("\u{feff}{\"scenario\": \"retaining_wall\", \"columns\": 12}").unwrap();
        assert_eq!(plain, bom);
    }

    #[test]
    fn syntax_errors_give_line_and_column() {
        let e = ScenarioSpec::from_json_str("{\n \"scenario\": \"biaxial\",\n}").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }
}
