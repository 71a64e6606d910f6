//! Tests of the farm's wire types: JSON round trips in the doc's shapes, and validation that
//! catches each bad case with its path.

use super::*;

fn provenance() -> Provenance {
    Provenance {
        code_version: "0.1.0 (git abc1234)".into(),
        host: "node1".into(),
        worker_id: "node1-42-0123abcd".into(),
        wall_time_s: 12.5,
        discretization: "paper-train".into(),
        time_step_s: 1e-5,
        beats: 11,
        elements: 321,
        stability_retries: 0,
    }
}

fn site_timings(value: f64) -> SiteTimings {
    let t = Timing::Value(value);
    SiteTimings {
        ptt_ff_ms: t.clone(),
        ptt_p_ms: t.clone(),
        ptt_d_ms: t.clone(),
        dat_ms: Timing::Missing { missing: "no_notch".into() },
        pat_ff_ms: t.clone(),
        pat_p_ms: t.clone(),
        pat_d_ms: t.clone(),
        pat_dat_ms: t,
    }
}

pub(crate) fn simulate_result(samples: usize) -> SimulateResult {
    let series = |scale: f64| (0..samples).map(|i| scale * (1.0 + i as f64 / samples as f64)).collect::<Vec<_>>();
    let difference = Timing::Value(40.0);
    SimulateResult {
        provenance: provenance(),
        summary: [("aortic_root_pressure_max_mmhg".to_string(), 120.0)].into_iter().collect(),
        timings: ppg_sensors::SENSOR_KEYS.iter().map(|s| (s.to_string(), site_timings(80.0))).collect(),
        differences: ppg_sensors::PAIR_NAMES
            .iter()
            .map(|d| {
                let diff = Differences {
                    ff_ms: difference.clone(),
                    p_ms: difference.clone(),
                    d_ms: difference.clone(),
                    dat_ms: difference.clone(),
                };
                (d.to_string(), diff)
            })
            .collect(),
        targets: Targets { apwv_m_s: 7.5, dbp_mmhg: 75.0, sbp_mmhg: 120.0, sv_ml: 70.0 },
        acceptance: Acceptance {
            accepted: false,
            reasons: vec![AcceptanceReason { criterion: "sbp_range".into(), detail: "SBP 200 mmHg > 180".into() }],
            reflection_coefficient: Some(0.1),
            brachial_probes: vec![BrachialProbe {
                position: 0.5,
                left_sbp_mmhg: 130.0,
                left_dbp_mmhg: 75.0,
                right_sbp_mmhg: 129.0,
                right_dbp_mmhg: 75.5,
            }],
        },
        path_length_cm: ppg_sensors::SENSOR_KEYS.iter().map(|s| (s.to_string(), 20.0)).collect(),
        hr_bpm: 70.0,
        waveforms: Some(Waveforms {
            sample_interval_s: 1e-3,
            samples,
            sites: vec![SiteWaveform {
                name: "left_carotid".into(),
                pressure_pa: series(1.2e4),
                flow_m3_s: series(1e-5),
                area_m2: series(3e-5),
            }],
        }),
    }
}

fn round_trip<T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug>(value: &T) {
    let text = serde_json::to_string(value).unwrap();
    let back: T = serde_json::from_str(&text).unwrap();
    assert_eq!(&back, value, "{text}");
}

