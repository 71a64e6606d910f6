//! The paper's figures: predicted versus true on the test set for the combinations it plots
//! (Figs. 6–9 and A1–A8, six panels each), and the histograms of the accepted training database
//! (Fig. 5: HR, SV, CO, aPWV, MBP, PP, DBP, SBP).

use crate::dataset::{Dataset, Split};
use crate::grid::{InputCombination, Setup, Target};
use crate::layout;
use crate::runner::PlannedModel;
use crate::summary::ModelSummary;
use crate::svg::{figure_svg, Panel, PanelContent};

/// One predicted-versus-true figure of the paper: a setup, a target and its six combinations.
#[derive(Clone, Debug, PartialEq)]
pub struct PredictionFigure {
    /// File stem, e.g. `aPWV_PTT_LCA` (the paper's label without `fig:`).
    pub name: String,
    pub setup: Setup,
    pub target: Target,
    pub combinations: Vec<InputCombination>,
}

/// The prediction figures of the paper, in its order (labels `fig:PTT_LCA_PWV` … `fig:PTT_LCA_SV`).
/// Fig. A3's caption says LCA but its label and its companion A2 say LRad: LRad is used.
pub fn paper_prediction_figures() -> Vec<PredictionFigure> {
    use Target::*;
    let table: [(&str, Setup, Target, [&str; 6]); 10] = [
        (
            "aPWV_PTT_LCA",
            Setup::TransitTime { site: "LCA" },
            AorticPulseWaveVelocity,
            ["ff", "p", "D", "DAT", "ff+p", "ff+p+DAT"],
        ),
        (
            "DBP_PTT_LCA",
            Setup::TransitTime { site: "LCA" },
            DiastolicPressure,
            ["HR", "ff", "p", "DAT", "ff+HR", "ff+p+D+DAT"],
        ),
        (
            "SBP_PTT_LCA",
            Setup::TransitTime { site: "LCA" },
            SystolicPressure,
            ["HR", "ff", "p", "D", "ff+HR", "ff+D+DAT"],
        ),
        (
            "aPWV_PAT_LCA",
            Setup::ArrivalTime { site: "LCA" },
            AorticPulseWaveVelocity,
            ["ff", "p", "D", "DAT", "ff+p", "ff+p+D+HR"],
        ),
        (
            "aPWV_PTT_LCA-Fem",
            Setup::Difference { pair: "LCA-Fem" },
            AorticPulseWaveVelocity,
            ["ff", "p", "D", "DAT", "ff+D", "ff+p+D+HR"],
        ),
        (
            "DBP_PTT_LRad",
            Setup::TransitTime { site: "LRad" },
            DiastolicPressure,
            ["HR", "ff", "p", "DAT", "ff+HR", "ff+p+D+DAT"],
        ),
        (
            "SBP_PTT_LRad",
            Setup::TransitTime { site: "LRad" },
            SystolicPressure,
            ["HR", "ff", "p", "D", "ff+HR", "ff+D+DAT"],
        ),
        (
            "DBP_PAT_LCA",
            Setup::ArrivalTime { site: "LCA" },
            DiastolicPressure,
            ["HR", "ff", "p", "DAT", "ff+HR", "ff+D+DAT"],
        ),
        (
            "SBP_PAT_LCA",
            Setup::ArrivalTime { site: "LCA" },
            SystolicPressure,
            ["HR", "ff", "p", "D", "ff+HR", "ff+p+D+HR"],
        ),
        ("SV_PTT_LCA", Setup::TransitTime { site: "LCA" }, StrokeVolume, ["HR", "ff", "p", "D", "DAT", "ff+p+D+HR"]),
    ];
    table
        .into_iter()
        .map(|(name, setup, target, combinations)| PredictionFigure {
            name: name.to_string(),
            setup,
            target,
            combinations: combinations
                .iter()
                .map(|c| InputCombination::parse(c).expect("a paper combination"))
                .collect(),
        })
        .collect()
}

/// The true test values of a model, in the order of its test predictions.
fn test_truth(dataset: &Dataset, summary: &ModelSummary, rows: &[usize]) -> Vec<f64> {
    let column = dataset.column(summary.key.target.column()).unwrap_or(&[]);
    rows.iter().filter_map(|&row| column.get(row).copied().flatten()).collect()
}

