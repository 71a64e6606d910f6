//! The design file of `coordinator calibrate --design` (TOML): the study every point of a
//! calibration design runs, and the knobs it varies — each a range with its source — either as a
//! maximin Latin hypercube of `points` drawn from `seed`, or as the explicit points of a CSV (a
//! later wave of the history matching). `population = false` makes the design a screen: each
//! point runs its baseline alone (seconds, against minutes for a population), so that a history
//! match of the baseline's bands rules knobs out before any population is run there.
//!
//! ```toml
//! name = "wave-1"
//! study = "calibration.toml"      # relative to this file
//! seed = 29
//! points = 40
//! [[knob]]
//! set = ["la_min_elastance_mmhg_per_ml", "ra_min_elastance_mmhg_per_ml"]  # one value for both
//! low = 0.04
//! high = 0.15
//! source = "0.04 (RA) to 0.08 (LA): the Mynard lineage (notes, C); 0.15: the project's baseline"
//! ```

use serde::{Deserialize, Serialize};

/// A design file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignFile {
    /// The design's name: its folder under the output folder.
    pub name: String,
    /// The study file each point runs with the point's knobs, relative to the design file.
    pub study: String,
    /// The maximin Latin hypercube's seed and size.
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub points: usize,
    /// Random hypercubes among which the maximin one is chosen.
    #[serde(default = "default_tries")]
    pub tries: usize,
    /// Explicit points instead of a hypercube: a CSV, relative to the design file, with a header of
    /// the dimensions' first knob names and one row of knob values per point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points_csv: Option<String>,
    /// Whether each point runs the study's population after its baseline (default); `false`: a
    /// screen of the baseline alone.
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub population: bool,
    #[serde(rename = "knob")]
    pub knobs: Vec<DesignKnob>,
}

fn default_tries() -> usize {
    1000
}

fn yes() -> bool {
    true
}

fn is_yes(value: &bool) -> bool {
    *value
}

/// One dimension of the design: the knobs it sets (all to the same value), its range and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignKnob {
    pub set: Vec<String>,
    pub low: f64,
    pub high: f64,
    /// Equal steps of log(value) rather than of value.
    #[serde(default)]
    pub log: bool,
    /// Where the range comes from (a physical range, stated and sourced: never a correlation).
    pub source: String,
}

impl DesignKnob {
    /// The dimension's name: its first knob's.
    pub fn name(&self) -> &str {
        self.set.first().map_or("", String::as_str)
    }
}

/// A design file that does not parse or is invalid; every problem at once.
#[derive(Clone, Debug, PartialEq)]
pub enum DesignFileError {
    Parse(String),
    Invalid(Vec<String>),
}

impl std::fmt::Display for DesignFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DesignFileError::Parse(message) => write!(f, "the design file does not parse: {message}"),
            DesignFileError::Invalid(problems) => write!(f, "the design file is invalid: {}", problems.join("; ")),
        }
    }
}

impl std::error::Error for DesignFileError {}

impl DesignFile {
    pub fn from_toml(text: &str) -> Result<DesignFile, DesignFileError> {
        let design: DesignFile = toml::from_str(text).map_err(|e| DesignFileError::Parse(e.to_string()))?;
        let problems = design.problems();
        if problems.is_empty() {
            Ok(design)
        } else {
            Err(DesignFileError::Invalid(problems))
        }
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a design file serialises to TOML")
    }

