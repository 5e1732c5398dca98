//! Any scene field by its path, `solver.dt=5e-6` or `net.bullets.mass=5`: what `snare run
//! --set` and a study's `set(..)` axis change, before the scene is validated like a file.
//!
//! A path names fields as the scene file nests them, with `.`: struct fields by name, a list's
//! items by index (`threads.0.elements`), and through an enum's variant (`solver.dt` reaches the
//! `dt` of `dynamic(DynamicSolver(..))`, `net.fold.scale` a compact fold's scale). A value is
//! a JSON value (`5e-6`, `true`, `[0.0, 0.0, 1.0]`, `{"generalized_alpha": {"rho_inf": 0.5}}`)
//! or, if it is not one, a bare word: a unit variant such as `newmark`, `slack`, `lumped`.

use crate::scene::Scene;
use serde_json::Value;

/// One `path=value`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Set {
    /// The field path, `solver.dt`.
    pub path: String,
    /// Its new value as written.
    pub value: String,
}

impl std::str::FromStr for Set {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s.split_once('=') {
            Some((path, value)) if !path.trim().is_empty() => Ok(Set {
                path: path.trim().to_string(),
                value: value.trim().to_string(),
            }),
            _ => Err(format!("{s:?} is not PATH=VALUE (e.g. solver.dt=5e-6)")),
        }
    }
}

impl std::fmt::Display for Set {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.path, self.value)
    }
}

/// `scene` with the field at `set.path` set to `set.value`; the error names the path and what
/// is there (the fields a path can go on with, or the type the value must have).
pub fn apply(scene: &Scene, set: &Set) -> Result<Scene, String> {
    let mut tree = serde_json::to_value(scene).map_err(|e| format!("--set {set}: {e}"))?;
    let mut at = &mut tree;
    let mut walked = String::new();
    for key in set.path.split('.') {
        let here = if walked.is_empty() {
            "the scene".to_string()
        } else {
            format!("`{walked}`")
        };
        let known = fields(at);
        at = descend(at, key)
            .ok_or_else(|| format!("--set {set}: {here} has no field `{key}` (it has {known})"))?;
        walked = if walked.is_empty() {
            key.to_string()
        } else {
            format!("{walked}.{key}")
        };
    }
    let json = serde_json::from_str(&set.value).ok();
    // A RON value with fields (`generalized_alpha(rho_inf: 0.5)`), read as a bare word.
    let ron = json.is_none() && set.value.contains('(');
    *at = json.unwrap_or_else(|| Value::String(set.value.clone()));
    serde_json::from_value(tree).map_err(|e| {
        let hint = if ron {
            " (a value with fields is JSON here, the variant's name as its key: \
             `{\"generalized_alpha\": {\"rho_inf\": 0.5}}`)"
        } else {
            ""
        };
        format!("--set {set}: {e}{hint}")
    })
}

/// The value under `key` in `v`: an object's field, a list's item, or the field of the one
/// variant an enum value holds.
fn descend<'a>(v: &'a mut Value, key: &str) -> Option<&'a mut Value> {
    let field = v.as_object().is_some_and(|m| m.contains_key(key));
    match v {
        Value::Array(items) => key.parse::<usize>().ok().and_then(|i| items.get_mut(i)),
        Value::Object(map) => {
            if field {
                map.get_mut(key)
            } else if map.len() == 1 {
                descend(map.values_mut().next()?, key)
            } else {
                None
            }
        }
        _ => None,
    }
}

/// What a path can go on with from `v`, for an error.
fn fields(v: &Value) -> String {
    match v {
        Value::Object(map) if map.len() == 1 && map.values().all(Value::is_object) => {
            fields(map.values().next().unwrap_or(&Value::Null))
        }
        Value::Object(map) => map
            .keys()
            .map(|k| format!("`{k}`"))
            .collect::<Vec<_>>()
            .join(", "),
        Value::Array(items) if items.is_empty() => "no items: the list is empty".to_string(),
        Value::Array(items) => format!("items 0 to {}", items.len() - 1),
        Value::Null => "nothing: it is not set".to_string(),
        _ => "no fields: it is a value".to_string(),
    }
}