#[test]
fn lifecycle_messages_round_trip_in_the_documented_shapes() {
    let spec = JobSpec::Noop(NoopSpec { payload_bytes: 10, fail: Some(NoopFailure::Crash), work_ms: 0 });
    let leased = LeaseResponse::Leased(Lease {
        job_id: 17,
        lease_token: "0123456789abcdef0123456789abcdef".into(),
        lease_expires_in_s: 60.0,
        heartbeat_interval_s: 15.0,
        attempt: 1,
        spec,
    });
    round_trip(&leased);
    let json = serde_json::to_value(&leased).unwrap();
    assert_eq!(json["status"], "leased");
    assert_eq!(json["spec"]["kind"], "noop");
    assert_eq!(json["spec"]["fail"], "crash");
    assert_eq!(serde_json::to_value(LeaseResponse::Done).unwrap(), serde_json::json!({"status": "done"}));
    round_trip(&LeaseResponse::Wait { retry_after_s: 5.0 });
    let LeaseResponse::Leased(one) = leased else { unreachable!() };
    let batch = LeaseResponse::LeasedBatch { leases: vec![one.clone(), Lease { job_id: 18, ..one }] };
    round_trip(&batch);
    let json = serde_json::to_value(&batch).unwrap();
    assert_eq!(json["status"], "leased_batch");
    assert_eq!(json["leases"][1]["job_id"], 18);
    assert_eq!(json["leases"][0]["spec"]["kind"], "noop");
    let dup = CompleteOutcome::Duplicate { checksum_matches: true };
    assert_eq!(
        serde_json::to_value(&dup).unwrap(),
        serde_json::json!({"outcome": "duplicate", "checksum_matches": true})
    );
    round_trip(&FailOutcome::RetryScheduled { not_before_in_s: 30.0 });
    assert_eq!(serde_json::to_value(FailOutcome::Failed).unwrap(), serde_json::json!({"outcome": "failed"}));
    assert_eq!(serde_json::to_value(ReleaseOutcome::Released).unwrap(), serde_json::json!({"outcome": "released"}));
}

#[test]
fn simulate_spec_and_results_round_trip() {
    let spec = JobSpec::Simulate(SimulateSpec {
        study: "demo".into(),
        subject_index: 3,
        split: Split::Train,
        discretization: Preset::PaperTrain,
        beats: 11,
        time_step_s: None,
        subject: serde_json::json!({"format": "pulsefarm-subject/1"}),
    });
    round_trip(&spec);
    let json = serde_json::to_value(&spec).unwrap();
    assert_eq!(json["discretization"], "paper-train");
    assert_eq!(json["split"], "train");
    let result = JobResult::Simulate(simulate_result(20));
    round_trip(&result);
    let json = serde_json::to_value(&result).unwrap();
    assert_eq!(json["timings"]["LCA"]["dat_ms"], serde_json::json!({"missing": "no_notch"}));
    assert_eq!(json["timings"]["LCA"]["ptt_ff_ms"], 80.0);
    assert!(result.validate().is_empty(), "{:?}", result.validate());
    let noop = JobResult::Noop(NoopResult { provenance: provenance(), payload: "xxxx".into() });
    round_trip(&noop);
    assert!(noop.validate().is_empty());
}

fn problems_of(result: SimulateResult) -> Vec<String> {
    JobResult::Simulate(result).validate().iter().map(|p| p.to_string()).collect()
}

#[test]
fn validation_names_each_bad_case_by_path() {
    let mut bad = simulate_result(20);
    bad.waveforms.as_mut().unwrap().sites[0].flow_m3_s[3] = f64::NAN;
    bad.waveforms.as_mut().unwrap().sites[0].area_m2.pop();
    bad.hr_bpm = f64::INFINITY;
    bad.targets.sv_ml = f64::NEG_INFINITY;
    bad.timings.get_mut("LCA").unwrap().ptt_p_ms = Timing::Value(f64::NAN);
    bad.timings.insert("Nose".into(), site_timings(1.0));
    bad.summary.insert("x".into(), f64::NAN);
    bad.acceptance.brachial_probes[0].right_dbp_mmhg = f64::NAN;
    let problems = problems_of(bad);
    for expected in [
        "result.waveforms.sites[0].flow_m3_s[3]: NaN is not a finite number",
        "result.waveforms.sites[0].area_m2: 19 values; `samples` says 20",
        "result.hr_bpm: inf is not a finite number",
        "result.targets.sv_ml: -inf is not a finite number",
        "result.timings.LCA.ptt_p_ms: NaN is not a finite number",
        "result.summary.x: NaN is not a finite number",
        "result.acceptance.brachial_probes.0.right_dbp_mmhg: NaN is not a finite number",
    ] {
        assert!(problems.iter().any(|p| p == expected), "missing {expected:?} in {problems:#?}");
    }
    assert!(problems.iter().any(|p| p.starts_with("result.timings.Nose: unknown key")), "{problems:#?}");
    let mut without = simulate_result(20);
    without.waveforms = None;
    assert_eq!(problems_of(without), ["result.waveforms: missing: a simulate result carries its waveforms"]);
}

