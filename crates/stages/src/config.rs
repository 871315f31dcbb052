//! Resolving a stage's config: defaults (or a preset), then a TOML file, then `--set key=value`
//! overrides, then the range checks. Every error names the key (and the file) it is about, and an
//! unknown key comes with the nearest known one.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;
use toml::{Table, Value};

/// What was wrong with a config, naming the key and where it came from.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config `{path}`: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{origin}: not valid TOML: {message}")]
    Parse { origin: String, message: String },
    #[error("{origin}: unknown key `{key}`{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownKey {
        origin: String,
        key: String,
        suggestion: Option<String>,
    },
    #[error("{origin}: key `{key}` expects {expected}, got {got}")]
    Type {
        origin: String,
        key: String,
        expected: String,
        got: String,
    },
    #[error("{origin}: `--set` expects key=value, got `{arg}`")]
    SetSyntax { origin: String, arg: String },
    #[error("--preset `{name}`: unknown, expected one of {expected}")]
    UnknownPreset { name: String, expected: String },
    #[error("invalid config: {0}")]
    Invalid(String),
}

/// The config `base` with the file `file` (if any) and the `key=value` overrides `sets` applied,
/// in that order. Keys are dotted paths (`fixation.ddpg.gamma`); values are TOML (`0.5`, `true`,
/// `[1, 2]`, `"text"`; a bare word is read as a string).
pub fn resolve<T: Serialize + DeserializeOwned + ConfigFile>(
    base: &T,
    file: Option<&Path>,
    sets: &[String],
) -> Result<T, ConfigError> {
    let mut value = Value::try_from(base).map_err(|e| ConfigError::Invalid(e.to_string()))?;
    let mut unverified = Vec::new();
    if let Some(path) = file {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        let origin = path.display().to_string();
        let mut table: Table = text.parse().map_err(|e: toml::de::Error| ConfigError::Parse {
            origin: origin.clone(),
            message: e.to_string(),
        })?;
        drop_retired(&mut table, "", &origin)?;
        let table = config_of_file(table, T::TABLE, &origin)?;
        merge(&mut value, Value::Table(table), "", &origin, &mut unverified)?;
    }
    for arg in sets {
        let origin = format!("--set {arg}");
        let (key, raw) = arg.split_once('=').ok_or_else(|| ConfigError::SetSyntax {
            origin: origin.clone(),
            arg: arg.clone(),
        })?;
        let key = key.trim();
        if key.is_empty() {
            return Err(ConfigError::SetSyntax {
                origin,
                arg: arg.clone(),
            });
        }
        let new = parse_value(raw.trim());
        // build {a = {b = {c = new}}} and merge it, so that the same checks apply
        let mut patch = new;
        for part in key.rsplit('.') {
            let mut t = Table::new();
            t.insert(part.to_string(), patch);
            patch = Value::Table(t);
        }
        if let Value::Table(t) = &mut patch {
            drop_retired(t, "", &origin)?;
        }
        merge(&mut value, patch, "", &origin, &mut unverified)?;
    }
    T::deserialize(value).map_err(|e| {
        let message = e.to_string();
        let unknown = unverified.into_iter().find(|u| match u {
            ConfigError::UnknownKey { key, .. } => {
                let leaf = key.rsplit('.').next().unwrap_or(key);
                message.contains(&format!("unknown field `{leaf}`"))
            }
            _ => false,
        });
        unknown.unwrap_or_else(|| ConfigError::Invalid(key_first(&message)))
    })
}

/// serde's `message\nin `key`` as `key`: message`, so that the key comes first as in every
/// other config error.
fn key_first(message: &str) -> String {
    match message.trim_end().rsplit_once("\nin `") {
        Some((what, key)) if key.ends_with('`') => format!("`{}`: {}", key.trim_end_matches('`'), what.trim()),
        _ => message.trim_end().to_string(),
    }
}

/// The stage tables a run directory's `config.toml` holds beside its `seed`.
pub const RUN_FILE_SECTIONS: [&str; 3] = ["fixation", "hand_eye", "reach"];

/// Where a config sits in a config file: a stage's table (`fixation`, `hand_eye`, `reach`), or
/// the whole run's (`None`), whose file holds those tables.
pub trait ConfigFile {
    const TABLE: Option<&'static str>;
}

