//! The correlations the paper states in the text of its Results section (Huttunen, Kärkkäinen &
//! Lindholm 2019, "Predictions of aPWV", "Predictions for blood pressure", "Prediction of SV"),
//! each tied to the model it names, and ours beside them: `paper_comparison.csv` and
//! `paper_comparison.md` of the output folder, so that the comparison in docs/results.md is
//! computed, not copied by hand. Nothing here feeds back into a fit: these values are what our
//! database must find on its own, never a calibration target.

use crate::grid::{ModelKey, Setup, Target};
use crate::summary::ModelSummary;

/// What the paper's text says of one model (or of one setup's best model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stated {
    /// "r = 0.90".
    Value(f64),
    /// "the highest accuracy (r = 0.94) is obtained with …" (of its setup and target).
    Highest(f64),
    /// "… provides one of the highest accuracies (r = 0.79)".
    OneOfHighest(f64),
    /// "insufficient (r < 0.25)".
    Below(f64),
    /// "r ≈ 0.75–0.78 at best" of a setup and target, no combination named.
    BestInRange(f64, f64),
}

impl Stated {
    /// The paper's figure as a single number where it states one.
    pub fn value(self) -> Option<f64> {
        match self {
            Stated::Value(r) | Stated::Highest(r) | Stated::OneOfHighest(r) => Some(r),
            Stated::Below(_) | Stated::BestInRange(..) => None,
        }
    }

    /// The paper's wording, short: `0.94 (the highest)`, `< 0.25`, `0.75–0.78 (at best)`.
    pub fn text(self) -> String {
        match self {
            Stated::Value(r) => figure(r),
            Stated::Highest(r) => format!("{} (the highest)", figure(r)),
            Stated::OneOfHighest(r) => format!("{} (one of the highest)", figure(r)),
            Stated::Below(r) => format!("< {}", figure(r)),
            Stated::BestInRange(low, high) => format!("{}–{} (at best)", figure(low), figure(high)),
        }
    }
}

/// A figure as the paper prints it: two decimals, three where it gives three (0.735).
fn figure(r: f64) -> String {
    let hundredths = r * 100.0;
    if (hundredths - hundredths.round()).abs() < 1e-9 {
        format!("{r:.2}")
    } else {
        format!("{r:.3}")
    }
}

/// One statement: a setup, the combination it names (`None`: the setup's best, unnamed), a
/// target and what is stated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Statement {
    pub setup: &'static str,
    pub inputs: Option<&'static str>,
    pub target: Target,
    pub stated: Stated,
}

const fn named(setup: &'static str, inputs: &'static str, target: Target, stated: Stated) -> Statement {
    Statement { setup, inputs: Some(inputs), target, stated }
}

use Stated::{Below, BestInRange, Highest, OneOfHighest, Value};
use Target::{AorticPulseWaveVelocity as APWV, DiastolicPressure as DBP, StrokeVolume as SV, SystolicPressure as SBP};

