//! `coordinator export` on a real database: the dataset's column layout (issue 6), values and
//! missing cells, and the waveforms' long table, in CSV and Parquet.

use coordinator::export::{export, Column, Format};
use coordinator::queue::{complete, create_study, lease, Millis, PreparedResult, QueueSettings, Store};
use parquet::file::reader::{FileReader, SerializedFileReader};
use protocol::farm::{JobResult, LeaseRequest, LeaseResponse, StudyFile};

mod common;

const STUDY: &str = r#"
name = "export"
seed = 11
train_subjects = 2
test_subjects = 1
beats = 3
train_discretization = "paper-train"
test_discretization = "paper-test"
"#;

/// The study's database with `result` stored for its first job (subject 0).
async fn database_with_result(dir: &std::path::Path, result: &JobResult) -> Store {
    let store = Store::open(&dir.join("farm.sqlite"), QueueSettings::default()).await.unwrap();
    create_study(&store, &StudyFile::from_toml(STUDY).unwrap(), &Millis(0)).await.unwrap();
    let request = LeaseRequest { worker_id: "w".into(), host: "h".into(), version: "0".into(), slots: 1, jobs: 1 };
    let LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, .. }) =
        lease(&store, &request, &Millis(1)).await.unwrap()
    else {
        panic!("no lease")
    };
    complete(&store, job_id, &lease_token, &PreparedResult::new(result), &Millis(2)).await.unwrap();
    store
}

async fn database_with_one_result(dir: &std::path::Path) -> Store {
    let mut result = common::simulate_result(50, [50, 50]);
    result["acceptance"]["reasons"][0]["criterion"] = "brachial_pp_below_25".into();
    database_with_result(dir, &serde_json::from_value(result).unwrap()).await
}

#[tokio::test]
async fn the_dataset_has_the_final_stages_layout_and_missing_cells_stay_empty() {
    let dir = tempfile::tempdir().unwrap();
    let store = database_with_one_result(dir.path()).await;
    let done = export(&store, &dir.path().join("out"), Format::Csv, true).await.unwrap();
    let (waveforms_file, waveform_rows) = done.waveforms.clone().unwrap();
    assert_eq!((done.subjects, waveform_rows), (3, 100));
    let text = std::fs::read_to_string(&done.subjects_file).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let flags: Vec<String> = pulse::acceptance::CRITERIA.iter().map(|c| format!("rejected_{c}")).collect();
    assert_eq!(header[..4], ["subject", "split", "accepted", "simulated"]);
    assert_eq!(header[4..9], flags);
    assert_eq!(header[9..14], ["hr_bpm", "apwv_m_s", "dbp_mmhg", "sbp_mmhg", "sv_ml"]);
    assert_eq!(header[14..18], ["LCA_ptt_ff_ms", "LCA_ptt_p_ms", "LCA_ptt_d_ms", "LCA_ptt_dat_ms"]);
    assert_eq!(header[18], "LCA_pat_ff_ms");
    assert!(header.iter().all(|name| !name.contains('-')), "names fit for pandas, R and SQL: {header:?}");
    for name in [
        "LFem_pat_dat_ms",
        "LCA_Fem_ptt_ff_ms",
        "LCA_RCA_ptt_dat_ms",
        "LRad_RRad_ptt_d_ms",
        "mbp_mmhg",
        "heart_rate_per_min",
    ] {
        assert!(header.contains(&name), "{name} in {header:?}");
    }
    assert_eq!(lines.len(), 4);
    let cell = |line: &str, name: &str| {
        line.split(',').nth(header.iter().position(|h| *h == name).unwrap()).unwrap().to_string()
    };
    assert_eq!(
        [cell(lines[1], "subject"), cell(lines[1], "split"), cell(lines[1], "accepted")],
        ["0", "train", "false"]
    );
    assert_eq!(cell(lines[1], "sbp_mmhg"), "121");
    assert_eq!(cell(lines[1], "LCA_ptt_ff_ms"), "80");
    // The notch was "missing" in the result: an empty cell, never a guess.
    assert_eq!(cell(lines[1], "LCA_ptt_dat_ms"), "");
    assert_eq!(cell(lines[1], "LCA_Fem_ptt_p_ms"), "50");
    // Subject 0 was rejected by the low-PP criterion alone; 1 and 2 have no result.
    assert_eq!(cell(lines[1], "simulated"), "true");
    let rejected: Vec<String> = flags.iter().map(|flag| cell(lines[1], flag)).collect();
    assert_eq!(rejected, ["false", "false", "false", "true", "false"]);
    assert_eq!([cell(lines[2], "simulated"), cell(lines[2], "rejected_brachial_pp_above_100")], ["false", "false"]);
    assert_eq!(cell(lines[1], "mbp_mmhg"), "93");
    assert_eq!([cell(lines[1], "reflection_coefficient"), cell(lines[1], "wall_time_s")], ["0.05", "0.5"]);
    assert_eq!([cell(lines[1], "brachial_left_sbp_mmhg"), cell(lines[1], "brachial_right_dbp_mmhg")], ["131", "76.5"]);
    assert!(cell(lines[2], "heart_rate_per_min").parse::<f64>().unwrap() > 0.0);
    assert_eq!([cell(lines[2], "accepted"), cell(lines[2], "sbp_mmhg")], ["false", ""]);
    assert_eq!(cell(lines[3], "split"), "test");
    // Provenance: the study's seed and population id on every row, the code version where a
    // worker made a result.
    let study = StudyFile::from_toml(STUDY).unwrap();
    for line in &lines[1..] {
        assert_eq!(cell(line, "seed"), "11");
        assert_eq!(cell(line, "population_id"), coordinator::queue::population_id(&study));
    }
    assert_eq!([cell(lines[1], "code_version"), cell(lines[2], "code_version")], ["0.1.0".to_string(), String::new()]);
    let waveforms = std::fs::read_to_string(&waveforms_file).unwrap();
    let mut rows = waveforms.lines();
    assert_eq!(rows.next(), Some("job,subject,site,t_s,pressure_pa,flow_m3_s,area_m2"));
    let second: Vec<&str> = rows.nth(1).unwrap().split(',').collect();
    assert_eq!(second[..4], ["1", "0", "left_carotid", "0.001"]);
    assert_eq!(waveforms.lines().count(), 101);
    // The sidecar describes the dataset.
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/subjects.json")).unwrap()).unwrap();
    assert_eq!(sidecar["format"], "pulsefarm-dataset/2");
    assert_eq!((sidecar["study"].as_str(), sidecar["seed"].as_str()), (Some("export"), Some("11")));
    assert_eq!(sidecar["population_id"].as_str().unwrap(), coordinator::queue::population_id(&study));
    assert_eq!((sidecar["rows"].as_str(), sidecar["test_rows"].as_str()), (Some("3"), Some("1")));
    assert_eq!(sidecar["code_versions"], "0.1.0");
    assert_eq!(sidecar["columns"].as_str().unwrap(), lines[0]);
}

