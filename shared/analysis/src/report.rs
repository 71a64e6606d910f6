//! `report.html`: one self-contained page (no scripts, no external files) with the options used,
//! the dataset's counts and the rows each model left out, the tables, and every figure inlined as
//! SVG.

use crate::dataset::{Dataset, Split};
use crate::diagnostics::PeakDiagnostic;
use crate::runner::{EvaluationOptions, JackknifeChoice};
use crate::summary::ModelSummary;
use crate::tables::{cell_text, setup_tables, setup_title, HIGHLIGHT_LEGEND};
use learn::bootstrap::QuantileRule;
use std::collections::BTreeMap;
use std::fmt::Write;

/// What the page says about how it was made.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportContext {
    /// Where the dataset came from (a file name or the farm database).
    pub dataset_source: String,
    pub threads: usize,
    pub options: EvaluationOptions,
}

/// The options in words, for the report and the tables' preamble.
pub fn describe_options(options: &EvaluationOptions) -> Vec<(String, String)> {
    let jackknife = match options.jackknife {
        JackknifeChoice::Full => "full (every training row left out once)".to_string(),
        JackknifeChoice::Partial { reps, corrected: false } => {
            format!("partial, {reps} random leave-one-out fits, raw acceleration (as the paper)")
        }
        JackknifeChoice::Partial { reps, corrected: true } => {
            format!("partial, {reps} random leave-one-out fits, acceleration scaled by √(k/n)")
        }
    };
    let rule = match options.quantile_rule {
        QuantileRule::MatlabType5 => "MATLAB prctile (Hyndman–Fan type 5)",
        QuantileRule::ScipyType7 => "scipy/NumPy (Hyndman–Fan type 7)",
    };
    vec![
        ("bootstrap reps B".into(), options.bootstrap_reps.to_string()),
        ("interval".into(), format!("{:.0} % BCa", options.level * 100.0)),
        ("jackknife".into(), jackknife),
        ("quantile rule".into(), rule.into()),
        ("study seed".into(), options.study_seed.to_string()),
        ("reps warm-started at the point fit's θ̂".into(), options.warm_start_replicates.to_string()),
        (
            "replicate fits".into(),
            match options.replicate_fits {
                crate::runner::ReplicateFits::Refit => "refit: each rep estimates its own θ (as the paper)".into(),
                crate::runner::ReplicateFits::FixedHyperparameters => {
                    "fixed hyperparameters: each rep keeps its point fit's θ̂ and refits β only".into()
                }
            },
        ),
        ("active set size".into(), options.fit.active_set_size.to_string()),
        ("exact prediction limit".into(), options.fit.exact_prediction_limit.to_string()),
        ("max iterations".into(), options.fit.max_iterations.to_string()),
    ]
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn dataset_counts(dataset: &Dataset) -> String {
    let count = |split: Split, accepted: bool| {
        (0..dataset.rows()).filter(|&r| dataset.split(r) == split && dataset.accepted(r) == accepted).count()
    };
    let mut out = String::from("<table><tr><th></th><th>accepted</th><th>not accepted (left out)</th></tr>");
    for split in [Split::Train, Split::Test] {
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            split.label(),
            count(split, true),
            count(split, false)
        );
    }
    out.push_str("</table>");
    let mut missing = String::new();
    for name in dataset.columns() {
        let column = dataset.column(name).unwrap_or(&[]);
        let absent = (0..dataset.rows()).filter(|&r| dataset.accepted(r) && column[r].is_none()).count();
        if absent > 0 {
            let _ = write!(missing, "<tr><td><code>{}</code></td><td>{absent}</td></tr>", escape(name));
        }
    }
    if missing.is_empty() {
        out.push_str("<p>No accepted subject lacks a value.</p>");
    } else {
        let _ = write!(out, "<p>Accepted subjects lacking a value (left out of every model that uses the column):</p><table><tr><th>column</th><th>subjects</th></tr>{missing}</table>");
    }
    out
}