/// A prediction figure's SVG, or `None` when none of its models has a point fit yet.
pub fn prediction_figure_svg(
    figure: &PredictionFigure,
    dataset: &Dataset,
    models: &[PlannedModel],
    summaries: &[ModelSummary],
) -> Option<String> {
    let rows_of = |summary: &ModelSummary| {
        models.iter().find(|m| m.key == summary.key).map_or(Vec::new(), |m| m.data.test_rows.clone())
    };
    let unit = figure.target.unit();
    let mut any = false;
    let panels: Vec<Panel> = figure
        .combinations
        .iter()
        .map(|combination| {
            let found = summaries
                .iter()
                .find(|s| s.key.setup == figure.setup && s.key.target == figure.target && &s.key.inputs == combination);
            let (x, y, title) = match found.and_then(|s| Some((s, s.point.as_ref()?, s.r?))) {
                Some((summary, point, r)) => {
                    any = true;
                    let truth = test_truth(dataset, summary, &rows_of(summary));
                    (
                        truth,
                        point.test_predictions.clone(),
                        format!("{}: r = {r:.2}", combination.to_string().replace('+', " + ")),
                    )
                }
                None => (Vec::new(), Vec::new(), format!("{}: no result", combination)),
            };
            Panel {
                title,
                x_label: format!("true {} ({unit})", figure.target.label()),
                y_label: format!("predicted {} ({unit})", figure.target.label()),
                content: PanelContent::Scatter { x, y },
            }
        })
        .collect();
    let heading = format!("{} predicted from {} (test set)", figure.target.label(), figure.setup.name());
    any.then(|| figure_svg(&panels, 3, &heading))
}

/// Fig. 5: distributions of the accepted training subjects. CO = HR·SV; MBP is the dataset's
/// `mbp_mmhg` column when present, else DBP + (SBP − DBP)/3 (the usual estimate; the dataset
/// layout carries no mean aortic pressure); PP = SBP − DBP.
pub fn histogram_figure_svg(dataset: &Dataset) -> String {
    let rows: Vec<usize> =
        (0..dataset.rows()).filter(|&r| dataset.accepted(r) && dataset.split(r) == Split::Train).collect();
    let values = |name: &str| -> Vec<Option<f64>> {
        let column = dataset.column(name);
        rows.iter().map(|&r| column.and_then(|c| c[r])).collect()
    };
    let (hr, sv, apwv, dbp, sbp) = (
        values(layout::HEART_RATE),
        values(Target::StrokeVolume.column()),
        values(Target::AorticPulseWaveVelocity.column()),
        values(Target::DiastolicPressure.column()),
        values(Target::SystolicPressure.column()),
    );
    let combine = |a: &[Option<f64>], b: &[Option<f64>], f: &dyn Fn(f64, f64) -> f64| -> Vec<Option<f64>> {
        a.iter().zip(b).map(|(a, b)| Some(f((*a)?, (*b)?))).collect()
    };
    let co = combine(&hr, &sv, &|hr, sv| hr * sv / 1000.0);
    let pp = combine(&sbp, &dbp, &|s, d| s - d);
    let mbp = match dataset.column(layout::AORTIC_MEAN_PRESSURE) {
        Some(_) => values(layout::AORTIC_MEAN_PRESSURE),
        None => combine(&dbp, &sbp, &|d, s| d + (s - d) / 3.0),
    };
    let metrics: [(&str, &str, Vec<Option<f64>>); 8] = [
        ("HR", "1/min", hr),
        ("SV", "mL", sv),
        ("CO", "L/min", co),
        ("aPWV", "m/s", apwv),
        ("MBP", "mmHg", mbp),
        ("PP", "mmHg", pp),
        ("DBP", "mmHg", dbp),
        ("SBP", "mmHg", sbp),
    ];
    let panels: Vec<Panel> = metrics
        .into_iter()
        .map(|(name, unit, values)| {
            let present: Vec<f64> = values.into_iter().flatten().collect();
            let mean = present.iter().sum::<f64>() / present.len().max(1) as f64;
            Panel {
                title: format!("{name}: mean {mean:.2} {unit}"),
                x_label: format!("{name} ({unit})"),
                y_label: "subjects".to_string(),
                content: PanelContent::Histogram { values: present, bins: 25 },
            }
        })
        .collect();
    figure_svg(&panels, 4, &format!("Accepted training subjects (n = {})", rows.len()))
}
