//! The dataset layout at its boundary: a good file round-trips through the writer, and a bad one
//! is refused with every problem, each naming its line and column.

use analysis::{Dataset, DatasetProblem, Split, SubjectRecord};
use std::collections::BTreeMap;

const HEADER: &str =
    "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml,LCA_ptt_ff_ms,LCA_Fem_ptt_d_ms,r_f";

#[test]
fn a_good_file_reads_with_missing_cells_and_round_trips() {
    let text = format!(
        "{HEADER}\n\
         7,train,true,72.5,6.1,78,121,70.2,61.25,,0.12\n\
         8,test,false,80,7.0,81,130,65,,-12.5,\n\
         \"s,9\",test,1,90,7.5,85,135,60,55,10,0.3\n"
    );
    let dataset = Dataset::from_csv(&text).unwrap();
    assert_eq!(dataset.rows(), 3);
    assert_eq!(
        (dataset.subject(2), dataset.split(0), dataset.accepted(1), dataset.accepted(2)),
        ("s,9", Split::Train, false, true)
    );
    assert_eq!(dataset.column("LCA_ptt_ff_ms").unwrap(), [Some(61.25), None, Some(55.0)]);
    assert_eq!(dataset.column("LCA_Fem_ptt_d_ms").unwrap(), [None, Some(-12.5), Some(10.0)]);
    assert_eq!(dataset.column("r_f").unwrap()[1], None, "a sampled parameter column, read as numbers");
    let written = dataset.to_csv();
    assert_eq!(Dataset::from_csv(&written).unwrap(), dataset);
    assert!(written.starts_with(HEADER));
    assert!(written.contains("\n7,train,true,72.5,6.1,78,121,70.2,61.25,,0.12\n"));
}

#[test]
fn every_kind_of_problem_is_reported_with_its_line_and_column() {
    let text = "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sv_ml,LCA_ptt_FF_ms,x,x\n\
                1,train,true,70,6,80,70,1,2,3\n\
                2,validation,yes,abc,inf,80,70,1,2,3\n\
                ,train,true,70,6,80,70,1,2\n\
                1,,,70,6,80,NaN,1,2,3\n";
    let problems = Dataset::from_csv(text).unwrap_err().problems;
    let expected = [
        DatasetProblem::DuplicateColumn { column: "x".into() },
        DatasetProblem::UnknownTimingColumn { column: "LCA_ptt_FF_ms".into() },
        DatasetProblem::MissingColumn { column: "sbp_mmhg".into() },
        DatasetProblem::InvalidSplit { line: 3, value: "validation".into() },
        DatasetProblem::InvalidAccepted { line: 3, value: "yes".into() },
        DatasetProblem::NotANumber { line: 3, column: "hr_bpm".into(), value: "abc".into() },
        DatasetProblem::NonFinite { line: 3, column: "apwv_m_s".into(), value: f64::INFINITY },
        DatasetProblem::FieldCount { line: 4, expected: 10, found: 9 },
        DatasetProblem::Empty { line: 5, column: "split".into() },
        DatasetProblem::Empty { line: 5, column: "accepted".into() },
    ];
    for problem in &expected {
        assert!(problems.contains(problem), "missing {problem:?} in {problems:#?}");
    }
    assert!(problems
        .iter()
        .any(|p| matches!(p, DatasetProblem::NonFinite { line: 5, column, .. } if column == "sv_ml")));
    assert!(problems.contains(&DatasetProblem::DuplicateSubject { line: 5, subject: "1".into(), first: 2 }));
    let message = Dataset::from_csv(text).unwrap_err().to_string();
    assert!(message.contains("line 3, column `split`: `validation` is neither `train` nor `test`"), "{message}");
    assert!(message.contains("header: required column `sbp_mmhg` is missing"), "{message}");
}

/// A simple CSV (no quotes) as its header and rows of cells.
fn cells_of(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines().map(|line| line.split(',').map(str::to_string).collect::<Vec<_>>());
    (lines.next().unwrap(), lines.collect())
}

#[test]
fn a_table_of_cells_reads_as_its_csv_does_with_the_same_problems() {
    let text =
        format!("{HEADER}\n7,train,true,72.5,6.1,78,121,70.2,61.25,,0.12\n8,test,false,80,7.0,81,130,65,,-12.5,\n");
    let (names, rows) = cells_of(&text);
    assert_eq!(Dataset::from_cells(names, rows).unwrap(), Dataset::from_csv(&text).unwrap());
    let bad = "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml\n\
               1,train,true,70,6,80,120,70\n\
               2,validation,true,abc,6,80,120,70\n\
               1,train,true,70,6,80,120\n";
    let (names, rows) = cells_of(bad);
    assert_eq!(Dataset::from_cells(names, rows).unwrap_err(), Dataset::from_csv(bad).unwrap_err());
}

