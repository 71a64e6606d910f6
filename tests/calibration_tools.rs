//! The calibration's analysis scripts (`tools/calibration/*.py`) as a user runs them: on files of
//! the shapes `coordinator export` and `coordinator calibrate --design` write, with answers that
//! the test plants and then reads back, and with the errors a wrong input gets.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("tools").join("calibration").join(name)
}

fn python(name: &str, args: &[&Path]) -> Output {
    Command::new("python3").arg(script(name)).args(args).output().expect("python3 runs (the calibration tools need it)")
}

/// `stiffness-sweep.py ARGS --worker W --out DIR` with the worker this test binary built.
fn stiffness_sweep(args: &[&str], out: &Path) -> Output {
    Command::new("python3")
        .arg(script("stiffness-sweep.py"))
        .args(args)
        .arg("--worker")
        .arg(crate::worker_binary())
        .arg("--out")
        .arg(out)
        .output()
        .expect("python3 runs (the calibration tools need it)")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A small deterministic generator for the planted draws (the project's SplitMix64).
struct Draws(u64);

impl Draws {
    fn uniform(&mut self) -> f64 {
        crate::uniform(&mut self.0)
    }

    /// A factor around 1 with the given spread (uniform in ±spread).
    fn factor(&mut self, spread: f64) -> f64 {
        1.0 + spread * (2.0 * self.uniform() - 1.0)
    }
}

const DRAWS: [&str; 9] = [
    "arterial_stiffness",
    "aortic_stiffening",
    "aortic_diameter_common",
    "diameter_common",
    "length_common",
    "other_stiffness",
    "k2",
    "heart_rate_per_min",
    "sv_ml",
];

/// A `coordinator export` subjects file whose left brachial PP is exactly
/// `level` · α^elasticity · (aortic diameter)^-0.7 (the right arm 2 mmHg above it), with a few
/// test subjects and a training subject without a result, which the script must skip.
fn subjects_csv(path: &Path, seed: u64, level: f64, elasticity: f64) -> Vec<(f64, f64, f64)> {
    let mut draws = Draws(seed);
    let mut csv = String::from("subject,split,brachial_left_sbp_mmhg,brachial_left_dbp_mmhg,");
    csv += "brachial_right_sbp_mmhg,brachial_right_dbp_mmhg,reflection_coefficient,";
    csv += &DRAWS.join(",");
    csv += "\n";
    let mut planted = Vec::new();
    for subject in 0..240 {
        let alpha = draws.factor(0.6);
        let aortic = draws.factor(0.3);
        let values: Vec<f64> = DRAWS
            .iter()
            .map(|name| match *name {
                "arterial_stiffness" => alpha,
                "aortic_diameter_common" => aortic,
                "heart_rate_per_min" => 75.0 * draws.factor(0.3),
                "sv_ml" => 80.0 * draws.factor(0.2),
                _ => draws.factor(0.1),
            })
            .collect();
        let left = level * alpha.powf(elasticity) * aortic.powf(-0.7);
        let right = left + 2.0;
        let rf = 0.6 * (draws.uniform() - 0.5);
        let split = if subject % 10 == 9 { "test" } else { "train" };
        if split == "train" {
            planted.push((left, right, rf));
        }
        let cells: Vec<String> = values.iter().map(|v| format!("{v:.12}")).collect();
        writeln!(csv, "{subject},{split},{:.12},80,{:.12},80,{rf:.12},{}", 80.0 + left, 80.0 + right, cells.join(","))
            .unwrap();
    }
    // A training subject whose simulation failed: empty cells.
    writeln!(csv, "240,train,,,,,,{}", vec![""; DRAWS.len()].join(",")).unwrap();
    std::fs::write(path, csv).unwrap();
    planted
}

fn number_after<'a>(report: &'a str, before: &str) -> &'a str {
    let start = report.find(before).unwrap_or_else(|| panic!("no {before:?} in:\n{report}")) + before.len();
    let rest = &report[start..];
    let end = rest.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '+' || c == '-')).unwrap_or(rest.len());
    &rest[..end]
}

fn table_row<'a>(report: &'a str, first_cell: &str) -> Vec<&'a str> {
    let line = report
        .lines()
        .find(|l| l.starts_with(&format!("| {first_cell} |")))
        .unwrap_or_else(|| panic!("no row {first_cell:?} in:\n{report}"));
    line.trim_matches('|').split('|').map(str::trim).collect()
}

