//! The tables rendered from a small fixed set of results (golden text): the layout, the number
//! format and the highlighting — best single input and best pair in bold, the five best in italics.

use analysis::grid::{InputCombination, ModelKey, Setup, Target};
use analysis::model_data::LeftOut;
use analysis::summary::ModelSummary;
use analysis::tables::{column_highlights, tables_csv, tables_markdown, tables_tex, Highlight, HIGHLIGHT_LEGEND};
use learn::bootstrap::Interval;

fn summary(inputs: &str, target: Target, r: Option<f64>, interval: Option<(f64, f64)>) -> ModelSummary {
    ModelSummary {
        key: ModelKey {
            setup: Setup::TransitTime { site: "LCA" },
            inputs: InputCombination::parse(inputs).unwrap(),
            target,
        },
        train_rows: 100,
        test_rows: 50,
        left_out: LeftOut::default(),
        r,
        interval: interval.map(|(low, high)| Interval {
            low,
            high,
            bias_correction_z0: 0.0,
            acceleration: 0.0,
            low_level: 0.025,
            high_level: 0.975,
        }),
        point: None,
        bootstrap_used: 0,
        jackknife_used: 0,
        problems: Vec::new(),
    }
}

fn fixed_results() -> Vec<ModelSummary> {
    use Target::*;
    vec![
        summary("ff", AorticPulseWaveVelocity, Some(0.74), Some((0.71, 0.77))),
        summary("ff", DiastolicPressure, Some(0.33), Some((0.28, 0.38))),
        summary("p", AorticPulseWaveVelocity, Some(0.31), None),
        summary("p", DiastolicPressure, None, None),
        summary("D", AorticPulseWaveVelocity, Some(0.70), None),
        summary("DAT", AorticPulseWaveVelocity, Some(0.20), None),
        summary("ff+p", AorticPulseWaveVelocity, Some(0.90), None),
        summary("ff+D", AorticPulseWaveVelocity, Some(0.80), None),
        summary("ff+p+DAT", AorticPulseWaveVelocity, Some(0.94), None),
        summary("ff+p+D+DAT", AorticPulseWaveVelocity, Some(0.93), Some((0.92, 0.95))),
    ]
}

#[test]
fn markdown_tables_match_the_golden_text() {
    let expected = format!(
        "# Pearson r of the predictions on the test set\n\nfixed results\n\n{HIGHLIGHT_LEGEND}\n\n\
## PTT_LCA: pulse transit times (from aortic-valve opening) at LCA\n\n\
| Inputs | aPWV | DBP | SBP | SV |\n\
|---|---|---|---|---|\n\
| ff | ***0.74 (0.71–0.77)*** | ***0.33 (0.28–0.38)*** | – | – |\n\
| p | 0.31 | – | – | – |\n\
| D | 0.70 | – | – | – |\n\
| DAT | 0.20 | – | – | – |\n\
| ff + p | ***0.90*** | – | – | – |\n\
| ff + D | *0.80* | – | – | – |\n\
| ff + p + DAT | *0.94* | – | – | – |\n\
| ff + p + D + DAT | *0.93 (0.92–0.95)* | – | – | – |\n"
    );
    assert_eq!(tables_markdown(&fixed_results(), "fixed results"), expected);
}

#[test]
fn tex_and_csv_tables_match_the_golden_text() {
    let tex = tables_tex(&fixed_results(), "fixed results");
    assert!(tex.contains(
        "\\caption{PTT\\_LCA: pulse transit times (from aortic-valve opening) at LCA}\n  \\label{tab:results_PTT_LCA}"
    ));
    assert!(tex.contains("    Inputs & aPWV & DBP & SBP & SV \\\\\n"));
    assert!(tex.contains(
        "    ff & \\textbf{\\emph{0.74 (0.71--0.77)}} & \\textbf{\\emph{0.33 (0.28--0.38)}} & -- & -- \\\\\n"
    ));
    assert!(tex.contains("    ff + D & \\emph{0.80} & -- & -- & -- \\\\\n"));
    assert!(tex.contains("    D & 0.70 & -- & -- & -- \\\\\n"));
    let csv = tables_csv(&fixed_results());
    assert!(csv.starts_with(
        "setup,inputs,target,r,ci_lo,ci_hi\nPTT_LCA,ff,aPWV,0.74,0.71,0.77\nPTT_LCA,ff,DBP,0.33,0.28,0.38\n"
    ));
    assert!(csv.contains("\nPTT_LCA,p,aPWV,0.31,,\nPTT_LCA,p,DBP,,,\n"));
}

#[test]
fn highlights_rank_unrounded_values_and_skip_missing_ones() {
    let values = [Some(0.801), Some(0.804), None, Some(0.5), Some(0.9), Some(0.2), Some(0.1), Some(0.3)];
    let sizes = [1, 1, 1, 2, 2, 3, 3, 4];
    let marks = column_highlights(&values, &sizes);
    let bold: Vec<usize> = (0..8).filter(|&i| marks[i].best_of_size).collect();
    let italic: Vec<usize> = (0..8).filter(|&i| marks[i].top_five).collect();
    assert_eq!(bold, [1, 4], "0.804 beats 0.801 although both print as 0.80");
    assert_eq!(italic, [0, 1, 3, 4, 7]);
    assert_eq!(column_highlights(&[None], &[1]), [Highlight::default()]);
}