#[test]
fn empty_subjects_no_rows_and_an_empty_text_are_refused() {
    let header_only = "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml\n";
    assert_eq!(Dataset::from_csv(header_only).unwrap_err().problems, [DatasetProblem::NoRows]);
    let empty_subject = format!("{header_only} ,train,true,1,2,3,4,5\n");
    assert_eq!(
        Dataset::from_csv(&empty_subject).unwrap_err().problems,
        [DatasetProblem::Empty { line: 2, column: "subject".into() }]
    );
    let missing_everything = Dataset::from_csv("").unwrap_err().problems;
    assert!(missing_everything.contains(&DatasetProblem::MissingColumn { column: "subject".into() }));
}

#[test]
fn records_build_the_export_layout() {
    let record = |subject: &str, ff: f64| SubjectRecord {
        subject: subject.into(),
        split: Split::Test,
        accepted: true,
        values: BTreeMap::from([
            ("hr_bpm".to_string(), 70.0),
            ("sv_ml".to_string(), 71.5),
            ("RFem_pat_dat_ms".to_string(), ff),
            ("heart.e_max".to_string(), 2.5),
        ]),
    };
    let dataset = Dataset::from_records(&[record("1", 410.0), record("2", 0.1 + 0.2)]).unwrap();
    let text = dataset.to_csv();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with("subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml,LCA_ptt_ff_ms,"));
    assert!(header.ends_with(",LRad_RRad_ptt_dat_ms,heart.e_max"), "{header}");
    assert_eq!(header.split(',').count(), 3 + 5 + 60 + 1);
    let back = Dataset::from_csv(&text).unwrap();
    assert_eq!(back.column("RFem_pat_dat_ms").unwrap()[1], Some(0.1 + 0.2), "shortest round-trip numbers");
    assert_eq!(back.column("apwv_m_s").unwrap(), [None, None]);
    let bad = Dataset::from_records(&[record("1", f64::NAN), record("1", 1.0)]).unwrap_err().problems;
    assert!(bad.iter().any(
        |p| matches!(p, DatasetProblem::NonFinite { line: 2, column, value } if column == "RFem_pat_dat_ms" && value.is_nan())
    ));
    assert!(bad.contains(&DatasetProblem::DuplicateSubject { line: 3, subject: "1".into(), first: 2 }));
}

/// Rows with provenance columns (seed, population id, code version) after the layout's columns.
fn chunk(rows: &[(u32, &str)], seed: &str) -> Dataset {
    let mut text = format!("{HEADER},seed,population_id,code_version\n");
    for (subject, split) in rows {
        text.push_str(&format!("{subject},{split},true,70,6,80,120,70,61,1,0.1,{seed},00ff,0.1.0 (git 1234567)\n"));
    }
    Dataset::from_csv(&text).unwrap()
}

#[test]
fn provenance_is_read_as_text_kept_whole_and_written_back() {
    let dataset = chunk(&[(1, "train"), (2, "test")], "2019");
    let provenance: Vec<(&str, &str)> = dataset.provenance().iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    assert_eq!(provenance, [("code_version", "0.1.0 (git 1234567)"), ("population_id", "00ff"), ("seed", "2019")]);
    assert!(dataset.column("seed").is_none(), "not a numeric column");
    assert_eq!(Dataset::from_csv(&dataset.to_csv()).unwrap(), dataset);
    // One dataset is one study's subjects.
    let mixed =
        format!("{HEADER},seed\n1,train,true,70,6,80,120,70,61,1,0.1,1\n2,train,true,70,6,80,120,70,61,1,0.1,2\n");
    assert_eq!(
        Dataset::from_csv(&mixed).unwrap_err().problems,
        [DatasetProblem::MixedProvenance { column: "seed".into(), values: vec!["1".into(), "2".into()] }]
    );
}

