//! System tests: pulsefarm's binaries run as real processes, the way users run them.

mod analyze_faults;
mod calibrate;
mod calibration_tools;
mod crash_export;
mod database_tools;
mod farm;
mod run;
mod study;
mod tidy;

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The worker binary of the profile this test was built with (see [`workspace_binaries`]).
fn worker_binary() -> PathBuf {
    workspace_binaries().join("worker")
}

fn coordinator_binary() -> PathBuf {
    workspace_binaries().join("coordinator")
}

/// The directory of the workspace's binaries for the profile of this test, brought up to date
/// on first use by `cargo test --workspace --no-run` with that profile: the very build of the
/// README's test command, so that within it this is a no-op, and the binaries have the
/// workspace's features (a `cargo build -p worker` alone resolves fewer features of serde and
/// so compiled it, and every crate above it, a second time).
fn workspace_binaries() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let exe = std::env::current_exe().expect("the test knows where it is");
        let profile_dir = exe.parent().and_then(|deps| deps.parent()).expect("target/<profile>/deps");
        let profile = match profile_dir.file_name().unwrap().to_str().unwrap() {
            "debug" => "dev".to_string(),
            other => other.to_string(),
        };
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["test", "--workspace", "--no-run", "--quiet", "--profile", &profile])
            .status()
            .expect("cargo runs");
        assert!(status.success(), "building the workspace's binaries failed");
        profile_dir.to_path_buf()
    })
    .clone()
}

/// SplitMix64 (`random_streams`) on [0, 1), its top 53 bits: the kill times and fault draws of
/// the tests that kill processes at random moments.
fn uniform(state: &mut u64) -> f64 {
    (random_streams::splitmix64(state) >> 11) as f64 / (1u64 << 53) as f64
}

