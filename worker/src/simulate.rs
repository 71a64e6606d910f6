//! `worker simulate --subject baseline --out DIR`: one virtual subject, start to finish.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anatomy::Subject;
use circulation::lumped_models::BeatSpec;
use clap::builder::PossibleValue;
use clap::{Args, ValueEnum};
use simulate::{run_subject, Preset, RunSettings, SubjectRun};

use crate::progress::RunProgress;

/// A preset on the command line, by the names `simulate` gives them.
#[derive(Clone, Copy)]
pub struct PresetChoice(pub Preset);

/// Every preset, in `Preset::ALL`'s order.
static CHOICES: std::sync::LazyLock<Vec<PresetChoice>> =
    std::sync::LazyLock::new(|| Preset::ALL.iter().map(|&preset| PresetChoice(preset)).collect());

impl ValueEnum for PresetChoice {
    fn value_variants<'a>() -> &'a [Self] {
        &CHOICES
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.0.name()).help(self.0.description()))
    }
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
    discretization: PresetChoice,
    /// Override a paper preset's fixed time step (s), e.g. for a quick look (the fast presets
    /// choose theirs per subject)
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
    let settings = run_settings(args.discretization.0, args.time_step).map_err(|e| format!("--time-step: {e}"))?;
    // The estimate is conservative (it allows for 250 mmHg everywhere): a step above it may
    // still run for this subject, so it is a warning here; a study is refused (`coordinator serve`).
    if let Err(warning) = check_stability(&subject, &settings) {
        eprintln!("worker: warning: --time-step {warning}");
    }
    let (summary, wall_time) = simulate_into(&subject, &settings, &format!("subject {}", args.subject), &args.out)?;
    for (key, value) in summary {
        println!("{key:>26} = {value:.4}");
    }
    println!("{:>26} = {wall_time:.1}", "wall_time_s");
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The beat (1-based) that time `t_s` of a run falls in, the run's beats lasting `durations_s`.
pub fn beat_at(durations_s: &[f64], t_s: f64) -> u32 {
    let mut end = 0.0;
    for (index, duration) in durations_s.iter().enumerate() {
        end += duration;
        if t_s < end {
            return index as u32 + 1;
        }
    }
    durations_s.len() as u32
}

/// Runs `subject` with `settings` and writes `out/summary.json` and the waveforms, drawing a
/// progress bar labelled `label`: the haemodynamic summary's entries and the wall time.
pub fn simulate_into(
    subject: &Subject,
    settings: &RunSettings,
    label: &str,
    out: &Path,
) -> Result<(Vec<(&'static str, f64)>, f64), String> {
    fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let started = Instant::now();
    let mut bar = RunProgress::new(label);
    let durations: Vec<f64> = subject.beats.iter().map(|b| b.duration_s).collect();
    let total_s: f64 = durations.iter().sum();
    let result = run_subject(subject, settings, &mut |f| {
        bar.update(f);
        bar.set_beat(beat_at(&durations, f * total_s), durations.len());
    });
    bar.finish();
    let run = result.map_err(|e| format!("the simulation failed: {e}"))?;
    let wall_time = started.elapsed().as_secs_f64();
    let summary = pulse::haemodynamics::summarise(&run).map_err(|e| format!("cannot summarise the run: {e}"))?;
    write_waveforms(out, &run)?;
    let mut json = serde_json::Map::new();
    for (key, value) in summary.entries() {
        json.insert(key.into(), serde_json::json!(value));
    }
    json.insert("wall_time_s".into(), serde_json::json!(wall_time));
    json.insert("elements".into(), serde_json::json!(run.elements));
    json.insert("discretization".into(), serde_json::json!(settings.preset.name()));
    json.insert("time_step_s".into(), serde_json::json!(run.time_step_s));
    json.insert("max_substeps".into(), serde_json::json!(run.max_substeps));
    json.insert("element_steps_per_s".into(), serde_json::json!(run.element_steps_per_s));
    json.insert("stability_retries".into(), serde_json::json!(run.stability_retries));
    if let Some(failure) = &run.first_failure {
        json.insert("first_failure".into(), serde_json::json!(failure));
    }
    json.insert("beats".into(), serde_json::json!(subject.beats.len()));
    let tables = anatomy::Tables::shared().map_err(|e| format!("the network tables: {e}"))?;
    let row = pulse::row::database_row(&run, subject, tables)?;
    let serde_json::Value::Object(row) = serde_json::to_value(&row).map_err(|e| format!("the database row: {e}"))?
    else {
        return Err("the database row did not serialise as an object".into());
    };
    json.extend(row);
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(json)).map_err(|e| e.to_string())?;
    let path = out.join("summary.json");
    fs::write(&path, text + "\n").map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok((summary.entries(), wall_time))
}

/// The subject with `beats` beats: extra beats repeat its last one, fewer drop the tail.
pub fn with_beats(mut subject: Subject, beats: usize) -> Result<Subject, String> {
    if beats < 2 {
        return Err(format!(
            "--beats must be at least 2 (the last beat is recorded, the one before checks periodicity), got {beats}"
        ));
    }
    if beats > anatomy::MAX_BEATS {
        return Err(format!("--beats must be at most {} (the paper runs 11), got {beats}", anatomy::MAX_BEATS));
    }
    let template = *subject.beats.last().unwrap_or(&BeatSpec::regular(0.8));
    subject.beats.resize(beats, template);
    Ok(subject)
}

/// The preset's settings, with its fixed time step overridden if asked: the problem otherwise
/// (without the caller's name for the option).
pub fn run_settings(preset: Preset, time_step_s: Option<f64>) -> Result<RunSettings, String> {
    let settings = preset.settings();
    match time_step_s {
        Some(dt) => settings.with_time_step(dt),
        None => Ok(settings),
    }
}

/// A fixed time step against the subject's stability limit ([`RunSettings::check_stability`]).
pub fn check_stability(subject: &Subject, settings: &RunSettings) -> Result<(), String> {
    let tables = anatomy::Tables::shared().map_err(|e| format!("the network tables: {e}"))?;
    let network = anatomy::adult_circulation(tables, subject, &settings.mesh).map_err(|e| e.to_string())?;
    settings.check_stability(&network)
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

#[cfg(test)]
mod tests {
    use super::beat_at;

    #[test]
    fn the_beat_of_a_time_counts_the_beats_begun() {
        let durations = [0.8, 0.75, 0.9];
        assert_eq!(beat_at(&durations, 0.0), 1);
        assert_eq!(beat_at(&durations, 0.79), 1);
        assert_eq!(beat_at(&durations, 0.8), 2);
        assert_eq!(beat_at(&durations, 1.6), 3);
        assert_eq!(beat_at(&durations, 2.45), 3, "the run's end is in its last beat");
        assert_eq!(beat_at(&durations, 9.0), 3);
    }
}
