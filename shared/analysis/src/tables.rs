//! The paper's appendix tables: one per setup, a row per input combination (the 23, in order), a
//! column per target, each cell "r (CI low–high)"; and `tables.csv`, one line per model.
//!
//! Highlighting, per column as in the paper: the best single input and the best pair in bold, the
//! five best combinations overall in italics (bold italics when both). Ranks use the unrounded r.

use crate::grid::{Setup, Target};
use crate::summary::ModelSummary;

/// How a cell is marked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Highlight {
    /// The best single input or the best pair of its column.
    pub best_of_size: bool,
    /// Among the five best of its column.
    pub top_five: bool,
}

/// The highlights of one column: `values[i]` is row i's r (None when missing), `sizes[i]` its
/// number of inputs.
pub fn column_highlights(values: &[Option<f64>], sizes: &[usize]) -> Vec<Highlight> {
    let mut marks = vec![Highlight::default(); values.len()];
    let mut ranked: Vec<usize> = (0..values.len()).filter(|&i| values[i].is_some()).collect();
    ranked.sort_by(|&a, &b| values[b].unwrap().total_cmp(&values[a].unwrap()).then(a.cmp(&b)));
    for &i in ranked.iter().take(5) {
        marks[i].top_five = true;
    }
    for size in [1, 2] {
        if let Some(&best) = ranked.iter().find(|&&i| sizes[i] == size) {
            marks[best].best_of_size = true;
        }
    }
    marks
}

/// `tables.csv`: `setup,inputs,target,r,ci_lo,ci_hi`; empty cells where a value is missing.
pub fn tables_csv(summaries: &[ModelSummary]) -> String {
    use crate::csv_text::number;
    let rows = summaries.iter().map(|s| {
        [
            s.key.setup.name(),
            s.key.inputs.to_string(),
            s.key.target.label().to_string(),
            number(s.r),
            number(s.interval.map(|i| i.low)),
            number(s.interval.map(|i| i.high)),
        ]
    });
    crate::csv_text::to_string(["setup", "inputs", "target", "r", "ci_lo", "ci_hi"], rows)
}

/// One setup's table: its rows (combinations in grid order) × the four targets.
pub struct SetupTable<'a> {
    pub setup: Setup,
    pub rows: Vec<String>,
    /// `cells[row][target]`.
    pub cells: Vec<Vec<Option<&'a ModelSummary>>>,
    pub highlights: Vec<Vec<Highlight>>,
}

/// Groups summaries by setup (first appearance order) and marks each column.
pub fn setup_tables(summaries: &[ModelSummary]) -> Vec<SetupTable<'_>> {
    let mut setups: Vec<Setup> = Vec::new();
    for s in summaries {
        if !setups.contains(&s.key.setup) {
            setups.push(s.key.setup.clone());
        }
    }
    setups.into_iter().map(|setup| setup_table(setup, summaries)).collect()
}

fn setup_table(setup: Setup, summaries: &[ModelSummary]) -> SetupTable<'_> {
    let mine: Vec<&ModelSummary> = summaries.iter().filter(|s| s.key.setup == setup).collect();
    let mut combinations = Vec::new();
    for s in &mine {
        if !combinations.contains(&s.key.inputs) {
            combinations.push(s.key.inputs.clone());
        }
    }
    let cells: Vec<Vec<Option<&ModelSummary>>> = combinations
        .iter()
        .map(|c| {
            Target::ALL
                .iter()
                .map(|&t| mine.iter().copied().find(|s| &s.key.inputs == c && s.key.target == t))
                .collect()
        })
        .collect();
    let sizes: Vec<usize> = combinations.iter().map(|c| c.len()).collect();
    let mut highlights = vec![vec![Highlight::default(); Target::ALL.len()]; combinations.len()];
    for target in 0..Target::ALL.len() {
        let values: Vec<Option<f64>> = cells.iter().map(|row| row[target].and_then(|s| s.r)).collect();
        for (row, mark) in column_highlights(&values, &sizes).into_iter().enumerate() {
            highlights[row][target] = mark;
        }
    }
    SetupTable { setup, rows: combinations.iter().map(|c| c.to_string()).collect(), cells, highlights }
}