#[test]
fn validation_enforces_the_documented_bounds() {
    let too_short = problems_of(simulate_result(5));
    assert!(too_short.iter().any(|p| p.starts_with("result.waveforms.samples: 5 samples")), "{too_short:?}");
    let too_long = problems_of(simulate_result(MAX_SAMPLES + 1));
    assert!(too_long.iter().any(|p| p.starts_with("result.waveforms.samples: 5001 samples")), "{too_long:?}");
    let mut unknown = simulate_result(20);
    let sites = &mut unknown.waveforms.as_mut().unwrap().sites;
    sites[0].name = "left_ear".into();
    sites.push(sites[0].clone());
    let problems = problems_of(unknown);
    assert!(problems.iter().any(|p| p.starts_with("result.waveforms.sites[0].name: unknown site")), "{problems:?}");
    assert!(problems.iter().any(|p| p.contains("appears twice")), "{problems:?}");
    let mut many = simulate_result(20);
    let sites = &mut many.waveforms.as_mut().unwrap().sites;
    *sites = vec![sites[0].clone(); MAX_SITES + 1];
    assert!(problems_of(many).iter().any(|p| p.starts_with("result.waveforms.sites: 33 sites")));
    let mut interval = simulate_result(20);
    interval.waveforms.as_mut().unwrap().sample_interval_s = 0.0;
    assert!(problems_of(interval).iter().any(|p| p.starts_with("result.waveforms.sample_interval_s")));
}

