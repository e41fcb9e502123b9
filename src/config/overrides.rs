//! The scene's key schema and `--set key=value` overrides: unknown keys are refused
//! with the keys allowed, values are parsed as TOML where they can be.

use super::{Scene, SceneError};

/// The key structure of a scene: the default scene as a TOML table, with `[wall]`, the
/// flow and solver keys left out at their defaults, and the per-vesicle override tables given the
/// keys of `[vesicle]`.
pub(super) fn schema() -> toml::Table {
    let mut t = toml::Table::try_from(Scene::default()).expect("default scene serialises");
    // keys the default scene leaves out of its serialisation: the flow profile, the
    // channel width and the quadrature window (at their defaults) and the wall (none)
    if let Some(toml::Value::Table(flow)) = t.get_mut("flow") {
        flow.insert("profile".into(), "shear".into());
        flow.insert("channel_width".into(), 0.0.into());
    }
    if let Some(toml::Value::Table(solver)) = t.get_mut("solver") {
        solver.insert("quadrature_window".into(), 0.0.into());
    }
    let wall = toml::Table::try_from(super::WallParams::default()).expect("[wall] serialises");
    t.insert("wall".into(), wall.into());
    let vesicle = t["vesicle"].clone();
    t.insert("vesicle1".into(), vesicle.clone());
    t.insert("vesicle2".into(), vesicle);
    t
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Rejects keys of `table` that `schema` does not have (recursively).
pub(super) fn check_keys(
    table: &toml::Table,
    schema: &toml::Table,
    prefix: &str,
    origin: &str,
) -> Result<(), SceneError> {
    for (key, value) in table {
        let path = join(prefix, key);
        match schema.get(key) {
            None => {
                return Err(SceneError::UnknownKey {
                    key: path,
                    allowed: schema.keys().cloned().collect(),
                    origin: origin.to_string(),
                })
            }
            Some(toml::Value::Table(sub_schema)) => {
                if let toml::Value::Table(sub) = value {
                    check_keys(sub, sub_schema, &path, origin)?;
                }
                // A non-table here is a type error, reported by deserialisation.
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// Parses the value of a `--set`: a single TOML value if it is one, else a bare string.
fn parse_override_value(raw: &str) -> toml::Value {
    if let Ok(mut t) = format!("v = {raw}").parse::<toml::Table>() {
        if t.len() == 1 {
            if let Some(v) = t.remove("v") {
                return v;
            }
        }
    }
    toml::Value::String(raw.to_string())
}

/// Applies one `key=value` override to the document.
pub(super) fn apply_override(
    table: &mut toml::Table,
    schema: &toml::Table,
    text: &str,
) -> Result<(), SceneError> {
    let bad = |reason: String| SceneError::BadOverride {
        text: text.to_string(),
        reason,
    };
    let (key, raw) = text
        .split_once('=')
        .ok_or_else(|| bad("expected `key=value`, e.g. `flow.capillary=10`".into()))?;
    let (key, raw) = (key.trim(), raw.trim());
    if raw.is_empty() {
        return Err(bad("empty value".into()));
    }
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(format!("malformed key `{key}`")));
    }
    let origin = format!("--set `{text}`");

    // Walk the schema to find the leaf and its expected type.
    let mut sch = schema;
    let mut path = String::new();
    for (i, part) in parts.iter().enumerate() {
        path = join(&path, part);
        let last = i + 1 == parts.len();
        match sch.get(*part) {
            None => {
                return Err(SceneError::UnknownKey {
                    key: path,
                    allowed: sch.keys().cloned().collect(),
                    origin,
                })
            }
            Some(toml::Value::Table(sub)) if last => {
                let keys: Vec<String> = sub.keys().map(|k| format!("{path}.{k}")).collect();
                return Err(bad(format!(
                    "`{path}` is a table; set one of its keys: {}",
                    keys.join(", ")
                )));
            }
            Some(toml::Value::Table(sub)) => sch = sub,
            Some(_) if !last => {
                return Err(bad(format!("`{path}` is a value, not a table")));
            }
            Some(_) => {}
        }
    }
    let leaf = parts[parts.len() - 1];
    let expected = &sch[leaf];

    let mut value = parse_override_value(raw);
    let numeric = matches!(expected, toml::Value::Float(_) | toml::Value::Integer(_));
    if numeric && value.is_str() {
        return Err(bad(match raw.parse::<f64>() {
            Ok(x) if !x.is_finite() => format!(
                "`{key}` takes a finite number; {raw} lies beyond the largest one (about 1.8e308)"
            ),
            _ => format!("`{key}` takes a number, not `{raw}`"),
        }));
    }
    if matches!(expected, toml::Value::Integer(_)) && value.is_float() {
        return Err(bad(format!("`{key}` takes a whole number, not {raw}")));
    }
    match (expected, &value) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => value = toml::Value::Float(*i as f64),
        (toml::Value::String(_), v) if !v.is_str() => value = toml::Value::String(raw.to_string()),
        _ => {}
    }

    // Walk the document, creating tables as needed.
    let mut doc = table;
    let mut path = String::new();
    for part in &parts[..parts.len() - 1] {
        path = join(&path, part);
        let entry = doc
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        doc = match entry {
            toml::Value::Table(t) => t,
            other => {
                return Err(bad(format!(
                    "`{path}` in the scene is a {}, not a table",
                    other.type_str()
                )))
            }
        };
    }
    doc.insert(leaf.to_string(), value);
    Ok(())
}

/// Whether `key` (dotted, e.g. `record.every`) is given explicitly: present in the scene
/// TOML `text` (if any) or set by one of `overrides` (`key=value`).
pub fn key_is_given(key: &str, text: Option<&str>, overrides: &[String]) -> bool {
    let in_overrides = overrides
        .iter()
        .any(|o| o.split_once('=').is_some_and(|(k, _)| k.trim() == key));
    let in_text = text
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|table| {
            let mut level = Some(&table);
            let mut found = false;
            for part in key.split('.') {
                let value = level.and_then(|t| t.get(part));
                found = value.is_some();
                level = value.and_then(toml::Value::as_table);
            }
            found
        });
    in_overrides || in_text
}