/// The part of a `--config` file that is `table`'s config, read by the file's shape:
/// - for a stage (`Some(stage)`): the stage's keys at the top level; or a `[stage]` table beside
///   at most `seed`, `from` and the other stages' tables (a stage directory's `config.toml`, or a
///   `run` config file: the stage's own table is taken); or a whole run directory's `config.toml`
///   (`seed` and `[pipeline]`: its `[pipeline.stage]`). A file of other stages' tables only is
///   refused, naming them.
/// - for the whole run (`None`): the `[fixation]`, `[hand_eye]`, `[reach]` tables (any of them),
///   or a run directory's `config.toml` (`seed` and `[pipeline]`, whose seed is `--seed`'s).
///
/// A seed in the file is never the run's: the command line's `--seed` is.
fn config_of_file(mut table: Table, stage: Option<&str>, origin: &str) -> Result<Table, ConfigError> {
    let only = |t: &Table, allowed: &dyn Fn(&str) -> bool| t.keys().all(|k| allowed(k));
    let is_table = |t: &Table, k: &str| t.get(k).is_some_and(Value::is_table);
    // a whole run directory's config.toml
    if is_table(&table, "pipeline") && only(&table, &|k| k == "seed" || k == "pipeline") {
        let Some(Value::Table(mut p)) = table.remove("pipeline") else {
            unreachable!("checked to be a table")
        };
        return match stage {
            None => Ok(p),
            Some(s) => match p.remove(s) {
                Some(Value::Table(t)) => Ok(t),
                _ => Err(ConfigError::Invalid(format!(
                    "{origin}: a whole run's config.toml without a `[pipeline.{s}]` table"
                ))),
            },
        };
    }
    let Some(stage) = stage else {
        return Ok(table);
    };
    let sections = |k: &str| RUN_FILE_SECTIONS.contains(&k);
    if is_table(&table, stage) && only(&table, &|k| k == "seed" || k == "from" || sections(k)) {
        let Some(Value::Table(t)) = table.remove(stage) else {
            unreachable!("checked to be a table")
        };
        return Ok(t);
    }
    let others: Vec<String> = table
        .iter()
        .filter(|(k, v)| sections(k) && *k != stage && v.is_table())
        .map(|(k, _)| format!("[{k}]"))
        .collect();
    if !others.is_empty() && only(&table, &|k| k == "seed" || k == "from" || sections(k)) {
        return Err(ConfigError::Invalid(format!(
            "{origin}: holds {} but no [{stage}] table: this command reads the {stage} stage's keys, at \
             the top level of the file or in a [{stage}] table",
            others.join(" and ")
        )));
    }
    Ok(table)
}

/// A `--set` value: TOML if it parses, else the text as a string.
fn parse_value(raw: &str) -> Value {
    format!("v = {raw}")
        .parse::<Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(raw.to_string()))
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// Merges `new` into `old`, key by key; keys absent from `old` are errors (with a suggestion),
/// except below a key whose default is absent (an unset option), where serde has the last word.
fn merge(
    old: &mut Value,
    new: Value,
    prefix: &str,
    origin: &str,
    unverified: &mut Vec<ConfigError>,
) -> Result<(), ConfigError> {
    match (old, new) {
        (Value::Table(o), Value::Table(n)) => {
            for (k, v) in n {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match o.get_mut(&k) {
                    Some(slot) => merge(slot, v, &key, origin, unverified)?,
                    None => {
                        // an unset `Option` field serialises to nothing: let serde decide, and
                        // report this key if it turns out to be unknown
                        unverified.push(ConfigError::UnknownKey {
                            origin: origin.to_string(),
                            suggestion: nearest(&k, o.keys())
                                .map(|s| if prefix.is_empty() { s } else { format!("{prefix}.{s}") }),
                            key,
                        });
                        o.insert(k, v);
                    }
                }
            }
            Ok(())
        }
        (slot @ Value::Float(_), Value::Integer(i)) => {
            *slot = Value::Float(i as f64);
            Ok(())
        }
        (slot, n) => {
            let same = std::mem::discriminant(slot) == std::mem::discriminant(&n);
            // arrays may change length; their elements are checked by serde
            if !same {
                return Err(ConfigError::Type {
                    origin: origin.to_string(),
                    key: prefix.to_string(),
                    expected: type_name(slot).to_string(),
                    got: format!("{} ({})", type_name(&n), n),
                });
            }
            *slot = n;
            Ok(())
        }
    }
}

