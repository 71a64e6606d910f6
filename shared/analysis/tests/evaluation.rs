//! The evaluation wired end to end on synthetic data: r and its BCa interval find a known
//! relationship and find none in noise; items are reproducible; a restart runs only what the log
//! lacks; a log of point fits alone is extended by a run with intervals; the log refuses another
//! run's header and drops a torn last line.

mod common;

use analysis::grid::{InputCombination, ModelKey, Setup, Target};
use analysis::results_log::{read_log, record_line, LogError, LogHeader};
use analysis::runner::{plan, replicate_items, run, total_items, EvaluationOptions, JackknifeChoice, ReplicateFits};
use analysis::summary::summarise;
use analysis::work::{ResultRecord, WorkKind};
use analysis::Dataset;
use common::synthetic_dataset;

fn key(inputs: &str, target: Target) -> ModelKey {
    ModelKey { setup: Setup::TransitTime { site: "LCA" }, inputs: InputCombination::parse(inputs).unwrap(), target }
}

fn small_options(bootstrap_reps: usize, jackknife_reps: usize) -> EvaluationOptions {
    EvaluationOptions {
        bootstrap_reps,
        jackknife: JackknifeChoice::Partial { reps: jackknife_reps, corrected: false },
        study_seed: 11,
        ..EvaluationOptions::default()
    }
}

#[test]
fn bca_intervals_find_a_known_relationship_and_none_in_noise() {
    let dataset = synthetic_dataset(80, 40, 9, 1);
    let models =
        plan(&dataset, &[key("ff", Target::AorticPulseWaveVelocity), key("p", Target::AorticPulseWaveVelocity)])
            .unwrap();
    let options = small_options(30, 15);
    let records = run(&dataset, &models, &options, 2, Vec::new(), &mut |_, _| {}, &mut |_| Ok(())).unwrap();
    assert_eq!(records.len(), 2 * (1 + 30 + 15));
    let summaries = summarise(&models, &records, &options);
    let (informative, noise) = (&summaries[0], &summaries[1]);
    for s in &summaries {
        assert!(s.problems.is_empty(), "{}: {:?}", s.key.name(), s.problems);
        assert_eq!((s.bootstrap_used, s.jackknife_used), (30, 15));
    }
    let r = informative.r.unwrap();
    let interval = informative.interval.unwrap();
    assert!(r > 0.97, "aPWV from its own PTT: r = {r}");
    assert!(interval.low > 0.9 && interval.low <= interval.high && interval.high <= 1.0, "{interval:?}");
    let r_noise = noise.r.unwrap();
    let noise_interval = noise.interval.unwrap();
    assert!(r_noise.abs() < 0.45, "aPWV from noise: r = {r_noise}");
    assert!(noise_interval.low < 0.3, "{noise_interval:?}");
    assert_eq!(informative.left_out.not_accepted, 13, "every 9th of 120 rejected");
    assert_eq!(informative.train_rows + informative.test_rows, 120 - 13);
}

#[test]
fn rows_lacking_an_input_are_left_out_and_counted() {
    let dataset = synthetic_dataset(30, 10, 0, 2);
    let models = plan(&dataset, &[key("DAT", Target::StrokeVolume), key("HR", Target::StrokeVolume)]).unwrap();
    assert_eq!((models[0].data.train_rows.len(), models[0].data.left_out.missing_train), (29, 1));
    assert_eq!((models[1].data.train_rows.len(), models[1].data.left_out.missing_train), (30, 0));
    let only_lca = Dataset::from_csv(
        "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml,LCA_ptt_ff_ms\n1,train,true,70,6,80,120,70,50\n",
    )
    .unwrap();
    let absent = ModelKey { setup: Setup::TransitTime { site: "RFem" }, ..key("ff", Target::StrokeVolume) };
    let refused = plan(&only_lca, &[absent.clone(), key("ff", Target::StrokeVolume)]).unwrap_err();
    assert_eq!(refused.len(), 1);
    assert_eq!(refused[0].to_string(), "model PTT_RFem/ff/SV: the dataset has no column `RFem_ptt_ff_ms`");
    let empty = plan(&dataset, &[absent]).unwrap();
    assert_eq!(
        (empty[0].data.train_rows.len(), empty[0].data.left_out.missing_train),
        (0, 30),
        "an empty exported column"
    );
}

