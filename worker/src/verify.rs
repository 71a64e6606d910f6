//! `worker verify CASE --out DIR`.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use verification::cases::{run_case, CaseName, CaseOptions, CaseReport, SiteWaveform};

use crate::progress::RunProgress;

#[derive(Args)]
pub struct VerifyArgs {
    /// convergence, cca, uta, ibif, adan56, matthys37 or nektar55
    case: String,
    /// Directory for <site>.csv and metrics.json (created if missing)
    #[arg(long)]
    out: PathBuf,
    /// Override the case's time step (s)
    #[arg(long, allow_hyphen_values = true)]
    time_step: Option<f64>,
    /// Override the number of cardiac cycles (at least 2)
    #[arg(long)]
    cycles: Option<u32>,
}

pub fn run(args: VerifyArgs) -> Result<ExitCode, String> {
    let case: CaseName = args.case.parse()?;
    if let Some(dt) = args.time_step {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("--time-step must be a positive number of seconds, got {dt}"));
        }
    }
    fs::create_dir_all(&args.out).map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let options = CaseOptions { time_step_s: args.time_step, cycles: args.cycles, sample_interval_s: None };
    let started = Instant::now();
    let mut bar = RunProgress::new(case.as_str());
    let report = run_case(case, options, &mut |f| bar.update(f));
    bar.finish();
    let report = report.map_err(|e| format!("case {} failed: {e}", case.as_str()))?;
    let wall_time = started.elapsed().as_secs_f64();
    for waveform in &report.waveforms {
        write_waveform(&args.out, waveform)?;
    }
    write_metrics(&args.out, &report, wall_time)?;
    print_summary(case, &report, wall_time, &args.out);
    Ok(if report.passed() { ExitCode::SUCCESS } else { ExitCode::from(2) })
}

fn write_waveform(dir: &Path, waveform: &SiteWaveform) -> Result<(), String> {
    let path = dir.join(format!("{}.csv", waveform.name));
    let mut text = String::from("t_s,p_pa,q_m3_s,a_m2\n");
    for i in 0..waveform.time_s.len() {
        text.push_str(&format!(
            "{:.6},{:.9e},{:.9e},{:.9e}\n",
            waveform.time_s[i], waveform.pressure_pa[i], waveform.flow_m3_s[i], waveform.area_m2[i]
        ));
    }
    fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn write_metrics(dir: &Path, report: &CaseReport, wall_time: f64) -> Result<(), String> {
    let mut value = serde_json::to_value(&report.metrics).map_err(|e| e.to_string())?;
    if let Some(object) = value.as_object_mut() {
        object.insert("wall_time_s".into(), wall_time.into());
        object.insert("passed".into(), report.passed().into());
        let ns = if report.metrics.element_steps > 0 {
            wall_time * 1e9 / report.metrics.element_steps as f64
        } else {
            f64::NAN
        };
        object.insert("ns_per_element_step".into(), serde_json::json!(ns));
    }
    let path = dir.join("metrics.json");
    let mut file = fs::File::create(&path).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    let text = serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?;
    file.write_all(text.as_bytes())
        .and_then(|_| file.write_all(b"\n"))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn print_summary(case: CaseName, report: &CaseReport, wall_time: f64, out: &Path) {
    let m = &report.metrics;
    println!(
        "case {}: {} segments, {} elements, dt {:e} s, {} cycles, {} steps, {:.1} s",
        case.as_str(),
        m.segments,
        m.elements,
        m.time_step_s,
        m.cycles,
        m.steps,
        wall_time
    );
    for check in &m.checks {
        println!(
            "  [{}] {} = {:.4e} (limit {})",
            if check.passed { " ok " } else { "FAIL" },
            check.name,
            check.value,
            check.limit
        );
    }
    println!("wrote {}", out.display());
    if !report.passed() {
        eprintln!("worker: case {} failed {} check(s)", case.as_str(), report.failures().len());
    }
}