#[test]
fn pp_drivers_reads_back_the_planted_elasticities_tails_and_spread() {
    let dir = crate::scratch_dir("pp-drivers");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("subjects.csv");
    let planted = subjects_csv(&file, 29, 60.0, 1.2);
    let output = python("pp-drivers.py", &[&file]);
    let report = text(&output.stdout);
    assert!(output.status.success(), "{report}\n{}", text(&output.stderr));

    let n = planted.len();
    assert!(report.starts_with(&format!("# What sets brachial PP: {n} training subjects")), "{report}");
    // PP is exactly a product of powers of the draws: the fit finds the powers, and nothing else.
    assert_eq!(number_after(&report, "R² "), "1.000");
    assert_eq!(table_row(&report, "arterial_stiffness")[2], "+1.20");
    assert_eq!(table_row(&report, "aortic_diameter_common")[2], "-0.70");
    for name in ["aortic_stiffening", "diameter_common", "length_common", "other_stiffness", "k2", "sv_ml"] {
        assert!(["+0.00", "-0.00"].contains(&table_row(&report, name)[2]), "{name}:\n{report}");
    }
    // The tails: either arm above 100 (the right is the larger), either below 25 (the left).
    let above = planted.iter().filter(|p| p.1 > 100.0).count();
    let below = planted.iter().filter(|p| p.0 < 25.0).count();
    assert!(above > 0 && below > 0, "the planted population has both tails");
    let fails = |group: &mut dyn Iterator<Item = &(f64, f64, f64)>| group.filter(|p| p.2.abs() > 0.3).count();
    assert!(report.contains(&format!(
        "PP above 100 (either arm): {above} ({:.1} %), of which {} also fail",
        100.0 * above as f64 / n as f64,
        fails(&mut planted.iter().filter(|p| p.1 > 100.0))
    )));
    assert!(report.contains(&format!("PP below 25 (either arm): {below} ({:.1} %)", 100.0 * below as f64 / n as f64)));
    // The spread: the 88.83rd percentile of the larger arm over the 1st of the smaller.
    let mut larger: Vec<f64> = planted.iter().map(|p| p.1).collect();
    let mut smaller: Vec<f64> = planted.iter().map(|p| p.0).collect();
    larger.sort_by(f64::total_cmp);
    smaller.sort_by(f64::total_cmp);
    let at = |q: f64| (q * (n - 1) as f64).round() as usize;
    let spread = larger[at(1.0 - 1115.0 / 9986.0)] / smaller[at(0.01)];
    assert_eq!(number_after(&report, "is **"), format!("{spread:.2}"));

    // The paper's level: every PP scaled until 11.17 % of the larger arms lie above 100; then the
    // largest elasticity to α (from the fitted 1.20 down in steps of 0.05) with ≤ 1 % below 25.
    let alphas = alphas_of(&file);
    let at_level = |e: f64| {
        let shape = |v: f64, a: f64| v * a.powf(e - 1.2);
        let mut larger: Vec<f64> = planted.iter().zip(&alphas).map(|(p, a)| shape(p.1, *a)).collect();
        larger.sort_by(f64::total_cmp);
        let factor = 100.0 / larger[at(1.0 - 1115.0 / 9986.0)];
        let below = planted.iter().zip(&alphas).filter(|(p, a)| shape(p.0, **a) * factor < 25.0).count();
        (factor, below as f64 / n as f64)
    };
    let (factor, below) = at_level(1.2);
    assert!(
        report.contains(&format!(
            "every PP × {factor:.2}, so that 11.17 % lie above 100): {:.1} % below 25",
            100.0 * below
        )),
        "{report}"
    );
    assert!(below > 0.01, "the planted population needs a smaller elasticity");
    let needed = (0..=40).map(|k| 1.2 - 0.05 * k as f64).find(|e| at_level(*e).1 <= 0.01).unwrap();
    assert!(
        report.contains(&format!(
            "PP's elasticity to α would have to be {needed:+.2} or less (this population's: +1.20)"
        )),
        "{needed}:\n{report}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The training subjects' α of a file written by `subjects_csv`, in its order.
fn alphas_of(file: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = header.iter().position(|c| *c == "arterial_stiffness").unwrap();
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|cells| cells[1] == "train" && !cells[column].is_empty())
        .map(|cells| cells[column].parse().unwrap())
        .collect()
}

#[test]
fn pp_drivers_names_a_missing_file_and_a_file_that_is_not_an_export() {
    let dir = crate::scratch_dir("pp-drivers-errors");
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("nothing.csv");
    let output = python("pp-drivers.py", &[&missing]);
    assert!(!output.status.success());
    assert!(text(&output.stderr).contains(&format!("cannot read {}", missing.display())), "{}", text(&output.stderr));
    let other = dir.join("design.csv");
    std::fs::write(&other, "point,evaluation\n0,calibration-0\n").unwrap();
    let output = python("pp-drivers.py", &[&other]);
    assert!(!output.status.success());
    assert!(text(&output.stderr).contains("is not a subjects file of `coordinator export` (no column split)"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The tables' own summary (shared/anatomy/data/summary.csv) of one quantity, mL/mmHg.
fn summary(quantity: &str) -> f64 {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ sits in the repository");
    let path = root.join("shared/anatomy/data/summary.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let line = text.lines().find(|l| l.starts_with(&format!("{quantity},"))).unwrap();
    line.split(',').nth(1).unwrap().parse().unwrap()
}

#[test]
fn compliance_budget_splits_the_compliance_and_fits_the_spread_over_a_designs_points() {
    let dir = crate::scratch_dir("compliance-budget");
    let design = dir.join("wave-t");
    std::fs::create_dir_all(&design).unwrap();
    // Four points; PP's elasticity to α grows with the radius and falls with the beds' compliance,
    // so the spread of the pp-drivers reports follows the 1D share.
    let knobs = [(1.0, 1.0, 1.30), (1.2, 1.0, 1.35), (1.1, 3.0, 1.05), (1.0, 2.0, 1.10)];
    let mut csv = String::from("point,evaluation,systemic_arterial_radius_scale,bed_arterial_compliance_scale\n");
    for (point, (radius, compliance, elasticity)) in knobs.iter().enumerate() {
        let evaluation = format!("calibration-{point}");
        writeln!(csv, "{point},{evaluation},{radius},{compliance}").unwrap();
        std::fs::create_dir_all(design.join(&evaluation)).unwrap();
        let subjects = dir.join(format!("subjects-{point}.csv"));
        subjects_csv(&subjects, 7, 50.0, *elasticity);
        let output = python("pp-drivers.py", &[&subjects]);
        assert!(output.status.success(), "{}", text(&output.stderr));
        std::fs::write(design.join(&evaluation).join("pp-drivers.md"), &output.stdout).unwrap();
    }
    // A point whose evaluation has no pp-drivers.md (a baseline-only wave) is left out.
    writeln!(csv, "4,calibration-4,1.1,1.0").unwrap();
    std::fs::write(design.join("design.csv"), csv).unwrap();

    let output = python("compliance-budget.py", &[&design]);
    let report = text(&output.stdout);
    assert!(output.status.success(), "{report}\n{}", text(&output.stderr));
    assert!(report.contains("4 points with a pp-drivers.md"), "{report}");
    // At the tables' scales the budget is the tables' summary.
    let one_d = summary("C_1d_systemic_arteries");
    let beds = summary("C_art_total_systemic_beds") + summary("C_art_total_coronary_beds");
    assert!(report.contains(&format!("the 1D tree holds {one_d:.3} and the beds {beds:.3}")), "{report}");
    let first = table_row(&report, "wave-t");
    assert_eq!(
        &first[1..8],
        &[
            "0",
            "1.000",
            "1.00",
            &format!("{one_d:.2}"),
            &format!("{beds:.2}"),
            &format!("{:.2}", one_d + beds),
            &format!("{:.2}", one_d / (one_d + beds))
        ]
    );
    // Wider arteries hold more (A0 grows as r², c0 falls a little), the beds scale as their knob.
    let rows: Vec<Vec<String>> = report
        .lines()
        .filter(|l| l.starts_with("| wave-t |"))
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    assert_eq!(rows.len(), 4);
    let value = |row: usize, column: usize| rows[row][column].parse::<f64>().unwrap();
    assert!(value(1, 4) > 1.44 * one_d - 0.01, "1.2² of the 1D compliance at least:\n{report}");
    assert!((value(2, 5) - 3.0 * beds).abs() < 0.01);
    // The spread follows the elasticity the reports were planted with, and so the 1D share.
    let r: f64 = number_after(&report, "× share (r = ").parse().unwrap();
    assert!(r > 0.9, "{report}");
    assert!(report.contains("it reaches 4 at a 1D share of"), "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compliance_budget_names_a_directory_without_a_design_and_a_report_it_cannot_read() {
    let dir = crate::scratch_dir("compliance-budget-errors");
    std::fs::create_dir_all(dir.join("calibration-0")).unwrap();
    let output = python("compliance-budget.py", &[&dir]);
    assert!(!output.status.success());
    let stderr = text(&output.stderr);
    assert!(stderr.contains(&format!("cannot read {}", dir.join("design.csv").display())), "{stderr}");
    std::fs::write(dir.join("design.csv"), "point,evaluation\n0,calibration-0\n").unwrap();
    std::fs::write(dir.join("calibration-0").join("pp-drivers.md"), "# something else\n").unwrap();
    let output = python("compliance-budget.py", &[&dir]);
    assert!(!output.status.success());
    let stderr = text(&output.stderr);
    assert!(stderr.contains("pp-drivers.md has no spread (is it a pp-drivers.py report?)"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stiffness_sweep_runs_the_worker_at_each_alpha_and_reports_the_elasticities() {
    let dir = crate::scratch_dir("stiffness-sweep");
    let output = stiffness_sweep(
        &[
            "baseline",
            "--alpha",
            "0.8,1",
            "--beats",
            "2",
            "--set",
            "heart.valves.aortic.max_area_m2=5.5e-4",
            "--aortic-diameter",
            "0.9",
        ],
        &dir,
    );
    let report = text(&output.stdout);
    assert!(output.status.success(), "{report}\n{}", text(&output.stderr));
    assert!(
        report.contains("changes to the subject: `heart.valves.aortic.max_area_m2=5.5e-4`, `aorta's radius × 0.9`"),
        "{report}"
    );
    // The subject files: α² on the aorta, the other systemic arteries and the coronaries, nothing
    // on a vein; the --set applied to both.
    let subject: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("alpha-0.8.json")).unwrap()).unwrap();
    for segment in ["aortic_root", "left_radial", "left_main_coronary"] {
        let stiffness = subject["segments"][segment]["stiffness"].as_f64().unwrap();
        assert!((stiffness - 0.64).abs() < 1e-12, "{segment}: {stiffness}");
    }
    assert!(subject["segments"].get("superior_vena_cava_upper").is_none(), "a vein is not α's");
    assert_eq!(subject["segments"].as_object().unwrap().len(), 101, "97 systemic arteries and 4 coronaries");
    assert_eq!(subject["segments"]["aortic_root"]["radius"].as_f64(), Some(0.9));
    assert_eq!(subject["segments"]["left_radial"]["radius"].as_f64(), Some(1.0));
    assert_eq!(subject["heart"]["valves"]["aortic"]["max_area_m2"].as_f64(), Some(5.5e-4));
    // Both ran, and a stiffer tree has the larger pulse pressure.
    let pp = |alpha: &str| table_row(&report, alpha)[2].parse::<f64>().unwrap();
    assert!(pp("1") > pp("0.8"), "{report}");
    let elasticity: f64 = table_row(&report, "0.8 → 1")[1].parse().unwrap();
    let expected = (pp("1") / pp("0.8")).ln() / (1.0f64 / 0.8).ln();
    assert!((elasticity - expected).abs() < 0.02, "{elasticity} against {expected} from the rounded PPs");
    // The ejection's shape comes from each run's own summary: time to peak, LVET and the flow's
    // RMS difference from MS2015's, in % of its peak.
    for (run, alpha) in [("alpha-0.8", "0.8"), ("alpha-1", "1")] {
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(run).join("summary.json")).unwrap()).unwrap();
        let row = table_row(&report, alpha);
        assert_eq!(row.len(), 12, "{report}");
        let cell = |k: usize| row[k].parse::<f64>().unwrap();
        assert!((cell(9) - summary["time_to_peak_flow_ms"].as_f64().unwrap()).abs() <= 0.5, "{report}");
        assert!((cell(10) - summary["lvet_ms"].as_f64().unwrap()).abs() <= 0.5, "{report}");
        let rms = 100.0 * summary["aortic_flow_rms_rel"].as_f64().unwrap();
        assert!((cell(11) - rms).abs() <= 0.05 && rms > 0.0, "{report}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stiffness_sweep_refuses_a_change_the_subject_does_not_have_before_it_runs_anything() {
    let dir = crate::scratch_dir("stiffness-sweep-errors");
    for (args, message) in [
        (vec!["baseline", "--set", "heart.valves.aortic.area=1"], "the subject has no heart.valves.aortic.area"),
        (vec!["baseline", "--set", "heart.valves=1"], "heart.valves is not a number in the subject"),
        (vec!["baseline", "--set", "heart.first_onset_s=fast"], "'fast' is not a number"),
        (vec!["baseline", "--alpha", "1"], "two or more positive numbers, increasing"),
        (vec!["baseline", "--aortic-diameter", "0"], "--aortic-diameter 0.0: a positive factor"),
        (vec!["nothing.json"], "cannot read nothing.json"),
    ] {
        let output = stiffness_sweep(&args, &dir);
        assert!(!output.status.success(), "{args:?}");
        assert!(text(&output.stderr).contains(message), "{args:?}: {}", text(&output.stderr));
        assert!(!dir.join("alpha-1").exists(), "{args:?} ran a simulation");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