/// Every correlation the Results section states as a number, in the order it states them.
pub const STATEMENTS: [Statement; 32] = [
    named("PTT_LCA", "ff+p", APWV, Value(0.90)),
    named("PTT_LCA", "ff+p+DAT", APWV, Value(0.94)),
    named("PTT_RCA", "ff+p+D+DAT", APWV, OneOfHighest(0.79)),
    named("PTT_LRad", "ff+p+D+DAT", APWV, Highest(0.73)),
    named("PTT_RFem", "ff", APWV, Value(0.75)),
    named("PTT_RFem", "ff+p+D+DAT", APWV, Value(0.84)),
    named("PAT_LCA", "ff+p+D+HR", APWV, Highest(0.79)),
    named("PTT_LCA-Fem", "ff", APWV, Value(0.76)),
    named("PTT_LCA-Fem", "ff+p+D+HR", APWV, Highest(0.87)),
    Statement { setup: "PTT_LCA-RCA", inputs: None, target: APWV, stated: BestInRange(0.75, 0.78) },
    Statement { setup: "PTT_LRad-RRad", inputs: None, target: APWV, stated: BestInRange(0.75, 0.78) },
    named("PTT_LCA", "ff", DBP, Value(0.33)),
    named("PTT_LCA", "HR", DBP, Value(0.85)),
    named("PTT_LCA", "DAT", DBP, Value(0.86)),
    named("PTT_LCA", "ff", SBP, Value(0.58)),
    named("PTT_LCA", "p", SBP, Value(0.60)),
    named("PTT_LCA", "ff+HR", DBP, Value(0.92)),
    named("PTT_LCA", "ff+DAT", DBP, Value(0.92)),
    named("PTT_LCA", "ff+p+D+DAT", DBP, Highest(0.94)),
    named("PTT_LCA", "ff+HR", SBP, Value(0.735)),
    named("PTT_LCA", "ff+DAT", SBP, Value(0.735)),
    named("PTT_LCA", "ff+p+D+DAT", SBP, Highest(0.75)),
    named("PAT_LCA", "ff", DBP, Value(0.19)),
    named("PAT_LCA", "p", DBP, Value(0.67)),
    named("PAT_LCA", "ff+DAT", DBP, Value(0.95)),
    named("PAT_LCA", "ff+p+D+DAT", DBP, Value(0.96)),
    named("PAT_LCA", "ff", SBP, Value(0.62)),
    named("PTT_LCA", "HR", SV, Value(0.81)),
    named("PTT_LCA", "ff", SV, Below(0.25)),
    named("PTT_LCA", "D", SV, Below(0.25)),
    named("PTT_LCA", "p", SV, Value(0.60)),
    named("PTT_LCA", "ff+D+HR", SV, Highest(0.83)),
];

/// Where the paper's figure lies against our 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    Inside,
    /// The paper's figure is above our interval's upper end.
    Above,
    /// The paper's figure is below our interval's lower end.
    Below,
}

impl Placement {
    pub fn label(self) -> &'static str {
        match self {
            Placement::Inside => "inside",
            Placement::Above => "above",
            Placement::Below => "below",
        }
    }
}

/// One statement with ours.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    pub statement: Statement,
    /// The model the statement names (for a best-of-setup statement: our best of that setup and
    /// target), if it was analysed.
    pub ours: Option<Ours>,
    /// Our best combination of the statement's setup and target (what "the highest" is tested
    /// against), among the combinations analysed.
    pub our_best: Option<(String, f64)>,
}

/// Our figure for a statement's model.
#[derive(Clone, Debug, PartialEq)]
pub struct Ours {
    pub inputs: String,
    pub r: f64,
    pub interval: Option<(f64, f64)>,
}

impl Comparison {
    /// The paper's figure against our interval; for `< 0.25`, whether the interval lies below it
    /// (inside: the interval reaches below 0.25; above: it lies wholly above); for a stated range,
    /// whether the two overlap. `None` without an interval.
    pub fn placement(&self) -> Option<Placement> {
        let (low, high) = self.ours.as_ref()?.interval?;
        let (paper_low, paper_high) = match self.statement.stated {
            Stated::Value(r) | Stated::Highest(r) | Stated::OneOfHighest(r) => (r, r),
            Stated::Below(r) => (f64::NEG_INFINITY, r),
            Stated::BestInRange(a, b) => (a, b),
        };
        Some(if paper_low > high {
            Placement::Above
        } else if paper_high < low {
            Placement::Below
        } else {
            Placement::Inside
        })
    }

    /// Ours minus the paper's single figure.
    pub fn difference(&self) -> Option<f64> {
        Some(self.ours.as_ref()?.r - self.statement.stated.value()?)
    }
}

/// Every statement whose setup and target were analysed, with ours (the statement's own model
/// may be missing when only some combinations ran).
pub fn compare(summaries: &[ModelSummary]) -> Vec<Comparison> {
    STATEMENTS
        .iter()
        .filter_map(|statement| {
            let setup = Setup::parse(statement.setup)?;
            let column: Vec<&ModelSummary> =
                summaries.iter().filter(|s| s.key.setup == setup && s.key.target == statement.target).collect();
            if column.is_empty() {
                return None;
            }
            let ours_of = |s: &ModelSummary| {
                s.r.map(|r| Ours { inputs: s.key.inputs.to_string(), r, interval: s.interval.map(|i| (i.low, i.high)) })
            };
            let best =
                column.iter().filter(|s| s.r.is_some()).max_by(|a, b| a.r.unwrap().total_cmp(&b.r.unwrap())).copied();
            let ours = match statement.inputs {
                Some(inputs) => {
                    let key = ModelKey::parse(&format!("{}/{inputs}/{}", statement.setup, statement.target.label()))?;
                    column.iter().find(|s| s.key == key).and_then(|s| ours_of(s))
                }
                None => best.and_then(ours_of),
            };
            let our_best = best.map(|s| (s.key.inputs.to_string(), s.r.unwrap()));
            Some(Comparison { statement: *statement, ours, our_best })
        })
        .collect()
}