fn worker(args: &[&str]) -> Output {
    Command::new(worker_binary()).args(args).output().expect("the worker starts")
}

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pulsefarm-system-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn verify_writes_one_csv_per_site_and_the_metrics() {
    let out = scratch_dir("ibif");
    let output = worker(&["verify", "ibif", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&output.stderr));
    for site in ["aorta_mid", "junction", "iliac_mid"] {
        let text = std::fs::read_to_string(out.join(format!("{site}.csv"))).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t_s,p_pa,q_m3_s,a_m2"));
        let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 1100, "{site}: one row per ms of the 1.1 s cycle");
        assert_eq!(rows[0][0], 0.0);
        assert!(rows.iter().all(|r| r.len() == 4 && r.iter().all(|v| v.is_finite())));
        let pressure_mmhg: Vec<f64> = rows.iter().map(|r| r[1] / 133.322).collect();
        let max = pressure_mmhg.iter().cloned().fold(f64::MIN, f64::max);
        assert!((100.0..150.0).contains(&max), "{site}: systolic {max} mmHg");
    }
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(metrics["case"], "ibif");
    assert_eq!(metrics["passed"], true);
    assert!(metrics["wall_time_s"].as_f64().unwrap() > 0.0);
    assert!(metrics["mass_balance"]["relative_error"].as_f64().unwrap() < 1e-8);
    assert_eq!(metrics["benchmark"].as_array().unwrap().len(), 3);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_unknown_case_is_a_clear_error() {
    let out = scratch_dir("unknown");
    let output = worker(&["verify", "aorta", "--out", out.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("unknown case \"aorta\"") && stderr.contains("cca"), "{stderr}");
}

#[test]
fn a_bad_time_step_is_refused_before_running() {
    let out = scratch_dir("dt");
    let output = worker(&["verify", "cca", "--out", out.to_str().unwrap(), "--time-step", "-1e-5"]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--time-step"));
}

#[test]
fn a_diverging_run_exits_non_zero_naming_where_and_when() {
    let out = scratch_dir("diverge");
    let output = worker(&["verify", "cca", "--out", out.to_str().unwrap(), "--time-step", "5e-3", "--cycles", "2"]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("t = ") && (stderr.contains("common_carotid_artery") || stderr.contains("boundary")),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn simulate_runs_the_whole_circulation_and_writes_its_summary() {
    // Two beats at a coarse step: a smoke run of the real process, not a calibrated result.
    let out = scratch_dir("simulate");
    let output = worker(&[
        "simulate",
        "--subject",
        "baseline",
        "--beats",
        "2",
        "--time-step",
        "1e-5",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "hr_bpm",
        "sv_ml",
        "co_l_min",
        "aortic_sbp_mmhg",
        "aortic_dbp_mmhg",
        "aortic_mbp_mmhg",
        "brachial_left_sbp_mmhg",
        "brachial_left_dbp_mmhg",
        "brachial_right_sbp_mmhg",
        "brachial_right_dbp_mmhg",
        "apwv_m_s",
        "lvedp_mmhg",
        "ra_mean_mmhg",
        "pa_sbp_mmhg",
        "pa_dbp_mmhg",
        "pep_ms",
        "lvet_ms",
        "peak_aortic_flow_ml_s",
        "time_to_peak_flow_ms",
        "regurgitant_volume_ml",
        "coronary_flow_fraction",
        "blood_volume_drift_rel",
        "periodicity_rel",
        "wall_time_s",
        "steps",
    ] {
        let value = summary[key].as_f64().unwrap_or_else(|| panic!("summary.json lacks {key}"));
        assert!(value.is_finite(), "{key} = {value}");
    }
    assert_eq!(summary["hr_bpm"].as_f64().unwrap().round(), 75.0);
    // The database row: PTT/PAT of every fiducial at the paper's sites, differences, targets,
    // acceptance and path lengths.
    for site in ["LCA", "RCA", "LRad", "RRad", "RFem", "LFem"] {
        for key in ["ptt_ff_ms", "ptt_p_ms", "ptt_d_ms", "dat_ms", "pat_ff_ms", "pat_p_ms", "pat_d_ms", "pat_dat_ms"] {
            let value = &summary["timings"][site][key];
            assert!(
                value.as_f64().is_some_and(f64::is_finite) || value["missing"].is_string(),
                "{site} {key}: {value}"
            );
        }
        assert!(summary["path_length_cm"][site].as_f64().unwrap() > 10.0);
    }
    let foot = summary["timings"]["LCA"]["ptt_ff_ms"].as_f64().unwrap();
    assert!((10.0..80.0).contains(&foot), "carotid foot PTT {foot} ms");
    for setup in ["LCA-Fem", "LCA-RCA", "LRad-RRad"] {
        assert!(summary["differences"][setup].is_object(), "{setup}");
    }
    for key in ["apwv_m_s", "dbp_mmhg", "sbp_mmhg", "sv_ml"] {
        assert!(summary["targets"][key].as_f64().is_some_and(f64::is_finite), "{key}");
    }
    assert!(summary["acceptance"]["accepted"].is_boolean());
    assert!(summary["acceptance"]["reflection_coefficient"].as_f64().is_some_and(f64::is_finite));
    assert!(summary["blood_volume_drift_rel"].as_f64().unwrap().abs() < 1e-9);
    let sv = summary["sv_ml"].as_f64().unwrap();
    assert!((30.0..150.0).contains(&sv), "stroke volume {sv} mL");
    for name in [
        "aortic_root",
        "aortic_arch",
        "left_carotid",
        "right_carotid",
        "left_brachial",
        "right_brachial",
        "left_radial",
        "right_radial",
        "left_femoral",
        "right_femoral",
    ] {
        let text = std::fs::read_to_string(out.join(format!("{name}.csv"))).unwrap();
        assert!(text.starts_with("t_s,p_pa,q_m3_s,a_m2\n"), "{name}");
        assert!(text.lines().count() > 7000, "{name}: one row per 0.1 ms of the 0.8 s beat");
    }
    for chamber in ["left_atrium", "left_ventricle", "right_atrium", "right_ventricle"] {
        let text = std::fs::read_to_string(out.join(format!("{chamber}.csv"))).unwrap();
        assert!(text.starts_with("t_s,p_pa,v_m3\n"), "{chamber}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn simulate_refuses_an_unknown_subject_and_too_few_beats() {
    let out = scratch_dir("simulate-bad");
    let output = worker(&["simulate", "--subject", "nobody", "--out", out.to_str().unwrap()]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("unknown subject \"nobody\""));
    let output = worker(&["simulate", "--subject", "baseline", "--beats", "1", "--out", out.to_str().unwrap()]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--beats must be at least 2"));
}

#[test]
fn a_bad_subject_file_gets_one_error_listing_every_problem() {
    let dir = scratch_dir("subject-file");
    std::fs::create_dir_all(&dir).unwrap();
    let output = worker(&["subject", "baseline"]);
    assert!(output.status.success());
    let mut subject: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    subject["heart"]["chambers"]["left_ventricle"]["max_elastance_pa_m3"] = serde_json::json!(-5.0);
    subject["heart"]["valves"]["mitral"]["effective_length_m"] = serde_json::json!(0.0);
    subject["pressures"].as_object_mut().unwrap().remove("zero_flow_pa");
    // A misspelt key beside the real one, and a 1 ns beat.
    subject["heart"]["chambers"]["left_ventricle"]["max_elastanse_pa_m3"] = serde_json::json!(4.0e8);
    subject["beats"][0]["duration_s"] = serde_json::json!(1e-9);
    let path = dir.join("bad.json");
    std::fs::write(&path, subject.to_string()).unwrap();
    let output = worker(&["simulate", "--subject", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("5 problem(s)"), "{stderr}");
    for problem in [
        "heart.chambers.left_ventricle.max_elastance_pa_m3: -5 is outside 100000 ≤ v ≤ 10000000000",
        "heart.chambers.left_ventricle.max_elastanse_pa_m3: unknown key (did you mean max_elastance_pa_m3?)",
        "heart.valves.mitral.effective_length_m: 0 is outside 0.0001 ≤ v ≤ 0.1",
        "beats[0].duration_s: 0.000000001 is outside 0.2 ≤ v ≤ 3",
        "pressures.zero_flow_pa: missing",
    ] {
        assert!(stderr.contains(problem), "{problem} not in {stderr}");
    }
    assert!(!stderr.contains("panicked"));
    assert!(!dir.join("out").join("summary.json").exists(), "nothing is written for a bad subject");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_diverging_subject_run_exits_non_zero_naming_the_segment_and_time() {
    let out = scratch_dir("simulate-diverge");
    let output = worker(&[
        "simulate",
        "--subject",
        "baseline",
        "--beats",
        "2",
        "--time-step",
        "1e-4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("the simulation failed") && stderr.contains("segment") && stderr.contains("t = "),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn coordinator_sample_gives_the_same_valid_subject_every_time() {
    let sample = |index: &str| {
        let output = Command::new(coordinator_binary())
            .args(["sample", "--seed", "20190101", "--index", index])
            .output()
            .unwrap();
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        output.stdout
    };
    let (first, again, other) = (sample("12"), sample("12"), sample("13"));
    assert_eq!(first, again, "the same (seed, index) must give the same bytes");
    assert_ne!(first, other);
    let dir = scratch_dir("sample");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("subject.json");
    std::fs::write(&path, &first).unwrap();
    let output = worker(&["subject", path.to_str().unwrap()]);
    assert!(
        output.status.success(),
        "a sampled subject is a valid subject file: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn coordinator_sample_prints_the_drawn_variables_as_json() {
    let output = Command::new(coordinator_binary())
        .args(["sample", "--seed", "20190101", "--index", "12", "--variables"])
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let variables: serde_json::Value = serde_json::from_slice(&output.stderr).expect("JSON on standard error");
    for name in ["heart_rate_per_min", "arterial_stiffness", "aortic_stiffening", "other_stiffness"] {
        assert!(variables[name].as_f64().is_some_and(f64::is_finite), "{name} in {variables}");
    }
}
