//! The final stage on the farm with real processes: `coordinator analyze --farm` serving its fits
//! to `worker --url` processes gives the same tables and model files, byte for byte, as the
//! in-process analysis; its fit database passes the invariant checker; the workers leave with
//! exit 0 when told the analysis is done; and a rerun resumes without adding a job.

use std::path::Path;
use std::process::Command;

use super::harness::farm_dir;
use crate::{coordinator_binary, worker_binary};

/// 40 training and 20 test subjects with the LCA columns; every tenth one not accepted.
fn dataset() -> String {
    let mut text = String::from(
        "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml,LCA_ptt_ff_ms,LCA_ptt_p_ms,LCA_ptt_d_ms,LCA_ptt_dat_ms\n",
    );
    // A Weyl sequence per column: evenly spread, deterministic, no generator needed.
    let frac = |i: usize, k: f64| (i as f64 * k).fract();
    for i in 0..60 {
        let (ff, hr) = (40.0 + 80.0 * frac(i, 0.618_034), 55.0 + 55.0 * frac(i, 0.414_214));
        text.push_str(&format!(
            "{i},{},{},{hr},{},{},{},{},{ff},{},{},{}\n",
            if i < 40 { "train" } else { "test" },
            i % 10 != 9,
            12.0 - 0.05 * ff + 0.1 * frac(i, 0.732_051),
            50.0 + 0.4 * hr + 3.0 * frac(i, 0.236_068),
            100.0 + 40.0 * frac(i, 0.645_751),
            130.0 - 0.8 * hr + 2.0 * frac(i, 0.162_278),
            100.0 + 100.0 * frac(i, 0.316_625),
            50.0 + 80.0 * frac(i, 0.872_983),
            250.0 + 100.0 * frac(i, 0.123_106),
        ));
    }
    text
}

fn analyze(dataset: &Path, out: &Path, extra: &[&str]) -> (String, String) {
    let output = Command::new(coordinator_binary())
        .args(["analyze", "--dataset", dataset.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--bootstrap", "3", "--jackknife-reps", "2", "--setups", "PTT_LCA", "--seed", "4"])
        .args(extra)
        .env("PULSEFARM_WORKER_BIN", worker_binary())
        .output()
        .expect("the coordinator starts");
    let (stdout, stderr) =
        (String::from_utf8_lossy(&output.stdout).into_owned(), String::from_utf8_lossy(&output.stderr).into_owned());
    assert!(output.status.success(), "analyze {extra:?} failed:\n{stdout}\n{stderr}");
    (stdout, stderr)
}

fn files_under(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(next) = stack.pop() {
        for entry in std::fs::read_dir(&next).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                files.push((path.strip_prefix(dir).unwrap().display().to_string(), std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

#[test]
fn analyze_on_the_farm_matches_the_in_process_analysis_byte_for_byte() {
    let dir = farm_dir("fit-jobs");
    let data = dir.join("subjects.csv");
    std::fs::write(&data, dataset()).unwrap();
    let (local, farm) = (dir.join("local"), dir.join("farm"));
    analyze(&data, &local, &["--threads", "2"]);
    let farm_args = [
        "--farm",
        "--local-workers",
        "2",
        "--slots-per-worker",
        "1",
        "--fits-per-job",
        "7",
        "--lease-ttl-s",
        "5",
        "--heartbeat-interval-s",
        "0.5",
    ];
    let (stdout, stderr) = analyze(&data, &farm, &farm_args);
    assert!(stdout.contains("92 models, 552 fits"), "{stdout}");
    assert!(stderr.contains("phase 1: 92 point-fit jobs queued"), "{stderr}");
    assert!(stderr.contains("phase 2: 460 bootstrap and jackknife fits in 66 jobs"), "{stderr}");
    assert_eq!(std::fs::read(local.join("tables.csv")).unwrap(), std::fs::read(farm.join("tables.csv")).unwrap());
    assert_eq!(std::fs::read(local.join("tables.md")).unwrap(), std::fs::read(farm.join("tables.md")).unwrap());
    let (local_models, farm_models) = (files_under(&local.join("models")), files_under(&farm.join("models")));
    assert_eq!(local_models.len(), 92);
    assert!(local_models == farm_models, "the farm's model files differ from the in-process ones");

    let check = Command::new(coordinator_binary())
        .args(["check", "--db", farm.join("fits.sqlite").to_str().unwrap(), "--finished"])
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stdout));
    for i in 0..2 {
        let log = std::fs::read_to_string(farm.join(format!("logs/fit-worker-{i}.stderr.log"))).unwrap();
        assert!(log.contains("exiting (StudyDone, code 0)"), "worker {i} did not hear done:\n{log}");
    }

    let (_, again) = analyze(&data, &farm, &farm_args);
    assert!(again.contains("(552 fits done)"), "{again}");
    assert!(again.contains("phase 1: 0 point-fit jobs queued"), "{again}");
    assert!(again.contains("phase 2: 0 bootstrap and jackknife fits in 0 jobs"), "{again}");
    assert_eq!(std::fs::read(local.join("tables.csv")).unwrap(), std::fs::read(farm.join("tables.csv")).unwrap());
}