/// The known key nearest to `key` by edit distance, if it is close enough to be a typo.
fn nearest<'a>(key: &str, known: impl Iterator<Item = &'a String>) -> Option<String> {
    known
        .map(|k| (strsim::levenshtein(key, k), k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k.clone())
}

/// The config as TOML text (what a run directory's `config.toml` holds).
pub fn to_toml<T: Serialize>(config: &T) -> Result<String, ConfigError> {
    toml::to_string_pretty(config).map_err(|e| ConfigError::Invalid(e.to_string()))
}

/// A config read back from a run directory's TOML (no overrides). Keys that were removed from the
/// configs ([`RETIRED_KEYS`]) are accepted at the value that is now the only behaviour, so that
/// runs written before are still read.
pub fn from_toml_file<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.display().to_string(),
        source,
    })?;
    let origin = path.display().to_string();
    let parse = |e: toml::de::Error| ConfigError::Parse {
        origin: origin.clone(),
        message: e.to_string(),
    };
    let mut table: Table = text.parse().map_err(parse)?;
    if drop_retired(&mut table, "", &origin)? {
        T::deserialize(Value::Table(table)).map_err(|e| ConfigError::Parse {
            origin: origin.clone(),
            message: e.to_string(),
        })
    } else {
        // parsed again from the text, so that an error points at its line
        toml::from_str(&text).map_err(parse)
    }
}

/// Switches removed from the configs (no preset used another value and no experiment found a gain:
/// EXPERIMENTS.md), with the value that is now the only behaviour and the last commit that has
/// the switch. A config file or `--set` that gives one of them at that value is read as if it did
/// not; at another value it is refused, naming the commit that runs it.
pub const RETIRED_KEYS: [(&str, &str, &str); 7] = [
    ("blocked_next", "\"blocked\"", "6e61a7d"),
    ("refused_bit", "false", "6e61a7d"),
    ("n_step", "1", "6e61a7d"),
    ("shaping_unit", "\"radians\"", "6e61a7d"),
    ("twin_critics", "false", "6e61a7d"),
    ("target_clip", "(unset)", "6e61a7d"),
    ("collect_from_success", "0.0", "48f557f"),
];

/// Whether `v` is the retired key's only value `only` (numbers compare by value: `0` is `0.0`).
fn is_only_value(v: &Value, only: &str) -> bool {
    let num = |v: &Value| match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match (num(v), num(&parse_value(only))) {
        (Some(a), Some(b)) => a == b,
        _ => v.to_string() == only,
    }
}

/// Removes the [`RETIRED_KEYS`] at their only value from `table` and the tables below it;
/// returns whether any was there. `target_clip` can only be unset, so it is never there at its
/// value: any `target_clip` is refused.
fn drop_retired(table: &mut Table, prefix: &str, origin: &str) -> Result<bool, ConfigError> {
    let mut dropped = false;
    for (key, only, commit) in RETIRED_KEYS {
        let Some(v) = table.get(key) else { continue };
        let path = if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        };
        if !is_only_value(v, only) {
            return Err(ConfigError::Invalid(format!(
                "{origin}: `{path}` = {v} was removed after commit {commit} (its only behaviour now is \
                 {only}); that commit runs this config (EXPERIMENTS.md names the experiment)"
            )));
        }
        table.remove(key);
        dropped = true;
    }
    for (k, v) in table.iter_mut() {
        if let Value::Table(t) = v {
            let p = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            dropped |= drop_retired(t, &p, origin)?;
        }
    }
    Ok(dropped)
}

/// The named presets of every stage and of the whole run (`--preset`), one typed list.
///
/// Each stage's `Default` is its [`Preset::Paper`]: the paper's values where it gives them
/// (Tables I-III are stage 3's), this implementation's readings where it does not. The product's
/// default, `within-reach run` with no `--preset`, is [`Preset::Quick`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The same method at a scale that finishes on a laptop (the product's default).
    Quick,
    /// The paper's settings (Tables I-III for stage 3; longer training for stages 1-2).
    Paper,
    /// Seconds, for tests: nothing is learned.
    Tiny,
}

impl Preset {
    /// Every preset, in the order the help lists them.
    pub const ALL: [Preset; 3] = [Preset::Quick, Preset::Paper, Preset::Tiny];

    /// The preset's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Quick => "quick",
            Preset::Paper => "paper",
            Preset::Tiny => "tiny",
        }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Preset {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, ConfigError> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| ConfigError::UnknownPreset {
                name: s.to_string(),
                expected: Preset::ALL.map(Preset::name).join(", "),
            })
    }
}

