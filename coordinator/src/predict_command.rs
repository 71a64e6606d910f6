//! `coordinator predict --model FILE --input timings.csv`: applies a saved predictor (a model
//! file from `coordinator analyze`, `DIR/models/…`) to measured timings and prints
//! `prediction,sd,outside_training_range` per input row (the inputs beyond the training data's
//! range, also summarised on standard error); the input's columns are named as the model file's
//! `input_names`. Every problem of either file is reported with its line and column.

use std::fs;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct PredictArgs {
    /// A model file written by `coordinator analyze` (JSON, format pulsefarm-gp/1)
    #[arg(long)]
    model: PathBuf,
    /// CSV whose header names the model's inputs (e.g. LCA_ptt_ff_ms, hr_bpm); other columns are ignored
    #[arg(long)]
    input: PathBuf,
}

fn predict_or_error(args: &PredictArgs) -> Result<analysis::predict::Predicted, String> {
    let model = fs::read_to_string(&args.model).map_err(|e| format!("{}: {e}", args.model.display()))?;
    let input = fs::read_to_string(&args.input).map_err(|e| format!("{}: {e}", args.input.display()))?;
    analysis::predict::predict_csv(&model, &input)
        .map_err(|e| format!("{} with {}: {e}", args.input.display(), args.model.display()))
}

pub fn predict(args: PredictArgs) -> ExitCode {
    match predict_or_error(&args) {
        Ok(predicted) => {
            print!("{}", predicted.csv);
            for warning in &predicted.warnings {
                eprintln!("coordinator: warning: {warning}");
            }
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("coordinator: error: {message}");
            ExitCode::from(1)
        }
    }
}