fn left_out_table(summaries: &[ModelSummary]) -> String {
    let mut out = String::from(
        "<details><summary>Rows used and left out, per model</summary><table><tr><th>model</th><th>train rows</th>\
         <th>test rows</th><th>not accepted</th><th>train rows missing a value</th><th>test rows missing a value</th></tr>",
    );
    for s in summaries {
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&s.key.name()),
            s.train_rows,
            s.test_rows,
            s.left_out.not_accepted,
            s.left_out.missing_train,
            s.left_out.missing_test
        );
    }
    out.push_str("</table></details>");
    out
}

fn html_tables(summaries: &[ModelSummary]) -> String {
    let mut out = format!("<p>{}</p>", escape(HIGHLIGHT_LEGEND));
    for table in setup_tables(summaries) {
        let _ = write!(out, "<h3>{}</h3><table><tr><th>inputs</th>", escape(&setup_title(&table.setup)));
        for target in crate::grid::Target::ALL {
            let _ = write!(out, "<th>{}</th>", target.label());
        }
        out.push_str("</tr>");
        for (row, name) in table.rows.iter().enumerate() {
            let _ = write!(out, "<tr><td>{}</td>", escape(&name.replace('+', " + ")));
            for (cell, mark) in table.cells[row].iter().zip(&table.highlights[row]) {
                let mut text = escape(&cell_text(*cell, "–"));
                if mark.top_five {
                    text = format!("<em>{text}</em>");
                }
                if mark.best_of_size {
                    text = format!("<strong>{text}</strong>");
                }
                let _ = write!(out, "<td>{text}</td>");
            }
            out.push_str("</tr>");
        }
        out.push_str("</table>");
    }
    out
}

/// What kind of problem a summary's message is: its leading count dropped, then the text up to
/// its first colon (the second, after `interval:`), so "point fit failed: …", "interval: BCa
/// interval undefined: …" and "3 bootstrap fit(s) failed …" each count as one kind.
fn problem_kind(message: &str) -> String {
    let text = message.trim_start_matches(|c: char| c.is_ascii_digit()).trim_start();
    let mut parts = text.splitn(3, ':');
    let first = parts.next().unwrap_or("").trim();
    match (first, parts.next()) {
        ("interval", Some(second)) => format!("interval: {}", second.trim()),
        _ => first.to_string(),
    }
}

/// The problems summarised by kind, with counts, each kind's models and messages expandable.
fn problems(summaries: &[ModelSummary]) -> String {
    let mut kinds: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for s in summaries {
        for p in &s.problems {
            kinds.entry(problem_kind(p)).or_default().push(format!(
                "<li>{}: {}</li>",
                escape(&s.key.name()),
                escape(p)
            ));
        }
    }
    if kinds.is_empty() {
        return "<p>Every fit succeeded and every interval was formed.</p>".to_string();
    }
    let models = summaries.iter().filter(|s| !s.problems.is_empty()).count();
    let mut out = format!(
        "<p>{models} of {} models have a problem; {} problems of {} kinds. Each kind opens to its models.</p>",
        summaries.len(),
        kinds.values().map(Vec::len).sum::<usize>(),
        kinds.len()
    );
    out.push_str("<table><tr><th>kind</th><th>problems</th></tr>");
    for (kind, lines) in &kinds {
        let _ = write!(out, "<tr><td>{}</td><td>{}</td></tr>", escape(kind), lines.len());
    }
    out.push_str("</table>");
    for (kind, lines) in &kinds {
        let _ = write!(
            out,
            "<details class=\"problem-kind\"><summary>{} ({})</summary><ul>{}</ul></details>",
            escape(kind),
            lines.len(),
            lines.join("")
        );
    }
    out
}

