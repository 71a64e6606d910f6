//! A published database (`coordinator::database`): chunks exported from real farm databases,
//! their manifest built, checked, and refused when the chunks are not one database.

use coordinator::database::{build_manifest, check_manifest, write_manifest};
use coordinator::export::{export, Format};
use coordinator::queue::{complete, create_study, lease, Millis, PreparedResult, QueueSettings, Store};
use protocol::farm::{JobResult, LeaseRequest, LeaseResponse, StudyFile};

mod common;

const STUDY: &str = r#"
name = "chunk-a"
seed = 11
train_subjects = 2
test_subjects = 0
beats = 3
train_discretization = "paper-train"
test_discretization = "paper-test"
"#;

/// A chunk's farm with `results` of its jobs completed, exported into `into`.
async fn exported_chunk(work: &std::path::Path, study: &str, results: usize, into: &std::path::Path) {
    std::fs::create_dir_all(work).unwrap();
    let store = Store::open(&work.join("farm.sqlite"), QueueSettings::default()).await.unwrap();
    create_study(&store, &StudyFile::from_toml(study).unwrap(), &Millis(0)).await.unwrap();
    for k in 0..results {
        let request = LeaseRequest { worker_id: "w".into(), host: "h".into(), version: "0".into(), slots: 1, jobs: 1 };
        let LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, .. }) =
            lease(&store, &request, &Millis(1 + k as i64)).await.unwrap()
        else {
            panic!("no lease")
        };
        let result: JobResult = serde_json::from_value(common::simulate_result(10, [10, 10])).unwrap();
        complete(&store, job_id, &lease_token, &PreparedResult::new(&result), &Millis(100)).await.unwrap();
    }
    export(&store, into, Format::CsvGzip, false).await.unwrap();
}

#[tokio::test]
async fn chunks_publish_as_one_database_with_a_manifest_that_checks_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("db");
    exported_chunk(&dir.path().join("a"), STUDY, 2, &db.join("train-00")).await;
    let test_chunk = STUDY
        .replace("chunk-a", "chunk-b")
        .replace("train_subjects = 2\ntest_subjects = 0", "train_subjects = 0\ntest_subjects = 3\nfirst_index = 2");
    exported_chunk(&dir.path().join("b"), &test_chunk, 2, &db.join("test-00")).await;
    std::fs::write(db.join("test-00/run.json"), r#"{"wall_s": 12}"#).unwrap();

    let manifest = write_manifest(&db).unwrap();
    assert_eq!((manifest.name.as_str(), manifest.seed.as_str(), manifest.code_version.as_str()), ("db", "11", "0.1.0"));
    assert_eq!(manifest.population_id, coordinator::queue::population_id(&StudyFile::from_toml(STUDY).unwrap()));
    assert_eq!((manifest.train.subjects, manifest.train.simulated, manifest.train.accepted), (2, 2, 0));
    assert_eq!((manifest.test.subjects, manifest.test.simulated), (3, 2), "one test subject without a result");
    assert_eq!(manifest.train.core_seconds, 1.0, "two results of 0.5 s each");
    // The criteria recounted from the data's columns: PP 55, DBP 76, R_f 0.05 pass them all.
    assert!(manifest.train.rejected.is_empty(), "{:?}", manifest.train.rejected);
    let chunks: Vec<(&str, &str, u64)> =
        manifest.chunks.iter().map(|c| (c.chunk.as_str(), c.study.as_str(), c.first_index)).collect();
    assert_eq!(chunks, [("test-00", "chunk-b", 2), ("train-00", "chunk-a", 0)]);
    assert_eq!(manifest.chunks[0].run.as_ref().unwrap()["wall_s"], 12);
    let files: Vec<&str> = manifest.files.iter().map(|f| f.path.as_str()).collect();
    assert_eq!(
        files,
        [
            "test-00/subjects.csv.gz",
            "test-00/study.toml",
            "test-00/run.json",
            "train-00/subjects.csv.gz",
            "train-00/study.toml"
        ]
    );
    assert_eq!(build_manifest(&db).unwrap().1.rows(), 5, "the merged dataset");
    assert_eq!(check_manifest(&db).unwrap(), manifest);

    // A changed file, and a chunk the manifest does not know, are named.
    std::fs::write(db.join("train-00/study.toml"), "changed").unwrap();
    exported_chunk(
        &dir.path().join("c"),
        &STUDY.replace("chunk-a", "chunk-c").replace("seed = 11", "seed = 12"),
        1,
        &db.join("train-01"),
    )
    .await;
    let problems = check_manifest(&db).unwrap_err();
    assert_eq!(problems.len(), 2, "{problems:#?}");
    assert!(problems[0].contains("train-00/study.toml: 7 bytes"), "{problems:#?}");
    assert!(problems[1].contains("train-01: a chunk the manifest does not list"), "{problems:#?}");
    // A chunk of another seed is refused, naming it; the manifest on disk stays as it was.
    std::fs::write(db.join("train-00/study.toml"), StudyFile::from_toml(STUDY).unwrap().to_toml()).unwrap();
    let refused = write_manifest(&db).unwrap_err();
    assert!(refused.contains("not one database") && refused.contains("train-01/subjects.csv.gz"), "{refused}");
    assert!(refused.contains("seed is `12`"), "{refused}");
    assert_eq!(check_manifest(&db).unwrap_err().len(), 1, "only the unlisted chunk");
}
