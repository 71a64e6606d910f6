//! Bounded fuzzing of the final stage's readers at the boundary (issue 33, item 1), keyed by a
//! fixed seed:
//! - the dataset CSV, `Dataset::from_csv`, on valid datasets of the export's layout mutated at
//!   random — bytes replaced by random or by CSV-significant ones, inserted, deleted, a span
//!   duplicated, the text cut — and at the cell level (a non-number, a non-finite number, an
//!   empty cell, a split or flag that is not one, a subject twice). A refusal lists its
//!   problems, each naming its line, its column or the header;
//! - the results log that `analyze` resumes from, `results_log::read_log`, on the first records
//!   of data/vdb-4242's committed log mutated at the byte level and cut at random points (what a
//!   killed run leaves).
//!
//! - the timings CSV of `coordinator predict`, `predict::predict_csv`, with a model file of a
//!   small synthetic fit (PTT_LCA/ff+HR/DBP), mutated at the byte level and at the cell level;
//!   a refusal names the line and the column of each problem, or the header.
//!
//! The property of all: the reader returns without a panic, and a refusal says what is wrong.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use analysis::dataset::{IDENTITY_COLUMNS, MEASURE_COLUMNS};
use analysis::results_log::{read_log, LogHeader};
use analysis::Dataset;
use random_streams::Xoshiro256StarStar;

const SYNTAX: &[u8] = b",\n\r\"0123456789.-+eE tf";
const CELLS: [&str; 10] = ["", "x", "nan", "inf", "-inf", "1e999", "train", "test", "maybe", "0"];

/// The number of cases: `default`, or `PULSEFARM_FUZZ_SCALE` times it for a long campaign
/// (docs/farm-api.md, "Fuzzing").
fn cases_of(default: usize) -> usize {
    let scale = std::env::var("PULSEFARM_FUZZ_SCALE").ok().and_then(|s| s.parse::<usize>().ok()).unwrap_or(1);
    default * scale.max(1)
}

struct Cases(Xoshiro256StarStar);