/// `paper_comparison.csv`: one line per statement.
pub fn comparison_csv(comparisons: &[Comparison]) -> String {
    use crate::csv_text::number;
    let rows = comparisons.iter().map(|c| {
        let s = &c.statement;
        let ours = c.ours.as_ref();
        [
            s.setup.to_string(),
            s.inputs.map_or_else(|| "(best)".to_string(), str::to_string),
            s.target.label().to_string(),
            s.stated.text(),
            number(s.stated.value()),
            ours.map_or_else(String::new, |o| o.inputs.clone()),
            number(ours.map(|o| o.r)),
            number(ours.and_then(|o| o.interval).map(|i| i.0)),
            number(ours.and_then(|o| o.interval).map(|i| i.1)),
            c.placement().map_or_else(String::new, |p| p.label().to_string()),
            c.our_best.as_ref().map_or_else(String::new, |b| b.0.clone()),
            number(c.our_best.as_ref().map(|b| b.1)),
        ]
    });
    crate::csv_text::to_string(
        [
            "setup",
            "inputs",
            "target",
            "paper",
            "paper_r",
            "our_inputs",
            "r",
            "ci_lo",
            "ci_hi",
            "paper_vs_interval",
            "our_best_inputs",
            "our_best_r",
        ],
        rows,
    )
}

