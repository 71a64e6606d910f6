//! The targets of the history matching, each output with its band and its stated model
//! discrepancy. The bands are owned elsewhere — the population's by
//! [`crate::acceptance::CRITERIA`] (the paper's counts and the calibration issue's bands), the
//! baseline's by `pulse::haemodynamics` (MS2015's outputs, the mean-pressure falls and today's
//! physiological targets) — and only the discrepancies are written here.
//!
//! The discrepancy is what the emulated model may differ from the model at the paper's scale by,
//! beyond the band: for the population's percentages the difference between one seed's 200
//! subjects and another's is in the binomial term already, so the discrepancy is small (a point
//! or less); for the baseline, about the spread of the tables' reconstruction that no knob
//! represents (a few per cent of each quantity's band).

use std::collections::BTreeMap;

use history_matching::Target;
use pulse::haemodynamics::{keys, BASELINE_TARGETS, MS2015_BASELINE_BANDS};

use crate::acceptance::{AcceptanceCounts, CRITERIA};

/// Where an output comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A percentage of the evaluation's subjects (a key of [`CRITERIA`]).
    Population,
    /// The baseline's summary: an entry, minus another where it is a difference.
    Baseline { key: &'static str, minus: Option<&'static str> },
}

/// One output of a design point and its target.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub name: String,
    pub description: String,
    pub source: Source,
    pub low: f64,
    pub high: f64,
    pub discrepancy_sd: f64,
}

/// The stated discrepancy of every output (docs/model.md lists them), in the output's unit.
const DISCREPANCY_SD: &[(&str, f64)] = &[
    ("accepted", 1.0),
    ("reflection", 1.0),
    ("pp", 1.0),
    ("sbp", 0.3),
    ("dbp", 0.3),
    ("pp_below_25", 0.3),
    ("rejected_passing_reflection", 0.5),
    ("sv_ml", 1.0),
    ("co_l_min", 0.1),
    ("peak_aortic_flow_ml_s", 10.0),
    ("lvet_ms", 3.0),
    ("time_to_peak_flow_ms", 3.0),
    ("regurgitant_volume_ml", 0.2),
    ("radial_mbp_fall_mmhg", 1.0),
    ("femoral_mbp_fall_mmhg", 1.0),
    ("radial_sbp_amplification_mmhg", 1.0),
    ("brachial_pp_over_aortic_pp_mmhg", 1.0),
    ("aortic_sbp_mmhg", 2.0),
    ("aortic_dbp_mmhg", 2.0),
    ("lvedp_mmhg", 0.5),
    ("ra_mean_mmhg", 0.3),
    ("pa_sbp_mmhg", 1.0),
    ("pa_dbp_mmhg", 1.0),
    ("pep_ms", 3.0),
    ("apwv_m_s", 0.1),
    ("coronary_flow_fraction", 0.003),
    ("periodicity_rel", 0.001),
    ("aortic_flow_rms_rel", 0.01),
];

fn discrepancy(name: &str) -> f64 {
    DISCREPANCY_SD.iter().find(|(n, _)| *n == name).map_or(f64::NAN, |(_, sd)| *sd)
}

/// Every output of the history matching: the population's criteria, MS2015's baseline bands, the
/// brachial-over-aortic PP of today's targets, and today's other baseline targets (where a key has
/// an MS2015 band, that narrower band stands for both).
pub fn outputs() -> Vec<Output> {
    let mut outputs: Vec<Output> = CRITERIA
        .iter()
        .map(|c| Output {
            name: c.key.to_string(),
            description: format!("{} (% of subjects)", c.label),
            source: Source::Population,
            low: if c.band_percent.0 > 0.0 { c.band_percent.0 } else { f64::NEG_INFINITY },
            high: c.band_percent.1,
            discrepancy_sd: discrepancy(c.key),
        })
        .collect();
    for band in MS2015_BASELINE_BANDS {
        outputs.push(Output {
            name: band.name.to_string(),
            description: band.description.to_string(),
            source: Source::Baseline { key: band.key, minus: band.minus },
            low: band.low,
            high: band.high,
            discrepancy_sd: discrepancy(band.name),
        });
    }
    outputs.push(Output {
        name: "brachial_pp_over_aortic_pp_mmhg".to_string(),
        description: "left brachial PP over aortic PP (mmHg): today's target that it be positive".to_string(),
        source: Source::Baseline { key: "brachial_left_pp_mmhg", minus: Some("aortic_pp_mmhg") },
        low: 0.0,
        high: f64::INFINITY,
        discrepancy_sd: discrepancy("brachial_pp_over_aortic_pp_mmhg"),
    });
    for &(key, low, high) in BASELINE_TARGETS {
        if MS2015_BASELINE_BANDS.iter().any(|b| b.name == key) {
            continue;
        }
        outputs.push(Output {
            name: key.to_string(),
            description: format!("baseline {key}, today's target"),
            source: Source::Baseline { key, minus: None },
            low,
            high,
            discrepancy_sd: discrepancy(key),
        });
    }
    outputs
}