#[test]
fn a_restart_runs_only_the_items_the_log_lacks_and_reproduces_them() {
    let dataset = synthetic_dataset(40, 20, 0, 3);
    let models = plan(&dataset, &[key("ff+HR", Target::DiastolicPressure)]).unwrap();
    let options = small_options(4, 3);
    assert_eq!(total_items(&models, &options), 8);
    let first = run(&dataset, &models, &options, 2, Vec::new(), &mut |_, _| {}, &mut |_| Ok(())).unwrap();
    let header = LogHeader::new(&dataset.fingerprint(), &options);
    let mut log = header.to_line();
    let kept: Vec<&ResultRecord> =
        first.iter().filter(|r| matches!(r.kind, WorkKind::Point | WorkKind::Bootstrap { rep: 1 })).collect();
    for record in &kept {
        log.push_str(&record_line(record));
    }
    log.push_str("{\"model\":\"PTT_LCA/ff+HR/DBP\",\"kind\":\"boo");
    let previous = read_log(&log, &header).unwrap();
    assert_eq!(previous.len(), 2, "the torn last line is dropped");
    let mut ran = Vec::new();
    let mut last_progress = (0, 0);
    let second =
        run(&dataset, &models, &options, 1, previous, &mut |done, total| last_progress = (done, total), &mut |done| {
            ran.push(done.record.kind);
            Ok(())
        })
        .unwrap();
    assert_eq!(ran.len(), 6);
    assert!(!ran.contains(&WorkKind::Point) && !ran.contains(&WorkKind::Bootstrap { rep: 1 }));
    assert_eq!(last_progress, (8, 8));
    let mut a: Vec<String> = first.iter().map(record_line).collect();
    let mut b: Vec<String> = second.iter().map(record_line).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b, "every item gives the same record whichever run, thread or order computes it");
}

#[test]
fn a_log_of_point_fits_alone_is_extended_by_a_run_with_intervals() {
    let dataset = synthetic_dataset(40, 20, 0, 7);
    let models = plan(&dataset, &[key("ff", Target::SystolicPressure), key("p+HR", Target::StrokeVolume)]).unwrap();
    let points_only = small_options(0, 0);
    let points = run(&dataset, &models, &points_only, 2, Vec::new(), &mut |_, _| {}, &mut |_| Ok(())).unwrap();
    assert_eq!(points.len(), 2);
    let mut log = LogHeader::new(&dataset.fingerprint(), &points_only).to_line();
    for record in &points {
        log.push_str(&record_line(record));
    }
    for options in [
        small_options(4, 3),
        EvaluationOptions { replicate_fits: ReplicateFits::FixedHyperparameters, ..small_options(4, 3) },
    ] {
        let header = LogHeader::new(&dataset.fingerprint(), &options);
        let previous = read_log(&log, &header).unwrap();
        assert_eq!(previous, points, "the point fits are kept under {:?}", options.replicate_fits);
        let mut ran = Vec::new();
        let extended = run(&dataset, &models, &options, 2, previous, &mut |_, _| {}, &mut |done| {
            ran.push(done.record.kind);
            Ok(())
        })
        .unwrap();
        assert_eq!(ran.len(), 2 * (4 + 3), "only the reps run");
        assert!(!ran.contains(&WorkKind::Point));
        let fresh = run(&dataset, &models, &options, 1, Vec::new(), &mut |_, _| {}, &mut |_| Ok(())).unwrap();
        let mut a: Vec<String> = extended.iter().map(record_line).collect();
        let mut b: Vec<String> = fresh.iter().map(record_line).collect();
        a.sort();
        b.sort();
        assert_eq!(a, b, "extending a points-only log gives a fresh run's records");
    }
    // Such a log holds point fits only; a rep in it is a corrupted log, not something to resume.
    let rep = ResultRecord { kind: WorkKind::Bootstrap { rep: 0 }, point: None, ..points[0].clone() };
    let corrupted = format!("{log}{}", record_line(&rep));
    let header = LogHeader::new(&dataset.fingerprint(), &small_options(4, 3));
    let refused = read_log(&corrupted, &header).unwrap_err();
    assert!(matches!(refused, LogError::BadLine { line: 4, .. }), "{refused}");
    // A log with intervals is still refused by a run with other reps.
    let with_reps = LogHeader::new(&dataset.fingerprint(), &small_options(4, 3)).to_line();
    assert!(matches!(
        read_log(&with_reps, &LogHeader::new(&dataset.fingerprint(), &small_options(0, 0))),
        Err(LogError::Mismatch { field: "bootstrap reps", .. })
    ));
}