/// Serde for a stage's `ddpg` table, whose `obs_dim` and `action_dim` are derived from the stage
/// (its state, its actions, the encoder's image), not keys a person sets: they are left out of
/// the TOML, filled in when it is read, and refused if given with another value (a config file
/// written before they were derived gives them with the derived value, and is read as it is).
pub(crate) fn serialize_derived_ddpg<S: serde::Serializer>(
    config: &within_reach_learn::DdpgConfig,
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::Error;
    let mut value = Value::try_from(config).map_err(S::Error::custom)?;
    if let Value::Table(t) = &mut value {
        t.remove("obs_dim");
        t.remove("action_dim");
    }
    value.serialize(s)
}

/// The other half of [`serialize_derived_ddpg`]: `dims` gives `(obs_dim, action_dim)` for the
/// config read.
pub(crate) fn deserialize_derived_ddpg<'de, D: serde::Deserializer<'de>>(
    d: D,
    dims: fn(&within_reach_learn::DdpgConfig) -> (usize, usize),
) -> Result<within_reach_learn::DdpgConfig, D::Error> {
    use serde::Deserialize;
    use serde::de::Error;
    let mut table = Table::deserialize(d)?;
    let given = [table.remove("obs_dim"), table.remove("action_dim")];
    let mut config: within_reach_learn::DdpgConfig = Value::Table(table).try_into().map_err(D::Error::custom)?;
    let (obs, act) = dims(&config);
    for ((key, derived), given) in [("obs_dim", obs), ("action_dim", act)].into_iter().zip(given) {
        if let Some(v) = given
            && v.as_integer() != Some(derived as i64)
        {
            return Err(D::Error::custom(format!(
                "`ddpg.{key}` is derived from the stage ({derived} here), not a key to set; got {v}"
            )));
        }
    }
    config.obs_dim = obs;
    config.action_dim = act;
    Ok(config)
}

/// A per-joint list of a config (`key`) for an arm of `n` joints: the list itself when it has
/// `n` values; one value for every joint; or a list written for the paper's 7-joint arm (Table
/// III's noise, the presets' action bounds) read proportionally, joint `i` of `n` taking the
/// entry under its middle, `floor((i + 1/2) 7 / n)`: the joints nearer the shoulder keep Table
/// III's smaller sigma and those nearer the wrist its larger one (a 6-joint arm gets three of
/// each). On 7 joints it is the list itself. Any other length is an error naming the key.
pub fn per_joint(key: &str, values: &[f32], n: usize) -> within_reach_learn::Result<Vec<f32>> {
    let paper = crate::reach::PAPER_ARM_JOINTS;
    match values.len() {
        len if len == n => Ok(values.to_vec()),
        1 => Ok(vec![values[0]; n]),
        len if len == paper => Ok((0..n).map(|i| values[(2 * i + 1) * paper / (2 * n)]).collect()),
        len => Err(within_reach_learn::LearnError::InvalidConfig {
            field: key.to_string(),
            reason: format!(
                "has {len} values; it needs one per arm joint ({n}), one for all, or the paper's {paper} (read \
                 proportionally)"
            ),
        }),
    }
}

#[cfg(test)]
mod per_joint_tests {
    use super::per_joint;

    #[test]
    fn per_joint_lists_keep_their_shape_on_any_arm() {
        let paper = [0.01, 0.01, 0.01, 0.01, 0.04, 0.04, 0.04];
        assert_eq!(per_joint("k", &paper, 7).unwrap(), paper.to_vec());
        assert_eq!(
            per_joint("k", &paper, 6).unwrap(),
            vec![0.01, 0.01, 0.01, 0.04, 0.04, 0.04]
        );
        assert_eq!(per_joint("k", &[0.2], 5).unwrap(), vec![0.2; 5]);
        for n in 1..=20 {
            let v = per_joint("k", &paper, n).unwrap();
            assert_eq!(v.len(), n);
            // the shoulder end keeps the small value, the wrist end the large, in order
            assert_eq!(v[0], 0.01);
            assert!(v.windows(2).all(|w| w[0] <= w[1]), "{n}: {v:?}");
            if n >= 2 {
                assert_eq!(v[n - 1], 0.04);
            }
        }
        let err = per_joint("noise.sigma", &[0.1, 0.2, 0.3], 6).unwrap_err().to_string();
        assert!(err.contains("noise.sigma") && err.contains("3 values"), "{err}");
    }
}
