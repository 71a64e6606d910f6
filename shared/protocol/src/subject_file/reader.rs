//! Reading values out of the subject file's JSON tree: each one within its physical [`Range`],
//! every problem recorded with its path, unknown keys refused with the closest known one.

use serde_json::{Map, Value};

/// The physical range a value of the subject file must lie in: wide enough for any adult the
/// population can draw (and the calibration's knobs on top), narrow enough to refuse a typo of
/// orders of magnitude — a stiffness of 1e300, an LV of 10 m³, a radius of 1e-30, a 1 ns beat.
#[derive(Clone, Copy)]
pub(super) struct Range {
    /// The lowest value; `exclusive` makes it a strict bound (0 < v).
    low: f64,
    exclusive: bool,
    high: f64,
    /// What the bound means, in the file's units.
    meaning: &'static str,
}

pub(super) const fn range(low: f64, high: f64, meaning: &'static str) -> Range {
    Range { low, exclusive: false, high, meaning }
}

pub(super) const fn above_zero(high: f64, meaning: &'static str) -> Range {
    Range { low: 0.0, exclusive: true, high, meaning }
}

/// A multiplier of a baseline value (segment and bed scalings, the beats' scales).
pub(super) const FACTOR: Range = range(0.01, 100.0, "a factor of the baseline, 1/100 to 100");
/// A chamber's elastance (Pa/m³): 7.5·10⁻⁴ to 75 mmHg/ml.
pub(super) const ELASTANCE: Range = range(1e5, 1e10, "Pa/m³, 0.00075 to 75 mmHg/ml");
/// A chamber volume (m³): up to 1 L.
pub(super) const CHAMBER_VOLUME: Range = range(0.0, 1e-3, "m³, 0 to 1 L");
/// A pressure (Pa): −75 to 750 mmHg.
pub(super) const PRESSURE: Range = range(-1e4, 1e5, "Pa, -75 to 750 mmHg");

impl Range {
    fn contains(&self, v: f64) -> bool {
        (if self.exclusive { v > self.low } else { v >= self.low }) && v <= self.high
    }

    fn describe(&self) -> String {
        let low = if self.exclusive { format!("{} <", self.low) } else { format!("{} ≤", self.low) };
        format!("{low} v ≤ {} ({})", self.high, self.meaning)
    }
}

/// The closest of `known` to `key` (edit distance at most 3), to suggest for a misspelling.
fn closest<'a>(key: &str, known: &[&'a str]) -> Option<&'a str> {
    fn distance(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut previous = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let substitution = previous + usize::from(ca != *cb);
                previous = row[j + 1];
                row[j + 1] = substitution.min(row[j] + 1).min(previous + 1);
            }
        }
        row[b.len()]
    }
    known.iter().map(|k| (distance(key, k), *k)).filter(|(d, _)| *d <= 3).min().map(|(_, k)| k)
}

/// Reads values out of the tree, recording every problem with its path.
pub(super) struct SubjectFileReader {
    pub problems: Vec<String>,
}

impl SubjectFileReader {
    /// Refuses keys of an object that the format does not have (a misspelt key beside the real
    /// one would otherwise be ignored), suggesting the closest known key.
    pub fn known_keys(&mut self, map: Option<&Map<String, Value>>, path: &str, known: &[&str]) {
        let Some(map) = map else { return };
        for key in map.keys().filter(|key| !known.contains(&key.as_str())) {
            let at = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            match closest(key, known) {
                Some(suggestion) => self.problems.push(format!("{at}: unknown key (did you mean {suggestion}?)")),
                None => self.problems.push(format!("{at}: unknown key (known here: {})", known.join(", "))),
            }
        }
    }

    /// A number within its physical range.
    pub fn within(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str, range: Range) -> f64 {
        let v = self.number(map, key, path);
        if v.is_finite() && !range.contains(v) {
            self.problems.push(format!("{path}.{key}: {v} is outside {}", range.describe()));
        }
        v
    }

    pub fn object<'a>(&mut self, value: Option<&'a Value>, path: &str) -> Option<&'a Map<String, Value>> {
        match value {
            Some(Value::Object(map)) => Some(map),
            Some(other) => {
                self.problems.push(format!("{path}: expected an object, got {}", kind(other)));
                None
            }
            None => {
                self.problems.push(format!("{path}: missing"));
                None
            }
        }
    }

    pub fn number(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str) -> f64 {
        let Some(map) = map else { return f64::NAN };
        match map.get(key) {
            Some(Value::Number(n)) => match n.as_f64() {
                Some(v) if v.is_finite() => v,
                _ => {
                    self.problems.push(format!("{path}.{key}: not a finite number"));
                    f64::NAN
                }
            },
            Some(other) => {
                self.problems.push(format!("{path}.{key}: expected a number, got {}", kind(other)));
                f64::NAN
            }
            None => {
                self.problems.push(format!("{path}.{key}: missing"));
                f64::NAN
            }
        }
    }

    pub fn four(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str) -> [f64; 4] {
        let mut out = [f64::NAN; 4];
        let Some(map) = map else { return out };
        match map.get(key) {
            Some(Value::Array(items)) if items.len() == 4 => {
                for (slot, item) in out.iter_mut().zip(items) {
                    match item.as_f64() {
                        Some(v) if FACTOR.contains(v) => *slot = v,
                        _ => self
                            .problems
                            .push(format!("{path}.{key}: every entry must be {}, got {item}", FACTOR.describe())),
                    }
                }
            }
            Some(other) => {
                self.problems.push(format!("{path}.{key}: expected four numbers (LA, LV, RA, RV), got {other}"))
            }
            None => self.problems.push(format!("{path}.{key}: missing")),
        }
        out
    }
}

pub(super) fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}