#[test]
fn unknown_fields_and_kinds_are_refused_by_the_reader() {
    let extra = r#"{"lease_token": "x", "permanent": false, "error": "e", "extra": 1}"#;
    assert!(serde_json::from_str::<FailRequest>(extra).is_err());
    let kind = r#"{"kind": "quantum", "provenance": {}}"#;
    assert!(serde_json::from_str::<JobResult>(kind).is_err());
    // JSON has no literal for non-finite numbers, and an overflowing one is refused.
    assert!(
        serde_json::from_str::<Targets>(r#"{"apwv_m_s": 1e999, "dbp_mmhg": 1, "sbp_mmhg": 1, "sv_ml": 1}"#).is_err()
    );
}

const DEMO: &str = r#"
name = "demo"
seed = 2019
train_subjects = 20
test_subjects = 5
beats = 11
train_discretization = "paper-train"
test_discretization = "paper-test"
[population]
heart_rate_per_min = { mean = 75.0, percent = 35.0 }
aortic_stiffening = { low = 1.0, high = 2.0 }
minimum_heart_rate_per_min = 40.0
"#;

#[test]
fn study_file_reads_defaults_and_round_trips() {
    let study = StudyFile::from_toml(DEMO).unwrap();
    assert_eq!(study.max_attempts, 3);
    assert_eq!(study.total_subjects(), 25);
    assert_eq!(
        study.population["heart_rate_per_min"],
        PopulationOverride::RelativeNormal { mean: 75.0, percent: 35.0 }
    );
    assert_eq!(study.population["aortic_stiffening"], PopulationOverride::Uniform { low: 1.0, high: 2.0 });
    assert_eq!(study.population["minimum_heart_rate_per_min"], PopulationOverride::Number(40.0));
    assert_eq!(StudyFile::from_toml(&study.to_toml()).unwrap(), study);
    round_trip(&study);
}

#[test]
fn study_file_lists_every_problem() {
    let bad = DEMO
        .replace("\"demo\"", "\"bad name!\"")
        .replace("beats = 11", "beats = 1")
        .replace("seed = 2019", "seed = 1\nmax_attempts = 0\ntime_step_s = -1.0");
    let Err(StudyFileError::Invalid(problems)) = StudyFile::from_toml(&bad) else { panic!("accepted {bad}") };
    assert_eq!(problems.len(), 4, "{problems:#?}");
    for field in ["name:", "beats:", "max_attempts:", "time_step_s:"] {
        assert!(problems.iter().any(|p| p.starts_with(field)), "{field} in {problems:#?}");
    }
    let none =
        DEMO.replace("train_subjects = 20", "train_subjects = 0").replace("test_subjects = 5", "test_subjects = 0");
    assert!(matches!(StudyFile::from_toml(&none), Err(StudyFileError::Invalid(p)) if p[0].contains("no subjects")));
    let endless = DEMO.replace("beats = 11", "beats = 1000000");
    let Err(StudyFileError::Invalid(problems)) = StudyFile::from_toml(&endless) else { panic!() };
    assert_eq!(problems, ["beats: 1000000 — at most 1000 (the paper runs 11)"]);
    let typo = DEMO.replace("beats = 11", "beat = 11");
    let Err(StudyFileError::Parse(message)) = StudyFile::from_toml(&typo) else { panic!() };
    assert!(message.contains("beat"), "{message}");
}

#[test]
fn differing_fields_are_named() {
    let stored = StudyFile::from_toml(DEMO).unwrap();
    let mut other = stored.clone();
    assert!(stored.differing_fields(&other).is_empty());
    other.seed = 1;
    other.test_discretization = Preset::PaperTrain;
    other.population.remove("aortic_stiffening");
    other.population.insert("valve".into(), PopulationOverride::RelativeNormal { mean: 1.0, percent: 5.0 });
    assert_eq!(
        stored.differing_fields(&other),
        ["seed", "test_discretization", "population.aortic_stiffening", "population.valve"]
    );
}

#[test]
fn a_time_step_that_cannot_run_is_refused_before_any_job_exists() {
    // 5·10⁻⁴ s is far above the paper mesh's AB2 limit (≈ 2·10⁻⁵ s at the circle of Willis).
    let unstable = DEMO.replace("seed = 2019", "seed = 2019\ntime_step_s = 5e-4");
    let Err(StudyFileError::Invalid(problems)) = StudyFile::from_toml(&unstable) else { panic!("accepted") };
    assert_eq!(problems.len(), 1, "{problems:#?}");
    assert!(problems[0].starts_with("time_step_s:") && problems[0].contains("recording interval"), "{problems:#?}");
    let unstable = DEMO.replace("seed = 2019", "seed = 2019\ntime_step_s = 8e-5");
    let Err(StudyFileError::Invalid(problems)) = StudyFile::from_toml(&unstable) else { panic!("accepted") };
    assert!(problems.iter().all(|p| p.starts_with("time_step_s:") && p.contains("stability limit")), "{problems:#?}");
    assert!(problems.iter().any(|p| p.contains("train_discretization")), "{problems:#?}");
    // The pilot's 10⁻⁵ s runs; a fast preset chooses its own step and takes none.
    let pilot =
        DEMO.replace("seed = 2019", "seed = 2019\ntime_step_s = 1e-5").replace("\"paper-test\"", "\"paper-train\"");
    StudyFile::from_toml(&pilot).unwrap();
    let fast = DEMO.replace("\"paper-train\"", "\"fast-train\"").replace("\"paper-test\"", "\"fast-test\"");
    let study = StudyFile::from_toml(&fast).unwrap();
    assert_eq!((study.train_discretization, study.test_discretization), (Preset::FastTrain, Preset::FastTest));
    round_trip(&study);
    let Err(StudyFileError::Invalid(problems)) =
        StudyFile::from_toml(&fast.replace("seed = 2019", "seed = 2019\ntime_step_s = 1e-5"))
    else {
        panic!("accepted")
    };
    assert!(
        problems
            .iter()
            .all(|p| p.starts_with("time_step_s:") && p.contains("per subject") || p.contains("for each subject")),
        "{problems:#?}"
    );
    let unknown = DEMO.replace("\"paper-test\"", "\"fast\"");
    let Err(StudyFileError::Parse(message)) = StudyFile::from_toml(&unknown) else { panic!("accepted") };
    assert!(message.contains("fast-train") && message.contains("\"fast\""), "{message}");
}

#[test]
fn a_study_s_model_knobs_set_its_baseline_and_bad_ones_are_named() {
    let knobbed = format!("{DEMO}[model]\nlv_max_elastance_mmhg_per_ml = 3.2\nresistance_scale = 0.7\n");
    let study = StudyFile::from_toml(&knobbed).unwrap();
    let baseline = study.baseline().unwrap();
    assert_eq!(anatomy::knob("resistance_scale").unwrap().value(&baseline, anatomy::Tables::shared().unwrap()), 0.7);
    assert!(
        (anatomy::knob("lv_max_elastance_mmhg_per_ml").unwrap().value(&baseline, anatomy::Tables::shared().unwrap())
            - 3.2)
            .abs()
            < 1e-12
    );
    assert_eq!(StudyFile::from_toml(&study.to_toml()).unwrap(), study);
    round_trip(&study);
    // Without knobs the baseline is the calibrated one, and the stored form has no [model].
    let plain = StudyFile::from_toml(DEMO).unwrap();
    assert_eq!(plain.baseline().unwrap(), anatomy::Subject::baseline());
    assert!(!serde_json::to_string(&plain).unwrap().contains("model"));
    assert_eq!(plain.differing_fields(&study), ["model.lv_max_elastance_mmhg_per_ml", "model.resistance_scale"]);
    // An unknown knob and one out of bounds are both reported, with the file's other problems.
    let bad =
        format!("{}[model]\nlv_max_elastanse = 3.2\nresistance_scale = 9.0\n", DEMO.replace("beats = 11", "beats = 1"));
    let Err(StudyFileError::Invalid(problems)) = StudyFile::from_toml(&bad) else { panic!("accepted {bad}") };
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(problems.iter().any(|p| p.starts_with("model.lv_max_elastanse: unknown knob (known: ")), "{problems:#?}");
    assert!(problems.iter().any(|p| p.starts_with("model.resistance_scale: 9 is outside")), "{problems:#?}");
}

#[test]
fn a_chunk_places_its_subjects_in_the_seeds_sequence() {
    let chunk = StudyFile::from_toml(&DEMO.replace("seed = 2019", "seed = 2019\nfirst_index = 100")).unwrap();
    assert_eq!(chunk.subject_indices(), 100..125);
    assert_eq!(
        (chunk.split_of(100), chunk.split_of(119), chunk.split_of(120)),
        (Split::Train, Split::Train, Split::Test)
    );
    assert_eq!(StudyFile::from_toml(&chunk.to_toml()).unwrap(), chunk);
    let whole = StudyFile::from_toml(DEMO).unwrap();
    assert!(!whole.to_toml().contains("first_index"), "a whole study's file stays as it was");
    assert_eq!(whole.differing_fields(&chunk), ["first_index"]);
    // Name, counts and first index are not the population; seed, knobs and overrides are.
    let mut renamed = chunk.clone();
    renamed.name = "other".into();
    renamed.test_subjects = 1;
    assert_eq!(renamed.population_identity(), whole.population_identity());
    let mut reseeded = whole.clone();
    reseeded.seed = 2020;
    assert_ne!(reseeded.population_identity(), whole.population_identity());
    let mut tuned = whole.clone();
    tuned.model.insert("resistance_scale".into(), 1.1);
    assert_ne!(tuned.population_identity(), whole.population_identity());
    let past = DEMO.replace("seed = 2019", "seed = 2019\nfirst_index = 999999999999");
    let Err(StudyFileError::Invalid(problems)) = StudyFile::from_toml(&past) else { panic!() };
    assert!(problems[0].starts_with("first_index: 999999999999"), "{problems:?}");
}

#[test]
fn a_lease_request_asks_for_one_job_unless_it_says_how_many() {
    let old: LeaseRequest =
        serde_json::from_str(r#"{"worker_id": "w", "host": "h", "version": "0.1.0", "slots": 2}"#).unwrap();
    assert_eq!(old.jobs, 1);
    assert_eq!(serde_json::to_value(&old).unwrap().get("jobs"), None, "one job is the default, not written");
    let batch = LeaseRequest { jobs: 4, ..old };
    assert_eq!(serde_json::to_value(&batch).unwrap()["jobs"], 4);
    round_trip(&batch);
    assert_eq!(MAX_JOBS_PER_LEASE as usize, simulate::MAX_LANES);
}

#[test]
fn only_simulations_of_one_lockstep_preset_without_a_step_override_run_in_one_batch() {
    let spec = |discretization, time_step_s| SimulateSpec {
        study: "s".into(),
        subject_index: 0,
        split: Split::Train,
        discretization,
        beats: 11,
        time_step_s,
        subject: serde_json::json!({}),
    };
    let lockstep = spec(Preset::LockstepTrain, None);
    assert!(lockstep.runs_in_lockstep_with(&spec(Preset::LockstepTrain, None)));
    assert!(!lockstep.runs_in_lockstep_with(&spec(Preset::LockstepTest, None)));
    assert!(!lockstep.runs_in_lockstep_with(&spec(Preset::LockstepTrain, Some(1e-5))));
    let fast = spec(Preset::FastTrain, None);
    assert!(!fast.runs_in_lockstep_with(&fast.clone()), "fast-train chooses each subject's own plan");
}