#[test]
fn chunks_of_one_database_merge_in_order_and_others_are_refused_naming_them() {
    let a = chunk(&[(1, "train"), (2, "train")], "2019");
    let b = chunk(&[(3, "test")], "2019");
    let merged = Dataset::merge(vec![("a".into(), a.clone()), ("b".into(), b.clone())]).unwrap();
    assert_eq!((merged.rows(), merged.subject(2), merged.split(2)), (3, "3", Split::Test));
    assert_eq!(merged.provenance(), a.provenance());
    assert_eq!(merged.column("LCA_ptt_ff_ms").unwrap(), [Some(61.0); 3]);

    let other_seed = chunk(&[(3, "test")], "2020");
    let refused = Dataset::merge(vec![("a".into(), a.clone()), ("c.csv".into(), other_seed)]).unwrap_err();
    assert_eq!(refused.0, "c.csv and a are not one database: seed is `2020` in c.csv and `2019` in a");
    let twice = Dataset::merge(vec![("a".into(), a.clone()), ("b".into(), b), ("a2".into(), a.clone())]).unwrap_err();
    assert_eq!(twice.0, "subject `1` is in both a and a2");
    let bare = Dataset::from_csv(&format!("{HEADER}\n9,train,true,70,6,80,120,70,61,1,0.1\n")).unwrap();
    let unnamed = Dataset::merge(vec![("a".into(), a.clone()), ("bare".into(), bare)]).unwrap_err();
    assert_eq!(unnamed.0, "bare and a are not one database: seed is none in bare and `2019` in a");
    let narrow = Dataset::from_csv("subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml,seed,population_id,code_version\n9,train,true,70,6,80,120,70,2019,00ff,0.1.0 (git 1234567)\n").unwrap();
    let layout = Dataset::merge(vec![("a".into(), a), ("narrow".into(), narrow)]).unwrap_err();
    assert!(
        layout.0.starts_with("narrow and a have different layouts: columns only in narrow: []; only in a: ["),
        "{}",
        layout.0
    );
}

/// Files of the first layout (`LCA-Fem_…` pair columns) read under the current names, and the
/// export's flags (`simulated`, `rejected_<criterion>`) read as 1/0.
#[test]
fn the_first_layouts_pair_names_and_the_exports_flags_are_read() {
    let old = format!("{}\n7,train,true,72.5,6.1,78,121,70.2,61.25,-3,0.12\n", HEADER.replace("LCA_Fem", "LCA-Fem"));
    let dataset = Dataset::from_csv(&old).unwrap();
    assert_eq!(dataset.column("LCA_Fem_ptt_d_ms").unwrap(), [Some(-3.0)]);
    assert_eq!(Dataset::from_csv(&old.replace("LCA-Fem", "LCA_Fem")).unwrap(), dataset, "the same dataset");
    let both = format!("{HEADER},LCA-Fem_ptt_d_ms\n7,train,true,72.5,6.1,78,121,70.2,61.25,-3,0.12,-3\n");
    let problems = Dataset::from_csv(&both).unwrap_err().problems;
    assert!(problems.contains(&DatasetProblem::DuplicateColumn { column: "LCA_Fem_ptt_d_ms".into() }), "{problems:?}");
    let flags = format!(
        "{HEADER},simulated,rejected_brachial_pp_above_100\n7,train,false,72.5,6.1,78,121,70.2,61.25,-3,0.12,true,true\n\
         8,train,false,,,,,,,,0.1,false,false\n"
    );
    let dataset = Dataset::from_csv(&flags).unwrap();
    assert_eq!(dataset.column("simulated").unwrap(), [Some(1.0), Some(0.0)]);
    assert_eq!(dataset.column("rejected_brachial_pp_above_100").unwrap(), [Some(1.0), Some(0.0)]);
    let bad = Dataset::from_csv(&flags.replace(",true,true", ",true,maybe")).unwrap_err().problems;
    assert!(matches!(&bad[0], DatasetProblem::NotANumber { line: 2, value, .. } if value == "maybe"), "{bad:?}");
}

/// A learning curve's training sets: the first n accepted training subjects, nested, the test
/// split untouched.
#[test]
fn a_training_cut_keeps_the_first_accepted_training_subjects_and_the_whole_test_split() {
    let mut text = format!("{HEADER}\n");
    for i in 0..10 {
        let split = if i < 7 { "train" } else { "test" };
        let accepted = if i == 1 { "false" } else { "true" };
        text.push_str(&format!("{i},{split},{accepted},70,6,80,120,70,60,,{i}\n"));
    }
    let dataset = Dataset::from_csv(&text).unwrap();
    let cut = dataset.with_training_subjects(3).unwrap();
    let subjects: Vec<&str> = (0..cut.rows()).map(|r| cut.subject(r)).collect();
    // Accepted training subjects 0, 2, 3; rejected 1 kept (never fitted); tests 7, 8, 9.
    assert_eq!(subjects, ["0", "1", "2", "3", "7", "8", "9"]);
    assert_eq!(
        cut.column("r_f").unwrap(),
        [Some(0.0), Some(1.0), Some(2.0), Some(3.0), Some(7.0), Some(8.0), Some(9.0)]
    );
    assert_ne!(cut.fingerprint(), dataset.fingerprint());
    assert_eq!(dataset.with_training_subjects(6).unwrap(), dataset, "all six accepted: the whole dataset");
    assert_eq!(dataset.with_training_subjects(7), None);
    assert_eq!(dataset.with_training_subjects(0), None);
}