/// A result a worker really posted: subject 0 of the published database vdb-4242's chunk
/// train-10a (fast-train, code 672f668), as the database stored it (waveforms apart).
const STORED_RESULT: &str = include_str!("fixtures/stored_result.json");

#[tokio::test]
async fn every_column_of_the_layout_is_filled_from_a_real_result() {
    let dir = tempfile::tempdir().unwrap();
    // Posted, a result carries its waveforms; the stored one has them apart.
    let mut posted: serde_json::Value = serde_json::from_str(STORED_RESULT).unwrap();
    posted["waveforms"] = common::simulate_result(50, [50, 50])["waveforms"].clone();
    let posted: JobResult = serde_json::from_value(posted).unwrap();
    assert!(posted.validate().is_empty(), "{:?}", posted.validate());
    let store = database_with_result(dir.path(), &posted).await;
    let table = coordinator::export::subjects_table(&store).await.unwrap();
    let row = 0;
    assert!(table.rows() >= 1);
    let mut empty = Vec::new();
    for (name, column) in table.names.iter().zip(&table.columns) {
        let filled = match column {
            Column::Number(values) => values[row].is_some_and(f64::is_finite),
            Column::Text(values) => !values[row].is_empty(),
            Column::Integer(_) | Column::Boolean(_) => true,
        };
        if !filled {
            empty.push(name.as_str());
        }
    }
    assert!(empty.is_empty(), "columns left empty by a real result: {empty:?}");
    // Every timing column of the layout is there, each filled from the result's own value.
    let stored: serde_json::Value = serde_json::from_str(STORED_RESULT).unwrap();
    let number = |name: &str| match table.column(name) {
        Some(Column::Number(values)) => values[row],
        other => panic!("{name}: {other:?}"),
    };
    for name in ppg_sensors::timing_columns() {
        assert!(number(&name).is_some(), "{name}");
    }
    assert_eq!(number("LCA_ptt_dat_ms"), stored["timings"]["LCA"]["dat_ms"].as_f64());
    assert_eq!(number("RFem_pat_p_ms"), stored["timings"]["RFem"]["pat_p_ms"].as_f64());
    assert_eq!(number("LRad_RRad_ptt_d_ms"), stored["differences"]["LRad-RRad"]["d_ms"].as_f64());
    assert_eq!(number("mbp_mmhg"), stored["summary"]["aortic_mbp_mmhg"].as_f64());
    assert_eq!(number("brachial_right_dbp_mmhg"), stored["summary"]["brachial_right_dbp_mmhg"].as_f64());
    assert_eq!(number("time_step_s"), stored["provenance"]["time_step_s"].as_f64());
    assert_eq!(number("LFem_path_length_cm"), stored["path_length_cm"]["LFem"].as_f64());
    assert_eq!(number("sv_ml"), stored["targets"]["sv_ml"].as_f64());
    match table.column("accepted") {
        Some(Column::Boolean(values)) => assert_eq!(Some(values[row]), stored["acceptance"]["accepted"].as_bool()),
        other => panic!("accepted: {other:?}"),
    }
}