/// `paper_comparison.md`: the same as a Markdown table, numbers to two decimals (three where the
/// paper gives three).
pub fn comparison_markdown(comparisons: &[Comparison], preamble: &str) -> String {
    let mut out = String::from("# The paper's stated correlations against ours\n\n");
    out.push_str(preamble);
    out.push_str(
        "\n\nEvery r the paper's Results section states as a number. \"paper vs CI\": where the \
         paper's figure lies against our 95 % interval. \"our best\": our highest r of that setup \
         and target among the analysed combinations.\n\n",
    );
    out.push_str("| setup | inputs | target | paper | ours | 95 % CI | paper vs CI | our best |\n");
    out.push_str("|---|---|---|---|---|---|---|---|\n");
    for c in comparisons {
        let s = &c.statement;
        let inputs = match (s.inputs, &c.ours) {
            (Some(inputs), _) => inputs.to_string(),
            (None, Some(ours)) => format!("(best: {})", ours.inputs),
            (None, None) => "(best)".to_string(),
        };
        let ours = c.ours.as_ref();
        let cell = |v: f64| format!("{v:.2}").replace('-', "−");
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            s.setup,
            inputs,
            s.target.label(),
            s.stated.text(),
            ours.map_or_else(|| "—".to_string(), |o| cell(o.r)),
            ours.and_then(|o| o.interval)
                .map_or_else(|| "—".to_string(), |(a, b)| format!("{} – {}", cell(a), cell(b))),
            c.placement().map_or("—", |p| p.label()),
            c.our_best.as_ref().map_or_else(|| "—".to_string(), |(inputs, r)| format!("{inputs} ({})", cell(*r))),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{paper_setups, InputCombination};
    use crate::model_data::LeftOut;

    #[test]
    fn every_statement_names_a_model_of_the_papers_grid() {
        let paper: Vec<String> = paper_setups().iter().map(Setup::name).collect();
        for s in STATEMENTS {
            assert!(paper.contains(&s.setup.to_string()), "{}", s.setup);
            if let Some(inputs) = s.inputs {
                let combination = InputCombination::parse(inputs).unwrap();
                assert!(crate::grid::paper_input_combinations().contains(&combination), "{inputs}");
            }
        }
    }

    fn summary(name: &str, r: f64, interval: Option<(f64, f64)>) -> ModelSummary {
        ModelSummary {
            key: ModelKey::parse(name).unwrap(),
            train_rows: 10,
            test_rows: 5,
            left_out: LeftOut::default(),
            r: Some(r),
            interval: interval.map(|(low, high)| learn::bootstrap::Interval {
                low,
                high,
                bias_correction_z0: 0.0,
                acceleration: 0.0,
                low_level: 0.025,
                high_level: 0.975,
            }),
            point: None,
            bootstrap_used: 100,
            jackknife_used: 100,
            problems: Vec::new(),
        }
    }

    #[test]
    fn ours_stand_beside_each_statement_with_the_papers_place_in_our_interval() {
        let summaries = vec![
            summary("PTT_LCA/ff+p/aPWV", 0.86, Some((0.83, 0.88))),
            summary("PTT_LCA/ff/aPWV", 0.77, Some((0.72, 0.80))),
            summary("PTT_LCA/ff/SV", 0.10, Some((0.02, 0.19))),
            summary("PTT_LCA/D/SV", 0.30, Some((0.26, 0.35))),
            summary("PTT_LCA-RCA/ff+p/aPWV", 0.77, Some((0.70, 0.79))),
            summary("PTT_LCA-RCA/ff/aPWV", 0.70, None),
        ];
        let comparisons = compare(&summaries);
        // Statements of a setup and target not analysed are left out; those of an analysed setup
        // and target stay, with or without their model.
        let setups: Vec<&str> = comparisons.iter().map(|c| c.statement.setup).collect();
        assert!(setups.iter().all(|s| *s == "PTT_LCA" || *s == "PTT_LCA-RCA"), "{setups:?}");
        let find = |setup: &str, inputs: Option<&str>, target: Target| {
            comparisons
                .iter()
                .find(|c| c.statement.setup == setup && c.statement.inputs == inputs && c.statement.target == target)
                .unwrap()
        };
        let ff_p = find("PTT_LCA", Some("ff+p"), APWV);
        assert_eq!(ff_p.placement(), Some(Placement::Above), "0.90 lies above 0.83–0.88");
        assert!((ff_p.difference().unwrap() - (0.86 - 0.90)).abs() < 1e-12);
        assert_eq!(ff_p.our_best, Some(("ff+p".to_string(), 0.86)));
        assert_eq!(find("PTT_LCA", Some("ff+p+DAT"), APWV).ours, None, "not analysed");
        assert_eq!(find("PTT_LCA", Some("ff"), SV).placement(), Some(Placement::Inside), "< 0.25 reached");
        assert_eq!(find("PTT_LCA", Some("D"), SV).placement(), Some(Placement::Below), "0.26–0.35 lies above < 0.25");
        let best = find("PTT_LCA-RCA", None, APWV);
        assert_eq!(best.ours.as_ref().unwrap().inputs, "ff+p");
        assert_eq!(best.placement(), Some(Placement::Inside), "0.70–0.79 overlaps 0.75–0.78");
        assert_eq!(best.difference(), None, "a range has no single figure");
        assert!(comparisons.iter().all(|c| c.statement.target != SBP), "no SBP model was analysed");
        assert_eq!(STATEMENTS[19].stated.text(), "0.735");
        assert_eq!(STATEMENTS[18].stated.text(), "0.94 (the highest)");
        let csv = comparison_csv(&comparisons);
        assert!(csv.starts_with(
            "setup,inputs,target,paper,paper_r,our_inputs,r,ci_lo,ci_hi,paper_vs_interval,our_best_inputs,our_best_r\n"
        ));
        assert!(csv.contains("\nPTT_LCA,ff+p,aPWV,0.90,0.9,ff+p,0.86,0.83,0.88,above,ff+p,0.86\n"), "{csv}");
        assert!(
            csv.contains("\nPTT_LCA-RCA,(best),aPWV,0.75–0.78 (at best),,ff+p,0.77,0.7,0.79,inside,ff+p,0.77\n"),
            "{csv}"
        );
        let markdown = comparison_markdown(&comparisons, "Dataset: test.");
        assert!(
            markdown.contains("| PTT_LCA | ff+p | aPWV | 0.90 | 0.86 | 0.83 – 0.88 | above | ff+p (0.86) |\n"),
            "{markdown}"
        );
        assert!(markdown.contains("| PTT_LCA-RCA | (best: ff+p) | aPWV | 0.75–0.78 (at best) | 0.77 |"), "{markdown}");
    }
}
