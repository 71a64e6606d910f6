//! The dataset layout at its boundary: a good file round-trips through the writer, and a bad one
//! is refused with every problem, each naming its line and column.

use analysis::{Dataset, DatasetProblem, Split, SubjectRecord};
use std::collections::BTreeMap;

const HEADER: &str =
    "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml,LCA_ptt_ff_ms,LCA-Fem_ptt_d_ms,r_f";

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
    assert_eq!(dataset.column("LCA-Fem_ptt_d_ms").unwrap(), [None, Some(-12.5), Some(10.0)]);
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
    assert!(header.ends_with(",LRad-RRad_ptt_dat_ms,heart.e_max"), "{header}");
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