impl Cases {
    fn new(mut seed: u64) -> Cases {
        Cases(Xoshiro256StarStar::from_splitmix_seed(&mut seed))
    }

    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }

    fn unit(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A valid dataset of `rows` subjects: the identity columns, HR and targets, every timing, a
/// sampled parameter and the provenance.
fn valid_csv(cases: &mut Cases, rows: usize) -> String {
    let mut names: Vec<String> = IDENTITY_COLUMNS.iter().chain(MEASURE_COLUMNS.iter()).map(|s| s.to_string()).collect();
    let numeric_from = IDENTITY_COLUMNS.len();
    names.extend(ppg_sensors::timing_columns());
    names.push("arterial_stiffness".into());
    names.extend(["seed", "population_id", "code_version"].map(String::from));
    let mut text = names.join(",") + "\n";
    for row in 0..rows {
        let mut cells = vec![row.to_string(), ["train", "test"][row % 2].to_string(), (row % 3 == 0).to_string()];
        for _ in numeric_from..names.len() - 3 {
            cells.push(format!("{}", 50.0 + 100.0 * cases.unit()));
        }
        cells.extend(["7".to_string(), "00ff00ff00ff00ff".to_string(), "0.1.0 (git abc1234)".to_string()]);
        text += &(cells.join(",") + "\n");
    }
    text
}

fn mutate_bytes(cases: &mut Cases, input: &str) -> String {
    let mut bytes = input.as_bytes().to_vec();
    for _ in 0..1 + cases.below(4) {
        let at = cases.below(bytes.len() + 1);
        match cases.below(6) {
            0 if at < bytes.len() => bytes[at] = cases.0.next_u64() as u8,
            1 if at < bytes.len() => bytes[at] = SYNTAX[cases.below(SYNTAX.len())],
            2 => bytes.insert(at, SYNTAX[cases.below(SYNTAX.len())]),
            3 if at < bytes.len() => {
                let end = (at + 1 + cases.below(24)).min(bytes.len());
                bytes.drain(at..end);
            }
            4 => {
                let end = (at + 1 + cases.below(200)).min(bytes.len());
                let span = bytes[at.min(end)..end].to_vec();
                bytes.splice(at..at, span);
            }
            _ => bytes.truncate(at),
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// One cell of a data line replaced (or a line repeated: the same subject twice).
fn mutate_cell(cases: &mut Cases, input: &str) -> String {
    let mut lines: Vec<String> = input.lines().map(str::to_string).collect();
    let line = 1 + cases.below(lines.len() - 1);
    if cases.below(8) == 0 {
        let copy = lines[line].clone();
        lines.push(copy);
    } else {
        let mut cells: Vec<String> = lines[line].split(',').map(str::to_string).collect();
        let at = cases.below(cells.len());
        cells[at] = CELLS[cases.below(CELLS.len())].to_string();
        lines[line] = cells.join(",");
    }
    lines.join("\n") + "\n"
}

#[test]
fn the_dataset_reader_never_panics_and_names_where_each_problem_is() {
    let mut cases = Cases::new(0x4441_5441);
    let (mut accepted, mut refused, mut panics) = (0, 0, Vec::new());
    let total = cases_of(1500);
    for number in 0..total {
        let valid = valid_csv(&mut cases, 2 + number % 5);
        let case = if number % 2 == 0 { mutate_bytes(&mut cases, &valid) } else { mutate_cell(&mut cases, &valid) };
        match catch_unwind(AssertUnwindSafe(|| Dataset::from_csv(&case))) {
            Ok(Ok(_)) => accepted += 1,
            Ok(Err(error)) => {
                refused += 1;
                assert!(!error.problems.is_empty(), "case {number}: a refusal without problems");
                let message = error.to_string();
                assert!(
                    message.contains("line") || message.contains("column") || message.contains("header"),
                    "case {number}: a refusal that names no line or column: {message}"
                );
            }
            Err(_) => panics.push(format!("case {number}: {case:?}")),
        }
    }
    assert!(panics.is_empty(), "{} panics:\n{}", panics.len(), panics.join("\n"));
    assert!(refused > total / 4 && accepted > 0, "{accepted} accepted, {refused} refused");
    println!("dataset CSV: {total} cases, {accepted} accepted, {refused} refused, no panic");
}

#[test]
fn the_results_log_reader_never_panics_on_damaged_logs() {
    use std::io::Read;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("..");
    let file = std::fs::File::open(root.join("data/vdb-4242/results/results.jsonl.gz")).unwrap();
    let mut text = String::new();
    flate2::read::GzDecoder::new(file).read_to_string(&mut text).unwrap();
    // The header and its first eight records: a log of a few hundred kilobytes.
    let log: String = text.split_inclusive('\n').take(9).collect();
    let header: LogHeader = serde_json::from_str(log.lines().next().unwrap()).unwrap();
    assert_eq!(read_log(&log, &header).unwrap().len(), 8, "the seed input reads whole");
    let mut cases = Cases::new(0x4c4f_47);
    let (mut read, mut refused, mut panics) = (0, 0, Vec::new());
    let total = cases_of(600);
    for number in 0..total {
        let case = if number % 3 == 0 {
            // Cut anywhere (a killed writer), on a character boundary.
            let mut at = cases.below(log.len());
            while !log.is_char_boundary(at) {
                at -= 1;
            }
            log[..at].to_string()
        } else {
            mutate_bytes(&mut cases, &log)
        };
        match catch_unwind(AssertUnwindSafe(|| read_log(&case, &header))) {
            Ok(Ok(_)) => read += 1,
            Ok(Err(error)) => {
                refused += 1;
                assert!(!error.to_string().trim().is_empty(), "case {number}: an empty refusal");
            }
            Err(_) => panics.push(format!("case {number}: {} bytes", case.len())),
        }
    }
    assert!(panics.is_empty(), "{} panics:\n{}", panics.len(), panics.join("\n"));
    assert!(read > 0 && refused > 0, "{read} read, {refused} refused");
    println!("results log: {total} cases, {read} read, {refused} refused, no panic");
}

/// A model file of one real fit: PTT_LCA/ff+HR/DBP on a small synthetic dataset.
fn model_file() -> String {
    use analysis::grid::{grid, Setup};
    use analysis::runner::{plan, run, EvaluationOptions, JackknifeChoice};
    let dataset = common::synthetic_dataset(30, 10, 7, 5);
    let models = plan(&dataset, &grid(&[Setup::TransitTime { site: "LCA" }])).unwrap();
    let chosen: Vec<_> = models.into_iter().filter(|m| m.key.name() == "PTT_LCA/ff+HR/DBP").collect();
    assert_eq!(chosen.len(), 1);
    let options = EvaluationOptions {
        bootstrap_reps: 0,
        jackknife: JackknifeChoice::Partial { reps: 0, corrected: true },
        ..EvaluationOptions::default()
    };
    let mut file = None;
    run(&dataset, &chosen, &options, 1, Vec::new(), &mut |_, _| {}, &mut |done| {
        file = done.model_file.as_ref().map(|m| serde_json::to_string(m).unwrap());
        Ok(())
    })
    .unwrap();
    file.expect("the point fit writes its model file")
}

#[test]
fn the_predict_timings_reader_never_panics_and_names_where_each_problem_is() {
    let model = model_file();
    let valid = "subject,hr_bpm,LCA_ptt_ff_ms,note\na,70,60,x\nb,95.5,110,y\nc,61,85,z\n";
    let predicted = analysis::predict::predict_csv(&model, valid).expect("the valid timings predict");
    assert_eq!(predicted.csv.lines().count(), 4);
    let mut cases = Cases::new(0x7e57);
    let (mut accepted, mut refused) = (0, 0);
    for case in 0..cases_of(3000) {
        let input = if case % 2 == 0 { mutate_bytes(&mut cases, valid) } else { mutate_cell(&mut cases, valid) };
        match catch_unwind(AssertUnwindSafe(|| analysis::predict::predict_csv(&model, &input))) {
            Err(_) => panic!("case {case}: a panic on {input:?}"),
            Ok(Ok(predicted)) => {
                assert!(predicted.csv.starts_with("prediction,sd,outside_training_range\n"), "case {case}");
                accepted += 1;
            }
            Ok(Err(e)) => {
                let message = e.to_string();
                assert!(
                    message.contains("line")
                        || message.contains("column")
                        || message.contains("header")
                        || message.contains("no rows")
                        || message.contains("empty"),
                    "case {case}: {message:?} for {input:?}"
                );
                refused += 1;
            }
        }
    }
    println!("predict timings: {accepted} predicted, {refused} refused");
    assert!(accepted > 0 && refused > 0);
    // The model file itself, damaged: refused with a message, never a panic.
    for case in 0..cases_of(300) {
        let damaged = mutate_bytes(&mut cases, &model);
        match catch_unwind(AssertUnwindSafe(|| analysis::predict::predict_csv(&damaged, valid))) {
            Err(_) => panic!("model case {case}: a panic"),
            Ok(Err(e)) => assert!(!e.to_string().is_empty(), "model case {case}"),
            Ok(Ok(_)) => {}
        }
    }
}