/// The peak-fiducial diagnostic (`crate::diagnostics`), when the dataset has β.
fn peak_section(diagnostics: Option<&[PeakDiagnostic]>) -> String {
    let Some(diagnostics) = diagnostics else { return String::new() };
    let cell = |r: Option<f64>| r.map_or("–".to_string(), |r| format!("{r:.2}"));
    let mut out = String::from(
        "\n<h2>Diagnostics: the peak fiducial</h2><p>PTT_p is bimodal (an early and a late systolic maximum). \
         Accepted subjects of both splits, split at each site by the foot-to-peak time (two-means); r with \
         the sampled aortic stiffening β within each group and over all (also peak_fiducial.csv).</p>\
         <table><tr><th>site</th><th>group</th><th>n</th><th>foot to peak (ms)</th><th>r(PTT_p, β)</th><th>r(PTT_ff, β)</th></tr>",
    );
    for d in diagnostics {
        for g in &d.groups {
            let _ = write!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.0}–{:.0}</td><td>{}</td><td>{}</td></tr>",
                d.site,
                g.name,
                g.subjects,
                g.foot_to_peak_ms.0,
                g.foot_to_peak_ms.1,
                cell(g.r_peak_beta),
                cell(g.r_foot_beta)
            );
        }
    }
    out.push_str("</table>");
    out
}

/// The page. `peak` is the dataset's peak-fiducial diagnostic; `figures` are (caption, SVG
/// text) pairs, inlined in order.
pub fn report_html(
    context: &ReportContext,
    dataset: &Dataset,
    summaries: &[ModelSummary],
    peak: Option<&[PeakDiagnostic]>,
    figures: &[(String, String)],
) -> String {
    let mut out = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>pulsefarm analysis</title><style>\
         body{font-family:'DejaVu Sans',sans-serif;margin:2em;max-width:1300px}table{border-collapse:collapse;margin:0.5em 0}\
         td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}th{background:#eee}figure{margin:1em 0}\
         figure svg{max-width:100%;height:auto}</style></head><body>\n<h1>Predicting aPWV, DBP, SBP and SV from pulse timings</h1>\n",
    );
    // Results first (the tables, then the figures); then what they rest on: the subjects, the
    // options, the diagnostics and the problems, summarised by kind.
    let _ = write!(
        out,
        "<p>Dataset: {} · {} models · {}</p>",
        escape(&context.dataset_source),
        summaries.len(),
        if summaries.iter().any(|s| !s.problems.is_empty()) {
            "some models have problems: see <a href=\"#problems\">Problems</a>"
        } else {
            "every fit succeeded"
        }
    );
    out.push_str("\n<h2>Tables: Pearson r on the test set</h2>");
    out.push_str(&html_tables(summaries));
    out.push_str("\n<h2>Figures</h2>");
    for (caption, svg) in figures {
        let svg = svg.trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
        let _ = writeln!(out, "<figure>{svg}<figcaption>{}</figcaption></figure>", escape(caption));
    }
    out.push_str("\n<h2>Subjects</h2>");
    out.push_str(&dataset_counts(dataset));
    out.push_str(&left_out_table(summaries));
    let _ =
        write!(out, "\n<h2>Options</h2><table><tr><td>dataset</td><td>{}</td></tr>", escape(&context.dataset_source));
    let _ = write!(out, "<tr><td>worker threads</td><td>{}</td></tr>", context.threads);
    for (name, value) in describe_options(&context.options) {
        let _ = write!(out, "<tr><td>{}</td><td>{}</td></tr>", escape(&name), escape(&value));
    }
    out.push_str("</table>");
    out.push_str(&peak_section(peak));
    out.push_str("\n<h2 id=\"problems\">Problems</h2>");
    out.push_str(&problems(summaries));
    out.push_str("</body></html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::problem_kind;

    #[test]
    fn problems_are_grouped_by_their_kind_not_their_details() {
        assert_eq!(problem_kind("point fit failed: the Cholesky factor of K is not positive"), "point fit failed");
        assert_eq!(
            problem_kind("interval: BCa interval undefined: all 3 replicates lie on one side of the estimate 0.86"),
            "interval: BCa interval undefined"
        );
        assert_eq!(
            problem_kind("12 bootstrap fit(s) failed and were left out of the interval"),
            "bootstrap fit(s) failed and were left out of the interval"
        );
        assert_eq!(problem_kind("3 jackknife fit(s) failed"), problem_kind("40 jackknife fit(s) failed"));
    }
}
