//! Bounded fuzzing of the files `protocol` reads at the boundary (issue 33, item 1, its first
//! targets): the study file (TOML) and the subject file (JSON). Each target starts from valid
//! inputs and mutates them at random at the byte level — bytes replaced by random or by
//! syntax-significant ones, inserted, deleted, a span duplicated or the text cut short — and at
//! the token level for the study file (a value swapped for another kind: a negative, a huge, a
//! non-finite number, a string, a table). The property: the reader returns, without a panic, and
//! a refusal says what is wrong (a non-empty message). The cases are keyed by a fixed seed, so a
//! failure is a reproducible case number; a panicking input is printed in the failure.

use std::panic::{catch_unwind, AssertUnwindSafe};

use protocol::farm::StudyFile;
use random_streams::Xoshiro256StarStar;

const STUDIES: [&str; 2] = [
    "name = \"fuzz\"\nseed = 7\ntrain_subjects = 4\ntest_subjects = 2\nbeats = 11\n\
     train_discretization = \"fast-train\"\ntest_discretization = \"fast-test\"\nmax_attempts = 3\n",
    "name = \"fuzz-2\"\nseed = 2019\nfirst_index = 40\ntrain_subjects = 8\ntest_subjects = 10\nbeats = 3\n\
     train_discretization = \"paper-train\"\ntest_discretization = \"paper-train\"\ntime_step_s = 1e-5\n\
     [population]\nheart_rate_per_min = { mean = 75.0, percent = 35.0 }\n\
     aortic_stiffening = { low = 1.0, high = 2.0 }\nminimum_heart_rate_per_min = 40.0\n\
     [model]\nresistance_scale = 0.75\n",
];

/// Bytes that matter to TOML and JSON, so that mutations reach the parsers' interesting paths.
const SYNTAX: &[u8] = b"=[]{}\",:.#\n\\-+eE0123456789 \t'";
/// Values a token may be swapped for.
const VALUES: [&str; 12] =
    ["-1", "0", "1e308", "-1e308", "nan", "inf", "\"x\"", "{}", "[]", "18446744073709551616", "1.5", "\"\""];

/// The number of cases: `default`, or `PULSEFARM_FUZZ_SCALE` times it for a long campaign
/// (docs/farm-api.md, "Fuzzing").
fn cases_of(default: usize) -> usize {
    let scale = std::env::var("PULSEFARM_FUZZ_SCALE").ok().and_then(|s| s.parse::<usize>().ok()).unwrap_or(1);
    default * scale.max(1)
}

struct Cases(Xoshiro256StarStar);

impl Cases {
    fn new(seed: u64) -> Cases {
        let mut seed = seed;
        Cases(Xoshiro256StarStar::from_splitmix_seed(&mut seed))
    }

    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }

    /// One to four byte-level mutations of `input`.
    fn mutate_bytes(&mut self, input: &[u8]) -> Vec<u8> {
        let mut bytes = input.to_vec();
        for _ in 0..1 + self.below(4) {
            let at = self.below(bytes.len() + 1);
            match self.below(6) {
                0 if at < bytes.len() => bytes[at] = self.0.next_u64() as u8,
                1 if at < bytes.len() => bytes[at] = SYNTAX[self.below(SYNTAX.len())],
                2 => bytes.insert(at, SYNTAX[self.below(SYNTAX.len())]),
                3 if at < bytes.len() => {
                    let end = (at + 1 + self.below(16)).min(bytes.len());
                    bytes.drain(at..end);
                }
                4 => {
                    let end = (at + 1 + self.below(32)).min(bytes.len());
                    let span = bytes[at.min(end)..end].to_vec();
                    bytes.splice(at..at, span);
                }
                _ => bytes.truncate(at),
            }
        }
        bytes
    }

    /// A study file with one value (after an `=`) swapped for a value of another kind.
    fn mutate_value(&mut self, study: &str) -> String {
        let mut lines: Vec<String> = study.lines().map(str::to_string).collect();
        let candidates: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains(" = ")).collect();
        let line = candidates[self.below(candidates.len())];
        let key = lines[line].split_once(" = ").unwrap().0.to_string();
        lines[line] = format!("{key} = {}", VALUES[self.below(VALUES.len())]);
        lines.join("\n") + "\n"
    }
}

/// Runs `read` on each case and fails listing the panics (case number and input).
fn fuzz<E: std::fmt::Display>(
    target: &str,
    cases: impl IntoIterator<Item = String>,
    read: impl Fn(&str) -> Result<(), E>,
) {
    let mut panics = Vec::new();
    let (mut accepted, mut refused, mut total) = (0, 0, 0);
    for (number, case) in cases.into_iter().enumerate() {
        total += 1;
        let case = &case;
        match catch_unwind(AssertUnwindSafe(|| read(case))) {
            Ok(Ok(())) => accepted += 1,
            Ok(Err(error)) => {
                refused += 1;
                assert!(!error.to_string().trim().is_empty(), "{target} case {number}: an empty refusal of {case:?}");
            }
            Err(_) => panics.push(format!("case {number}: {case:?}")),
        }
    }
    assert!(panics.is_empty(), "{target}: {} panics:\n{}", panics.len(), panics.join("\n"));
    assert!(refused > total / 4, "{target}: the mutations reach the checks ({refused} refused)");
    println!("{target}: {total} cases, {accepted} accepted, {refused} refused, no panic");
}

#[test]
fn the_study_file_reader_never_panics_on_mutated_files() {
    let mut cases = Cases::new(0x5354_5544_59);
    let inputs = (0..cases_of(4000)).map(move |i| {
        let base = STUDIES[i % STUDIES.len()];
        if i % 4 == 3 {
            cases.mutate_value(base)
        } else {
            String::from_utf8_lossy(&cases.mutate_bytes(base.as_bytes())).into_owned()
        }
    });
    fuzz("study file", inputs, |text| StudyFile::from_toml(text).map(|_| ()));
}

#[test]
fn the_subject_file_reader_never_panics_on_mutated_files() {
    let valid = protocol::subject_to_json(&anatomy::Subject::baseline()).to_string();
    let mut cases = Cases::new(0x5355_424a);
    let inputs =
        (0..cases_of(400)).map(move |_| String::from_utf8_lossy(&cases.mutate_bytes(valid.as_bytes())).into_owned());
    fuzz("subject file", inputs, |text| protocol::subject_from_json(text).map(|_| ()));
}