#[tokio::test]
async fn parquet_holds_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let store = database_with_one_result(dir.path()).await;
    let done = export(&store, &dir.path().join("out"), Format::Parquet, true).await.unwrap();
    let table = coordinator::export::subjects_table(&store).await.unwrap();
    let reader = SerializedFileReader::new(std::fs::File::open(&done.subjects_file).unwrap()).unwrap();
    let metadata = reader.metadata().file_metadata();
    assert_eq!(metadata.num_rows(), 3);
    let names: Vec<String> = metadata.schema_descr().columns().iter().map(|c| c.name().to_string()).collect();
    assert_eq!(names, table.names);
    // Identifiers are integers (they sort 0, 1, 2, … 10), and the file says what it holds.
    assert_eq!(metadata.schema_descr().column(0).physical_type(), parquet::basic::Type::INT64);
    let key_values: Vec<(String, String)> = metadata
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    assert_eq!(key_values, table.metadata);
    assert!(key_values.contains(&("seed".to_string(), "11".to_string())), "{key_values:?}");
    let Some(Column::Number(sbp)) = table.column("sbp_mmhg") else { panic!() };
    assert_eq!(sbp, &[Some(121.0), None, None]);
    let waveforms = SerializedFileReader::new(std::fs::File::open(&done.waveforms.unwrap().0).unwrap()).unwrap();
    assert_eq!(waveforms.metadata().file_metadata().num_rows(), 100);
}

/// A published chunk: the dataset gzip-compressed, the same bytes on every export, no waveforms.
#[tokio::test]
async fn gzip_holds_the_same_csv_in_reproducible_bytes_and_waveforms_can_stay_out() {
    use std::io::Read;
    let dir = tempfile::tempdir().unwrap();
    let store = database_with_one_result(dir.path()).await;
    let plain = export(&store, &dir.path().join("plain"), Format::Csv, false).await.unwrap();
    assert_eq!(plain.waveforms, None);
    let first = export(&store, &dir.path().join("first"), Format::CsvGzip, false).await.unwrap();
    let again = export(&store, &dir.path().join("again"), Format::CsvGzip, false).await.unwrap();
    assert_eq!(first.subjects_file.file_name().unwrap(), "subjects.csv.gz");
    let bytes = std::fs::read(&first.subjects_file).unwrap();
    assert_eq!(bytes, std::fs::read(&again.subjects_file).unwrap(), "reproducible bytes");
    let mut text = String::new();
    flate2::read::GzDecoder::new(bytes.as_slice()).read_to_string(&mut text).unwrap();
    assert_eq!(text, std::fs::read_to_string(&plain.subjects_file).unwrap());
    let names: Vec<_> = std::fs::read_dir(dir.path().join("first")).unwrap().map(|e| e.unwrap().file_name()).collect();
    let mut names: Vec<String> = names.into_iter().map(|n| n.into_string().unwrap()).collect();
    names.sort();
    assert_eq!(
        names,
        ["study.toml", "subjects.csv.gz", "subjects.json"],
        "the stored study and the description, no waveforms, no partial file left"
    );
    let stored = StudyFile::from_toml(&std::fs::read_to_string(dir.path().join("first/study.toml")).unwrap()).unwrap();
    assert_eq!(stored, StudyFile::from_toml(STUDY).unwrap());
}

