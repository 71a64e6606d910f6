//! Every file of the output folder except the model files and the results log (which the caller
//! writes as fits finish): `tables.csv`, `tables.md`, `tables.tex`, `paper_comparison.csv|md`
//! (when a setup the paper's text speaks of was analysed), `peak_fiducial.csv`,
//! `notch_pulse_length.csv`, `figures/*.svg|png` and `report.html`, as (relative path, bytes)
//! for the caller to write.

use crate::dataset::Dataset;
use crate::figures::{histogram_figure_svg, paper_prediction_figures, prediction_figure_svg};
use crate::grid::ModelKey;
use crate::png::{svg_to_png, PngError};
use crate::report::{describe_options, report_html, ReportContext};
use crate::runner::PlannedModel;
use crate::summary::ModelSummary;
use crate::tables::{tables_csv, tables_markdown, tables_tex};

/// One file to write, relative to the output folder.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputFile {
    pub path: String,
    pub bytes: Vec<u8>,
}

/// Where a model's fitted predictor goes: `models/PTT_LCA/ff+p__aPWV.json`.
pub fn model_file_path(key: &ModelKey) -> String {
    format!("models/{}/{}__{}.json", key.setup.name(), key.inputs, key.target.label())
}

/// The figures as (file stem, caption, SVG): Fig. 5's histograms, then every prediction figure
/// of the paper whose setup was analysed.
pub fn figures(
    dataset: &Dataset,
    models: &[PlannedModel],
    summaries: &[ModelSummary],
) -> Vec<(String, String, String)> {
    let mut out = vec![(
        "histograms".to_string(),
        "Distributions of the accepted training subjects (the paper's Fig. 5)".to_string(),
        histogram_figure_svg(dataset),
    )];
    for figure in paper_prediction_figures() {
        if let Some(svg) = prediction_figure_svg(&figure, dataset, models, summaries) {
            let caption = format!(
                "{} predicted from {} versus the truth on the test set, for the combinations the paper plots",
                figure.target.label(),
                figure.setup.name()
            );
            out.push((format!("predicted_{}", figure.name), caption, svg));
        }
    }
    out
}

/// All files, rendered from the summaries.
pub fn render_outputs(
    context: &ReportContext,
    dataset: &Dataset,
    models: &[PlannedModel],
    summaries: &[ModelSummary],
) -> Result<Vec<OutputFile>, PngError> {
    let preamble = describe_options(&context.options)
        .into_iter()
        .map(|(name, value)| format!("{name}: {value}"))
        .collect::<Vec<_>>()
        .join("; ");
    let preamble = format!("Dataset: {}. {preamble}.", context.dataset_source);
    let mut files = vec![
        OutputFile { path: "tables.csv".into(), bytes: tables_csv(summaries).into_bytes() },
        OutputFile { path: "tables.md".into(), bytes: tables_markdown(summaries, &preamble).into_bytes() },
        OutputFile { path: "tables.tex".into(), bytes: tables_tex(summaries, &preamble).into_bytes() },
    ];
    let comparisons = crate::paper_statements::compare(summaries);
    if !comparisons.is_empty() {
        let csv = crate::paper_statements::comparison_csv(&comparisons);
        let markdown = crate::paper_statements::comparison_markdown(&comparisons, &preamble);
        files.push(OutputFile { path: "paper_comparison.csv".into(), bytes: csv.into_bytes() });
        files.push(OutputFile { path: "paper_comparison.md".into(), bytes: markdown.into_bytes() });
    }
    let notch = crate::diagnostics::notch_pulse_length(dataset);
    if !notch.is_empty() {
        let bytes = crate::diagnostics::notch_pulse_length_csv(&notch).into_bytes();
        files.push(OutputFile { path: "notch_pulse_length.csv".into(), bytes });
    }
    let peak = crate::diagnostics::peak_fiducial(dataset);
    if let Some(diagnostics) = &peak {
        let bytes = crate::diagnostics::peak_fiducial_csv(diagnostics).into_bytes();
        files.push(OutputFile { path: "peak_fiducial.csv".into(), bytes });
    }
    let figures = figures(dataset, models, summaries);
    for (stem, _, svg) in &figures {
        files.push(OutputFile { path: format!("figures/{stem}.png"), bytes: svg_to_png(svg)? });
        files.push(OutputFile { path: format!("figures/{stem}.svg"), bytes: svg.clone().into_bytes() });
    }
    let inlined: Vec<(String, String)> = figures.into_iter().map(|(_, caption, svg)| (caption, svg)).collect();
    files.push(OutputFile {
        path: "report.html".into(),
        bytes: report_html(context, dataset, summaries, peak.as_deref(), &inlined).into_bytes(),
    });
    Ok(files)
}