/// What a setup measures, in words.
pub fn setup_title(setup: &Setup) -> String {
    match setup {
        Setup::TransitTime { site } => {
            format!("{}: pulse transit times (from aortic-valve opening) at {site}", setup.name())
        }
        Setup::ArrivalTime { site } => format!("{}: pulse arrival times (from the R-wave) at {site}", setup.name()),
        Setup::Difference { pair } => {
            format!("{}: differences of arrival between the two sites of {pair}", setup.name())
        }
    }
}

/// The cell's text without markup: `0.94 (0.93–0.95)`, `0.94` without an interval, `–` missing.
pub fn cell_text(summary: Option<&ModelSummary>, dash: &str) -> String {
    match summary.and_then(|s| s.r.map(|r| (r, s.interval))) {
        None => "–".to_string(),
        Some((r, None)) => format!("{r:.2}"),
        Some((r, Some(i))) => format!("{r:.2} ({:.2}{dash}{:.2})", i.low, i.high),
    }
}

pub const HIGHLIGHT_LEGEND: &str =
    "Bold: the best single input and the best pair of the column; italics: the five best \
     of the column (bold italics: both). Intervals are 95 % BCa; – marks a model without a result.";

/// `tables.md`: one Markdown table per setup.
pub fn tables_markdown(summaries: &[ModelSummary], preamble: &str) -> String {
    let mut out = format!("# Pearson r of the predictions on the test set\n\n{preamble}\n\n{HIGHLIGHT_LEGEND}\n");
    for table in setup_tables(summaries) {
        out.push_str(&format!("\n## {}\n\n| Inputs |", setup_title(&table.setup)));
        for target in Target::ALL {
            out.push_str(&format!(" {} |", target.label()));
        }
        out.push_str("\n|---|---|---|---|---|\n");
        for (row, name) in table.rows.iter().enumerate() {
            out.push_str(&format!("| {} |", name.replace('+', " + ")));
            for target in 0..Target::ALL.len() {
                let text = cell_text(table.cells[row][target], "–");
                let mark = table.highlights[row][target];
                let wrapped = match (mark.best_of_size, mark.top_five) {
                    (true, true) => format!("***{text}***"),
                    (true, false) => format!("**{text}**"),
                    (false, true) => format!("*{text}*"),
                    (false, false) => text,
                };
                out.push_str(&format!(" {wrapped} |"));
            }
            out.push('\n');
        }
    }
    out
}

fn tex_escape(text: &str) -> String {
    text.replace('_', "\\_").replace('%', "\\%").replace('&', "\\&").replace('#', "\\#")
}

/// `tables.tex`: one `table` environment per setup (needs no package beyond LaTeX itself).
pub fn tables_tex(summaries: &[ModelSummary], preamble: &str) -> String {
    let mut out =
        format!("% Pearson r of the predictions on the test set. {}\n% {}\n", tex_escape(preamble), HIGHLIGHT_LEGEND);
    for table in setup_tables(summaries) {
        let name = table.setup.name();
        out.push_str(&format!(
            "\n\\begin{{table}}[!htb]\n  \\centering\n  \\caption{{{}}}\n  \\label{{tab:results_{}}}\n",
            tex_escape(&setup_title(&table.setup)),
            name
        ));
        out.push_str("  \\begin{tabular}{lllll}\n    \\hline\n    Inputs");
        for target in Target::ALL {
            out.push_str(&format!(" & {}", target.label()));
        }
        out.push_str(" \\\\\n    \\hline\n");
        for (row, inputs) in table.rows.iter().enumerate() {
            out.push_str(&format!("    {}", inputs.replace('+', " + ")));
            for target in 0..Target::ALL.len() {
                let text = cell_text(table.cells[row][target], "--").replace('–', "--");
                let mark = table.highlights[row][target];
                let wrapped = match (mark.best_of_size, mark.top_five) {
                    (true, true) => format!("\\textbf{{\\emph{{{text}}}}}"),
                    (true, false) => format!("\\textbf{{{text}}}"),
                    (false, true) => format!("\\emph{{{text}}}"),
                    (false, false) => text,
                };
                out.push_str(&format!(" & {wrapped}"));
            }
            out.push_str(" \\\\\n");
        }
        out.push_str("    \\hline\n  \\end{tabular}\n\\end{table}\n");
    }
    out
}
