//! Bounded fuzzing of the coordinator's file readers at the boundary (issue 33, item 1), keyed
//! by fixed seeds (`PULSEFARM_FUZZ_SCALE=K` multiplies the cases for a long campaign):
//! - a gzip dataset, `database::dataset_text` then `Dataset::from_csv`, on the first subjects of
//!   data/vdb-2512's committed chunk, compressed and mutated at the byte level (the gzip header,
//!   the deflate stream, the CRC and length trailer) and cut anywhere;
//! - the manifest, `database::parse_manifest`, on data/vdb-2512's committed manifest mutated at
//!   the byte level and at the value level (a count, a size or a path swapped for another
//!   kind, a path outside the folder: absolute, `..`, empty, `/dev/zero`).
//!
//! The property: no panic, and a refusal says what is wrong; an accepted manifest names only
//! files inside the database's folder, so that `manifest --check` never reads outside it.

use std::io::Read;
mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use analysis::Dataset;
use coordinator::database::{check_manifest, dataset_text, parse_manifest};
use random_streams::Xoshiro256StarStar;
use serde_json::Value;

fn cases_of(default: usize) -> usize {
    let scale = std::env::var("PULSEFARM_FUZZ_SCALE").ok().and_then(|s| s.parse::<usize>().ok()).unwrap_or(1);
    default * scale.max(1)
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

struct Cases(Xoshiro256StarStar);

impl Cases {
    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }
}

fn mutate_bytes(cases: &mut Cases, input: &[u8]) -> Vec<u8> {
    let mut bytes = input.to_vec();
    for _ in 0..1 + cases.below(4) {
        let at = cases.below(bytes.len() + 1);
        match cases.below(5) {
            0 if at < bytes.len() => bytes[at] = cases.0.next_u64() as u8,
            1 if at < bytes.len() => bytes[at] ^= 1 << cases.below(8),
            2 => bytes.insert(at, cases.0.next_u64() as u8),
            3 if at < bytes.len() => {
                let end = (at + 1 + cases.below(16)).min(bytes.len());
                bytes.drain(at..end);
            }
            _ => bytes.truncate(at),
        }
    }
    bytes
}

/// The first `rows` subjects of a committed chunk, as CSV text.
fn committed_rows(rows: usize) -> String {
    let path = root().join("data/vdb-2512/train-00/subjects.csv.gz");
    let mut text = String::new();
    flate2::read::MultiGzDecoder::new(std::fs::File::open(&path).unwrap()).read_to_string(&mut text).unwrap();
    text.lines().take(1 + rows).map(|line| format!("{line}\n")).collect()
}

#[test]
fn a_mutated_gzip_dataset_is_read_or_refused_never_a_panic() {
    let text = committed_rows(12);
    let valid = common::gzip(&text);
    assert_eq!(Dataset::from_csv(&dataset_text(valid.clone()).unwrap()).unwrap().rows(), 12);
    let mut cases = Cases(Xoshiro256StarStar::from_splitmix_seed(&mut 0x9219));
    let (mut read, mut refused, mut unreadable) = (0, 0, 0);
    for case in 0..cases_of(1500) {
        let bytes = match case % 3 {
            // The compressed bytes damaged: mostly caught by the stream or its CRC.
            0 => mutate_bytes(&mut cases, &valid),
            // A damaged text, compressed whole: the CSV reader's turn.
            1 => common::gzip(&String::from_utf8_lossy(&mutate_bytes(&mut cases, text.as_bytes()))),
            // A second gzip member after the first (what `cat a.gz b.gz` makes), or trailing bytes.
            _ => {
                let mut bytes = valid.clone();
                let tail = text.lines().nth(1 + cases.below(12)).unwrap_or_default().to_string() + "\n";
                let member = common::gzip(&tail);
                bytes.extend(if cases.below(2) == 0 { member } else { mutate_bytes(&mut cases, &member) });
                bytes
            }
        };
        let outcome = catch_unwind(AssertUnwindSafe(|| dataset_text(bytes).map(|text| Dataset::from_csv(&text))));
        match outcome {
            Err(_) => panic!("case {case}: a panic"),
            Ok(Err(message)) => {
                assert!(message.contains("gzip") || message.contains("UTF-8"), "case {case}: {message}");
                unreadable += 1;
            }
            Ok(Ok(Ok(_))) => read += 1,
            Ok(Ok(Err(e))) => {
                assert!(!e.to_string().is_empty(), "case {case}: an empty refusal");
                refused += 1;
            }
        }
    }
    println!("gzip dataset: {read} read, {refused} refused as CSV, {unreadable} not readable gzip or text");
    assert!(unreadable > 0 && read + refused > 0, "the mutations reach both layers");
}