#[test]
fn a_log_of_another_run_is_refused() {
    let dataset = synthetic_dataset(10, 5, 0, 4);
    let options = small_options(4, 3);
    let header = LogHeader::new(&dataset.fingerprint(), &options);
    let other = LogHeader::new(&synthetic_dataset(10, 5, 0, 5).fingerprint(), &options);
    assert!(matches!(
        read_log(&other.to_line(), &header),
        Err(LogError::Mismatch { field: "dataset fingerprint", .. })
    ));
    let more_reps = LogHeader::new(&dataset.fingerprint(), &small_options(5, 3));
    assert!(matches!(read_log(&more_reps.to_line(), &header), Err(LogError::Mismatch { field: "bootstrap reps", .. })));
    let fixed = EvaluationOptions { replicate_fits: ReplicateFits::FixedHyperparameters, ..options.clone() };
    let fixed = LogHeader::new(&dataset.fingerprint(), &fixed);
    assert!(matches!(read_log(&fixed.to_line(), &header), Err(LogError::Mismatch { field: "replicate fits", .. })));
    // A log written before the option existed is a refit log.
    let old = header.to_line().replace(r#""replicate_fits":"refit","#, "");
    assert!(!old.contains("replicate_fits"));
    assert_eq!(read_log(&old, &header).unwrap(), []);
    let garbage = format!("{}not json\n{{}}\n", header.to_line());
    assert!(matches!(read_log(&garbage, &header), Err(LogError::BadLine { line: 2, .. })));
    assert!(matches!(read_log("{}\n", &header), Err(LogError::NotALog { .. })));
    assert_eq!(read_log("", &header).unwrap(), []);
}

#[test]
fn the_handler_can_stop_a_run() {
    let dataset = synthetic_dataset(20, 10, 0, 6);
    let models = plan(&dataset, &[key("ff", Target::SystolicPressure), key("p", Target::SystolicPressure)]).unwrap();
    let outcome =
        run(&dataset, &models, &small_options(0, 0), 1, Vec::new(), &mut |_, _| {}, &mut |_| Err("disk full".into()));
    assert_eq!(outcome.unwrap_err().to_string(), "stopped: disk full");
}

/// A successful fit's record as a run would log it, without point details.
fn scored(model: &str, kind: WorkKind, r: f64, vanishing_length_scales: Vec<usize>) -> ResultRecord {
    ResultRecord { model: model.to_string(), kind, r: Some(r), error: None, point: None, vanishing_length_scales }
}

#[test]
fn one_sided_replicates_give_no_bca_interval_and_say_where_the_replicates_lie() {
    let dataset = synthetic_dataset(40, 20, 9, 1);
    let models = plan(&dataset, &[key("ff", Target::AorticPulseWaveVelocity)]).unwrap();
    let options = small_options(20, 5);
    let name = models[0].key.name();
    let record = |kind, r: f64| scored(&name, kind, r, Vec::new());
    let mut records = vec![record(WorkKind::Point, 0.99)];
    records.extend((0..20).map(|rep| record(WorkKind::Bootstrap { rep }, 0.90 + 0.004 * rep as f64)));
    records.extend(
        (0..5).map(|rep| record(WorkKind::Jackknife { rep, left_out: rep as usize }, 0.985 + 0.001 * rep as f64)),
    );
    let summary = &summarise(&models, &records, &options)[0];
    assert_eq!(summary.r, Some(0.99));
    assert!(summary.interval.is_none(), "BCa is undefined here: {:?}", summary.interval);
    let problem = summary.problems.join("; ");
    assert!(problem.contains("all 20 replicates lie on one side of the estimate 0.99"), "{problem}");
    assert!(problem.contains("every replicate lies below the estimate"), "{problem}");
    // MATLAB type 5 on 20 sorted values: 2.5 % → index 0 (0.900), 97.5 % → index 19 (0.976).
    assert!(problem.contains("95 % percentile interval is [0.9000, 0.9760]"), "{problem}");
}

/// A refit that ends with a vanishing length scale (the bootstrap duplicates' artefact) is kept
/// in the interval but named in the model's problems, by kind, with how many of how many.
#[test]
fn refits_with_a_vanishing_length_scale_are_counted_in_the_problems() {
    let dataset = synthetic_dataset(40, 20, 9, 1);
    let models = plan(&dataset, &[key("ff+p", Target::AorticPulseWaveVelocity)]).unwrap();
    let options = small_options(20, 5);
    let name = models[0].key.name();
    let record = |kind, r: f64, vanished: Vec<usize>| scored(&name, kind, r, vanished);
    let mut records = vec![record(WorkKind::Point, 0.9, Vec::new())];
    records.extend((0..20).map(|rep| {
        let vanished = if rep % 4 == 0 { vec![1] } else { Vec::new() };
        record(WorkKind::Bootstrap { rep }, 0.85 + 0.01 * (rep % 10) as f64, vanished)
    }));
    records.extend(
        (0..5).map(|rep| {
            record(WorkKind::Jackknife { rep, left_out: rep as usize }, 0.9 + 0.001 * rep as f64, Vec::new())
        }),
    );
    let summary = &summarise(&models, &records, &options)[0];
    assert_eq!(summary.bootstrap_used, 20, "the degenerate refits' r stay in the interval");
    assert!(summary.interval.is_some());
    assert_eq!(summary.problems.len(), 1, "{:?}", summary.problems);
    let problem = &summary.problems[0];
    assert!(
        problem.starts_with(
            "bootstrap refits with a vanishing length scale: 5 of 20 ended with a length scale below 0.001"
        ),
        "{problem}"
    );
    assert!(problem.contains("--replicate-fits fixed-hyperparameters"), "{problem}");

    // A point fit so is named with its input.
    records[0].vanishing_length_scales = vec![0];
    let summary = &summarise(&models, &records, &options)[0];
    let inputs = &models[0].data.input_columns;
    let expected = format!("point fit with a vanishing length scale: {} ended below 0.001 of its SD", inputs[0]);
    assert!(summary.problems.contains(&expected), "{:?}", summary.problems);
}

/// The cheaper reps: each keeps its point fit's θ̂ (even without warm starts) and refits β only,
/// so a rep's fit is the point fit's hyperparameters on resampled rows; its intervals stay close
/// to the refitting reps' on a known relationship.
#[test]
fn fixed_hyperparameter_reps_keep_the_point_fits_theta_and_give_close_intervals() {
    let dataset = synthetic_dataset(80, 40, 9, 1);
    let models = plan(&dataset, &[key("ff+p", Target::AorticPulseWaveVelocity)]).unwrap();
    let refit = small_options(30, 15);
    let fixed = EvaluationOptions {
        replicate_fits: ReplicateFits::FixedHyperparameters,
        warm_start_replicates: false,
        ..refit.clone()
    };
    let records = run(&dataset, &models, &refit, 2, Vec::new(), &mut |_, _| {}, &mut |_| Ok(())).unwrap();
    let points: Vec<ResultRecord> = records.iter().filter(|r| r.kind == WorkKind::Point).cloned().collect();
    let theta = points[0].point.as_ref().unwrap().hyperparameters.clone();
    let items = replicate_items(&models, &fixed, &points, &Default::default());
    assert_eq!(items.len(), 45);
    assert!(items.iter().all(|item| item.fixed_hyperparameters && item.warm_start.as_ref() == Some(&theta)));
    let fixed_records = run(&dataset, &models, &fixed, 2, points.clone(), &mut |_, _| {}, &mut |_| Ok(())).unwrap();
    let (a, b) = (&summarise(&models, &records, &refit)[0], &summarise(&models, &fixed_records, &fixed)[0]);
    assert_eq!(a.r, b.r, "the point fit is the same fit");
    let (a, b) = (a.interval.unwrap(), b.interval.unwrap());
    assert!((a.low - b.low).abs() < 0.02 && (a.high - b.high).abs() < 0.02, "{a:?} against {b:?}");
    // Without a point fit there is nothing to keep: the rep is an error, not a silent refit.
    let lone = analysis::work::WorkItem { warm_start: None, ..items[0].clone() };
    let done = analysis::work::execute(&dataset, &lone, &fixed.fit);
    assert!(done.record.error.unwrap().contains("carries none"));
}