/// A chunk of a database: `first_index` places the study's subjects in the seed's sequence, the
/// first `train_subjects` of them training, each the same subject the whole study draws.
#[tokio::test]
async fn a_chunk_draws_the_seeds_subjects_from_its_first_index() {
    let dir = tempfile::tempdir().unwrap();
    let whole = Store::open(&dir.path().join("whole.sqlite"), QueueSettings::default()).await.unwrap();
    create_study(&whole, &StudyFile::from_toml(STUDY).unwrap(), &Millis(0)).await.unwrap();
    let chunk_toml = STUDY.replace("train_subjects = 2", "train_subjects = 1\nfirst_index = 1");
    let chunk_study = StudyFile::from_toml(&chunk_toml).unwrap();
    let chunk = Store::open(&dir.path().join("chunk.sqlite"), QueueSettings::default()).await.unwrap();
    create_study(&chunk, &chunk_study, &Millis(0)).await.unwrap();
    let (whole, chunk) = (
        coordinator::export::subjects_table(&whole).await.unwrap(),
        coordinator::export::subjects_table(&chunk).await.unwrap(),
    );
    let text = |table: &coordinator::export::Table, name: &str| match table.column(name) {
        Some(Column::Text(values)) => values.clone(),
        other => panic!("{name}: {other:?}"),
    };
    assert_eq!(chunk.column("subject"), Some(&Column::Integer(vec![1, 2])));
    assert_eq!(text(&chunk, "split"), ["train", "test"]);
    // The same draws: every sampled parameter of subjects 1 and 2 as the whole study has them.
    for name in ["heart_rate_per_min", "arterial_stiffness", "aortic_stiffening", "length_common"] {
        let (Some(Column::Number(c)), Some(Column::Number(w))) = (chunk.column(name), whole.column(name)) else {
            panic!("{name}")
        };
        assert_eq!(c[..], w[1..], "{name}");
    }
    assert_eq!(
        coordinator::queue::population_id(&chunk_study),
        coordinator::queue::population_id(&StudyFile::from_toml(STUDY).unwrap()),
        "chunks of one database share the population id"
    );
}

/// A full disk (issue 33, item 4): the file being written sits on `/dev/full` (its partial
/// path is a link there), so every write to it fails with ENOSPC. The export is refused with
/// an error naming that file and the cause, leaves no subjects file under its name, and once
/// the space is back (the link gone) the rerun completes; the same for the manifest.
#[tokio::test]
async fn a_full_disk_is_an_error_naming_the_file_and_the_rerun_completes() {
    if !std::path::Path::new("/dev/full").exists() {
        panic!("this test needs Linux's /dev/full");
    }
    let dir = tempfile::tempdir().unwrap();
    let store = database_with_one_result(dir.path()).await;
    let out = dir.path().join("chunk");
    std::fs::create_dir_all(&out).unwrap();
    let partial = out.join(".subjects.csv.gz.partial");
    std::os::unix::fs::symlink("/dev/full", &partial).unwrap();
    let error = export(&store, &out, Format::CsvGzip, false).await.unwrap_err().to_string();
    assert!(error.contains(".subjects.csv.gz.partial") && error.contains("No space left on device"), "{error}");
    assert!(!out.join("subjects.csv.gz").exists(), "no subjects file under its name");
    std::fs::remove_file(&partial).unwrap();
    let exported = export(&store, &out, Format::CsvGzip, false).await.unwrap();
    assert_eq!(exported.subjects, 3);
    assert!(!partial.exists());

    // The manifest of a database of that one chunk.
    let database = dir.path().join("database");
    std::fs::create_dir_all(&database).unwrap();
    std::fs::rename(&out, database.join("chunk-00")).unwrap();
    let partial = database.join(".manifest.json.partial");
    std::os::unix::fs::symlink("/dev/full", &partial).unwrap();
    let error = coordinator::database::write_manifest(&database).unwrap_err();
    assert!(error.contains(".manifest.json.partial") && error.contains("No space left on device"), "{error}");
    assert!(!database.join("manifest.json").exists());
    std::fs::remove_file(&partial).unwrap();
    coordinator::database::write_manifest(&database).unwrap();
    coordinator::database::check_manifest(&database).unwrap();
}