/// Swaps one value of the manifest for another kind, or a file path for one outside the folder.
fn mutate_value(cases: &mut Cases, manifest: &Value) -> Value {
    let mut value = manifest.clone();
    let files = value["files"].as_array().map_or(0, Vec::len);
    let outside = ["/dev/zero", "../manifest.json", "train-00/../../x", "", "/", "a//b", ".", "a\\b", "train-00/./x"];
    match cases.below(4) {
        0 if files > 0 => {
            let i = cases.below(files);
            value["files"][i]["path"] = Value::from(outside[cases.below(outside.len())]);
        }
        1 if files > 0 => {
            let i = cases.below(files);
            let field = ["bytes", "sha256", "path"][cases.below(3)];
            value["files"][i][field] =
                [Value::Null, Value::from(-1), Value::from("x"), Value::from(1e300)][cases.below(4)].clone();
        }
        2 => {
            let field = ["format", "name", "train", "test", "chunks", "files", "seed"][cases.below(7)];
            value[field] =
                [Value::Null, Value::from(3), Value::from("x"), Value::Array(vec![])][cases.below(4)].clone();
        }
        _ => {
            if let Some(object) = value.as_object_mut() {
                let keys: Vec<String> = object.keys().cloned().collect();
                object.remove(&keys[cases.below(keys.len())]);
            }
        }
    }
    value
}

#[test]
fn a_mutated_manifest_is_read_or_refused_and_never_names_a_file_outside() {
    let text = std::fs::read_to_string(root().join("data/vdb-2512/manifest.json")).unwrap();
    let manifest: Value = serde_json::from_str(&text).unwrap();
    parse_manifest(&text).expect("the committed manifest reads");
    let mut cases = Cases(Xoshiro256StarStar::from_splitmix_seed(&mut 0x3333));
    let (mut read, mut refused) = (0, 0);
    for case in 0..cases_of(3000) {
        let mutated = if case % 2 == 0 {
            String::from_utf8_lossy(&mutate_bytes(&mut cases, text.as_bytes())).into_owned()
        } else {
            serde_json::to_string_pretty(&mutate_value(&mut cases, &manifest)).unwrap()
        };
        match catch_unwind(AssertUnwindSafe(|| parse_manifest(&mutated))) {
            Err(_) => panic!("case {case}: a panic on\n{mutated}"),
            Ok(Ok(read_back)) => {
                for file in &read_back.files {
                    let path = Path::new(&file.path);
                    assert!(
                        path.is_relative() && path.components().all(|c| matches!(c, std::path::Component::Normal(_))),
                        "case {case}: accepted {:?}",
                        file.path
                    );
                }
                read += 1;
            }
            Ok(Err(problems)) => {
                assert!(!problems.is_empty() && problems.iter().all(|p| !p.is_empty()), "case {case}");
                refused += 1;
            }
        }
    }
    println!("manifest: {read} read, {refused} refused");
    assert!(read > 0 && refused > 0);
}

/// The check itself on a manifest naming `/dev/zero` (which reads forever) and a file outside:
/// refused at once, naming the manifest and the path.
#[test]
fn a_manifest_naming_a_file_outside_its_folder_is_refused_before_anything_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("data/vdb-2512/manifest.json")).unwrap();
    let mut manifest: Value = serde_json::from_str(&text).unwrap();
    manifest["files"][0]["path"] = Value::from("/dev/zero");
    manifest["files"][1]["path"] = Value::from("../secret");
    std::fs::write(dir.path().join("manifest.json"), serde_json::to_string(&manifest).unwrap()).unwrap();
    let problems = check_manifest(dir.path()).unwrap_err();
    assert_eq!(problems.len(), 2, "{problems:?}");
    assert!(
        problems[0].contains("manifest.json") && problems[0].contains("\"/dev/zero\" is not inside"),
        "{problems:?}"
    );
    assert!(problems[1].contains("\"../secret\" is not inside"), "{problems:?}");
}