impl Output {
    /// The output's history-matching target, for an evaluation of `subjects` subjects.
    pub fn target(&self, subjects: u64) -> Target {
        Target {
            output: self.name.clone(),
            low: self.low,
            high: self.high,
            discrepancy_sd: self.discrepancy_sd,
            subjects: matches!(self.source, Source::Population).then_some(subjects),
        }
    }

    /// The output's value at an evaluation: its counts (None if the population did not run) and
    /// its baseline's summary. None where the evaluation lacks it.
    pub fn value(&self, counts: Option<&AcceptanceCounts>, baseline: &BTreeMap<String, f64>) -> Option<f64> {
        match &self.source {
            Source::Population => {
                let counts = counts.filter(|c| c.subjects > 0)?;
                Some(100.0 * counts.count(&self.name) as f64 / counts.subjects as f64)
            }
            Source::Baseline { key, minus } => {
                let entry = |k: &str| -> Option<f64> {
                    match k {
                        "brachial_left_pp_mmhg" => Some(
                            baseline.get(keys::BRACHIAL_LEFT_SBP_MMHG)? - baseline.get(keys::BRACHIAL_LEFT_DBP_MMHG)?,
                        ),
                        "aortic_pp_mmhg" => {
                            Some(baseline.get(keys::AORTIC_SBP_MMHG)? - baseline.get(keys::AORTIC_DBP_MMHG)?)
                        }
                        other => baseline.get(other).copied(),
                    }
                };
                Some(entry(key)? - minus.map_or(Some(0.0), entry)?)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_output_has_a_stated_discrepancy_and_a_band() {
        let all = outputs();
        assert_eq!(all.len(), CRITERIA.len() + MS2015_BASELINE_BANDS.len() + 1 + BASELINE_TARGETS.len() - 6);
        for output in &all {
            assert!(output.discrepancy_sd.is_finite() && output.discrepancy_sd > 0.0, "{}", output.name);
            assert!(output.low < output.high, "{}", output.name);
        }
        let names: Vec<&str> = all.iter().map(|o| o.name.as_str()).collect();
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "one output per name");
        assert!(DISCREPANCY_SD.iter().all(|(n, _)| names.contains(n)), "no stale discrepancy");
    }

    #[test]
    fn outputs_read_the_counts_and_the_baseline() {
        let mut counts = AcceptanceCounts { subjects: 200, ..AcceptanceCounts::default() };
        counts.counts.insert("accepted".into(), 81);
        let baseline: BTreeMap<String, f64> = [
            ("brachial_left_sbp_mmhg", 126.0),
            ("brachial_left_dbp_mmhg", 78.0),
            ("aortic_sbp_mmhg", 114.7),
            ("aortic_dbp_mmhg", 81.4),
            ("aortic_mbp_mmhg", 100.4),
            ("radial_left_mbp_mmhg", 79.9),
        ]
        .map(|(k, v)| (k.to_string(), v))
        .into();
        let all = outputs();
        let get = |name: &str| all.iter().find(|o| o.name == name).unwrap();
        assert_eq!(get("accepted").value(Some(&counts), &baseline), Some(40.5));
        assert_eq!(get("accepted").value(None, &baseline), None);
        assert!((get("radial_mbp_fall_mmhg").value(None, &baseline).unwrap() - 20.5).abs() < 1e-9);
        assert!((get("brachial_pp_over_aortic_pp_mmhg").value(None, &baseline).unwrap() - 14.7).abs() < 1e-9);
        assert_eq!(get("sv_ml").value(None, &baseline), None);
        assert_eq!(get("accepted").target(200).subjects, Some(200));
        assert_eq!(get("sv_ml").target(200).subjects, None);
    }
}
