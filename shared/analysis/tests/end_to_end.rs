//! The whole analysis on a small synthetic dataset, through the same library calls the
//! coordinator's `analyze` makes: the CSV text in, every output file out, and each one checked to
//! parse (tables.csv numbers, Markdown and TeX tables, SVG and PNG figures, the report, the model
//! files, which also predict through `predict_csv` exactly as in the run).

mod common;

use analysis::grid::{grid, Setup};
use analysis::outputs::{model_file_path, render_outputs, OutputFile};
use analysis::report::ReportContext;
use analysis::runner::{plan, run, EvaluationOptions, JackknifeChoice};
use analysis::summary::summarise;
use analysis::Dataset;
use common::synthetic_dataset;
use resvg::{tiny_skia, usvg};
use std::collections::BTreeMap;

fn file<'a>(files: &'a [OutputFile], path: &str) -> &'a str {
    let found = files.iter().find(|f| f.path == path).unwrap_or_else(|| panic!("{path} was not written"));
    std::str::from_utf8(&found.bytes).unwrap()
}

#[test]
fn analyze_writes_every_output_and_each_parses() {
    let csv = synthetic_dataset(36, 18, 7, 21).to_csv();
    let dataset = Dataset::from_csv(&csv).unwrap();
    let setups = [Setup::TransitTime { site: "LCA" }];
    let models = plan(&dataset, &grid(&setups)).unwrap();
    let options = EvaluationOptions {
        bootstrap_reps: 12,
        jackknife: JackknifeChoice::Partial { reps: 4, corrected: true },
        ..EvaluationOptions::default()
    };
    let mut model_files = BTreeMap::new();
    let records = run(&dataset, &models, &options, 2, Vec::new(), &mut |_, _| {}, &mut |done| {
        if let Some(model) = &done.model_file {
            model_files.insert(done.record.model.clone(), serde_json::to_string(model).unwrap());
        }
        Ok(())
    })
    .unwrap();
    let summaries = summarise(&models, &records, &options);
    let with_interval = summaries.iter().filter(|s| s.interval.is_some()).count();
    assert!(with_interval >= 70, "only {with_interval} of 92 models have an interval at B = 12");
    assert!(
        summaries.iter().all(|s| s.interval.is_some() || !s.problems.is_empty()),
        "a missing interval is explained"
    );
    let context = ReportContext { dataset_source: "synthetic.csv".into(), threads: 2, options: options.clone() };
    let files = render_outputs(&context, &dataset, &models, &summaries).unwrap();

    let table = file(&files, "tables.csv");
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines[0], "setup,inputs,target,r,ci_lo,ci_hi");
    assert_eq!(lines.len(), 1 + 23 * 4);
    for line in &lines[1..] {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!((fields.len(), fields[0]), (6, "PTT_LCA"), "{line}");
        let r: f64 = fields[3].parse().unwrap_or_else(|_| panic!("{line}"));
        assert!((-1.0..=1.0).contains(&r), "{line}");
        for number in fields[4..].iter().filter(|f| !f.is_empty()) {
            let value: f64 = number.parse().unwrap_or_else(|_| panic!("{line}"));
            assert!((-1.0..=1.0).contains(&value), "{line}");
        }
    }
    let markdown = file(&files, "tables.md");
    assert_eq!(markdown.lines().filter(|l| l.starts_with("| ")).count(), 1 + 23, "header and 23 rows");
    // The 18 statements of the paper's text about PTT_LCA, each with our r from tables.csv.
    let comparison = file(&files, "paper_comparison.csv");
    let comparison: Vec<&str> = comparison.lines().collect();
    assert_eq!(comparison.len(), 1 + 18, "{comparison:?}");
    for line in &comparison[1..] {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields[0], "PTT_LCA", "{line}");
        let in_tables = format!("PTT_LCA,{},{},{}", fields[1], fields[2], fields[6]);
        assert!(lines.iter().any(|l| l.starts_with(&in_tables)), "{line} is not tables.csv's r");
    }
    assert!(file(&files, "paper_comparison.md").contains("| PTT_LCA | ff+p | aPWV | 0.90 |"));
    let tex = file(&files, "tables.tex");
    assert_eq!(tex.matches("\\begin{table}").count(), tex.matches("\\end{table}").count());
    assert_eq!(tex.matches(" \\\\\n").count(), 1 + 23);

    let svgs: Vec<&OutputFile> = files.iter().filter(|f| f.path.ends_with(".svg")).collect();
    assert_eq!(svgs.len(), 1 + 4, "the histograms and the paper's four PTT_LCA figures (aPWV, DBP, SBP, SV)");
    for svg in &svgs {
        let text = std::str::from_utf8(&svg.bytes).unwrap();
        let tree =
            usvg::Tree::from_str(text, &usvg::Options::default()).unwrap_or_else(|e| panic!("{}: {e}", svg.path));
        let png_path = svg.path.replace(".svg", ".png");
        let png = files.iter().find(|f| f.path == png_path).unwrap();
        let pixmap = tiny_skia::Pixmap::decode_png(&png.bytes).unwrap();
        assert_eq!(pixmap.width(), (tree.size().width() * analysis::png::PNG_SCALE) as u32);
    }
    let report = file(&files, "report.html");
    assert!(report.starts_with("<!DOCTYPE html>") && report.trim_end().ends_with("</html>"));
    assert_eq!(report.matches("<svg").count(), svgs.len());
    assert!(report.contains("not accepted") && report.contains("synthetic.csv"));
    // Results first: the tables, then the figures, then subjects, options and problems.
    let at = |text: &str| report.find(text).unwrap_or_else(|| panic!("{text} not in the report"));
    assert!(at("<h2>Tables") < at("<h2>Figures") && at("<h2>Figures") < at("<h2>Subjects"));
    assert!(at("<h2>Subjects") < at("<h2>Options") && at("<h2>Options") < at("<h2 id=\"problems\">Problems"));

    assert_eq!(model_files.len(), 92);
    let ff = models.iter().find(|m| m.key.name() == "PTT_LCA/ff/aPWV").unwrap();
    assert_eq!(model_file_path(&ff.key), "models/PTT_LCA/ff__aPWV.json");
    let timings: String =
        std::iter::once("subject,LCA_ptt_ff_ms".to_string())
            .chain(ff.data.test_rows.iter().map(|&row| {
                format!("{},{}", dataset.subject(row), dataset.column("LCA_ptt_ff_ms").unwrap()[row].unwrap())
            }))
            .collect::<Vec<_>>()
            .join("\n");
    let predicted = analysis::predict::predict_csv(&model_files["PTT_LCA/ff/aPWV"], &timings).unwrap().csv;
    let point = summaries.iter().find(|s| s.key == ff.key).unwrap().point.clone().unwrap();
    let means: Vec<f64> = predicted.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(means.len(), point.test_predictions.len());
    for (saved, run) in means.iter().zip(&point.test_predictions) {
        assert!((saved - run).abs() <= 1e-9 * run.abs().max(1.0), "saved model {saved} vs run {run}");
    }
}
