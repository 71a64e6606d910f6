//! `worker simulate --subject baseline --out DIR`: one virtual subject, start to finish.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anatomy::Subject;
use circulation::heart::BeatSpec;
use clap::{Args, ValueEnum};
use protocol::farm::Discretization;
use simulate::{run_subject, RunSettings, SubjectRun};

use crate::progress::ProgressBar;

#[derive(Clone, Copy, ValueEnum)]
enum DiscretizationChoice {
    /// Orders 3/2 (arteries/veins), Δt 2·10⁻⁶ s: the paper's training set.
    PaperTrain,
    /// Orders 4/3, Δt 0.5·10⁻⁶ s: the paper's test set.
    PaperTest,
}

#[derive(Args)]
pub struct SimulateArgs {
    /// `baseline` (the reconstructed Mynard & Smolich 2015 adult at HR 75) or a subject file
    /// (JSON, format pulsefarm-subject/1; `worker subject baseline` prints one to start from)
    #[arg(long)]
    subject: String,
    /// Number of beats (the last is recorded); default: the subject's own (11 for the baseline)
    #[arg(long)]
    beats: Option<usize>,
    #[arg(long, value_enum, default_value = "paper-train")]
    discretization: DiscretizationChoice,
    /// Override the discretization's time step (s), e.g. for a quick look
    #[arg(long, allow_hyphen_values = true)]
    time_step: Option<f64>,
    /// Directory for summary.json and the CSV waveforms (created if missing)
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: SimulateArgs) -> Result<ExitCode, String> {
    let mut subject = load_subject(&args.subject)?;
    if let Some(beats) = args.beats {
        subject = with_beats(subject, beats)?;
    }
    let discretization = match args.discretization {
        DiscretizationChoice::PaperTrain => Discretization::PaperTrain,
        DiscretizationChoice::PaperTest => Discretization::PaperTest,
    };
    let settings = run_settings(discretization, args.time_step)?;
    fs::create_dir_all(&args.out).map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let started = Instant::now();
    let mut bar = ProgressBar::new(&format!("subject {}", args.subject));
    let result = run_subject(&subject, &settings, &mut |f| bar.update(f));
    bar.finish();
    let run = result.map_err(|e| format!("the simulation failed: {e}"))?;
    let wall_time = started.elapsed().as_secs_f64();
    let summary = pulse::haemodynamics::summarise(&run).map_err(|e| format!("cannot summarise the run: {e}"))?;
    write_waveforms(&args.out, &run)?;
    let mut json = serde_json::Map::new();
    for (key, value) in summary.entries() {
        json.insert(key.into(), serde_json::json!(value));
    }
    json.insert("wall_time_s".into(), serde_json::json!(wall_time));
    json.insert("elements".into(), serde_json::json!(run.elements));
    json.insert("time_step_s".into(), serde_json::json!(settings.time_step_s));
    json.insert("beats".into(), serde_json::json!(subject.beats.len()));
    let tables = anatomy::Tables::load().map_err(|e| format!("the network tables: {e}"))?;
    json.extend(crate::database_row::database_row(&run, &subject, &tables)?.to_json());
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(json)).map_err(|e| e.to_string())?;
    let path = args.out.join("summary.json");
    fs::write(&path, text + "\n").map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    for (key, value) in summary.entries() {
        println!("{key:>26} = {value:.4}");
    }
    println!("{:>26} = {wall_time:.1}", "wall_time_s");
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The subject with `beats` beats: extra beats repeat its last one, fewer drop the tail.
pub fn with_beats(mut subject: Subject, beats: usize) -> Result<Subject, String> {
    if beats < 2 {
        return Err(format!(
            "--beats must be at least 2 (the last beat is recorded, the one before checks periodicity), got {beats}"
        ));
    }
    let template = *subject.beats.last().unwrap_or(&BeatSpec::regular(0.8));
    subject.beats.resize(beats, template);
    Ok(subject)
}

/// The discretization's settings, with its time step overridden if asked.
pub fn run_settings(discretization: Discretization, time_step_s: Option<f64>) -> Result<RunSettings, String> {
    let mut settings = match discretization {
        Discretization::PaperTrain => RunSettings::paper_train(),
        Discretization::PaperTest => RunSettings::paper_test(),
    };
    if let Some(dt) = time_step_s {
        if !(dt.is_finite() && dt > 0.0 && dt <= settings.sample_interval_s) {
            return Err(format!("--time-step must be positive and at most {} s, got {dt}", settings.sample_interval_s));
        }
        settings.time_step_s = dt;
    }
    Ok(settings)
}

/// `baseline`, or a subject file.
pub fn load_subject(name: &str) -> Result<Subject, String> {
    if name == "baseline" {
        return Ok(Subject::baseline());
    }
    let path = Path::new(name);
    if !path.exists() {
        return Err(format!("unknown subject {name:?}: give `baseline` or the path of a subject file (JSON)"));
    }
    let text = fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    protocol::subject_from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn write_waveforms(dir: &Path, run: &SubjectRun) -> Result<(), String> {
    let beat = &run.last_beat;
    let times = beat.times_s();
    let write = |name: &str, text: String| {
        let path = dir.join(format!("{name}.csv"));
        fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
    };
    for site in &beat.sites {
        let mut text = String::from("t_s,p_pa,q_m3_s,a_m2\n");
        for (k, t) in times.iter().enumerate() {
            text.push_str(&format!(
                "{t:.6},{:.9e},{:.9e},{:.9e}\n",
                site.pressure_pa[k], site.flow_m3_s[k], site.area_m2[k]
            ));
        }
        write(&site.name, text)?;
    }
    for chamber in &beat.chambers {
        let mut text = String::from("t_s,p_pa,v_m3\n");
        for (k, t) in times.iter().enumerate() {
            text.push_str(&format!("{t:.6},{:.9e},{:.9e}\n", chamber.pressure_pa[k], chamber.volume_m3[k]));
        }
        write(&chamber.name, text)?;
    }
    Ok(())
}