    /// Everything wrong with the design, each naming its field: an unknown knob, a knob set twice,
    /// a range outside the knob's physical bounds, too few points for its dimensions.
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        let name_ok = (1..=48).contains(&self.name.len())
            && self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !name_ok {
            problems.push(format!("name: {:?} must be 1 to 48 characters of A-Z, a-z, 0-9, _ and -", self.name));
        }
        if self.knobs.is_empty() {
            problems.push("knob: the design varies no knob".to_string());
        }
        let mut seen: Vec<&str> = Vec::new();
        for (i, knob) in self.knobs.iter().enumerate() {
            let at = format!("knob[{i}]");
            if knob.set.is_empty() {
                problems.push(format!("{at}.set: names no knob"));
            }
            if knob.source.trim().is_empty() {
                problems.push(format!("{at}.source: say where the range comes from"));
            }
            if !(knob.low.is_finite() && knob.high.is_finite() && knob.low < knob.high) {
                problems.push(format!("{at}: the range {} … {} is empty or not finite", knob.low, knob.high));
            } else if knob.log && knob.low <= 0.0 {
                problems.push(format!("{at}: a logarithmic range must be positive, got {} … {}", knob.low, knob.high));
            }
            for name in &knob.set {
                if seen.contains(&name.as_str()) {
                    problems.push(format!("{at}.set: {name} is set by another dimension too"));
                }
                seen.push(name);
                match anatomy::knob(name) {
                    None => problems
                        .push(format!("{at}.set: unknown knob {name:?} (known: {})", anatomy::knob_names().join(", "))),
                    Some(k) if knob.low < k.low || knob.high > k.high => problems.push(format!(
                        "{at}: {name} must stay within {} … {} ({}), got {} … {}",
                        k.low, k.high, k.description, knob.low, knob.high
                    )),
                    Some(_) => {}
                }
            }
        }
        if self.points_csv.is_none() && self.points < self.knobs.len() + 3 {
            problems.push(format!(
                "points: {} points cannot emulate {} knobs (at least {}, and ten a knob is usual)",
                self.points,
                self.knobs.len(),
                self.knobs.len() + 3
            ));
        }
        problems
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DESIGN: &str = r#"
name = "wave-1"
study = "calibration.toml"
seed = 29
points = 40
[[knob]]
set = ["la_min_elastance_mmhg_per_ml", "ra_min_elastance_mmhg_per_ml"]
low = 0.04
high = 0.15
source = "lineage"
[[knob]]
set = ["source_resistance_s_per_ml"]
low = 0.0
high = 0.0012
source = "evaluations 1-3"
"#;

    #[test]
    fn a_design_reads_and_round_trips() {
        let design = DesignFile::from_toml(DESIGN).unwrap();
        assert_eq!(design.knobs.len(), 2);
        assert_eq!(design.knobs[0].name(), "la_min_elastance_mmhg_per_ml");
        assert_eq!(design.tries, 1000);
        assert!(design.population, "a design runs its populations unless it says otherwise");
        assert_eq!(DesignFile::from_toml(&design.to_toml()).unwrap(), design);
        assert!(!design.to_toml().contains("population"), "the default is not written");
        let screen = DesignFile::from_toml(&DESIGN.replace("points = 40", "points = 40\npopulation = false")).unwrap();
        assert!(!screen.population);
        assert_eq!(DesignFile::from_toml(&screen.to_toml()).unwrap(), screen);
        let Err(DesignFileError::Parse(message)) =
            DesignFile::from_toml(&DESIGN.replace("points = 40", "points = 40\npopulation = \"no\""))
        else {
            panic!("accepted")
        };
        assert!(message.contains("population"), "{message}");
    }

    #[test]
    fn every_problem_is_named() {
        let bad = DESIGN
            .replace("\"ra_min_elastance_mmhg_per_ml\"", "\"ra_min_elastanse\", \"la_min_elastance_mmhg_per_ml\"")
            .replace("high = 0.0012", "high = 0.5")
            .replace("points = 40", "points = 3")
            .replace("source = \"lineage\"", "source = \" \"");
        let Err(DesignFileError::Invalid(problems)) = DesignFile::from_toml(&bad) else { panic!("accepted") };
        let text = problems.join("\n");
        for fragment in [
            "knob[0].source: say where",
            "knob[0].set: unknown knob \"ra_min_elastanse\"",
            "knob[0].set: la_min_elastance_mmhg_per_ml is set by another dimension too",
            "knob[1]: source_resistance_s_per_ml must stay within 0 … 0.01",
            "points: 3 points cannot emulate 2 knobs",
        ] {
            assert!(text.contains(fragment), "{fragment} not in\n{text}");
        }
        let Err(DesignFileError::Parse(message)) = DesignFile::from_toml(&format!("{DESIGN}\npoint = 3\n")) else {
            panic!("accepted")
        };
        assert!(message.contains("unknown field"), "{message}");
    }
}
