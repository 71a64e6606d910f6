//! `coordinator export`: the dataset — one row per subject in the layout the final stage reads
//! (`subject` (an integer), `split`, `accepted`, `simulated`, one `rejected_<criterion>` flag per
//! acceptance criterion, `hr_bpm`, the four targets, the timings
//! `<site>_<ptt|pat>_<ff|p|d|dat>_ms`, the differences `<A>_<B>_ptt_<…>_ms` (`LCA_Fem`: names
//! fit for pandas, R and SQL), then `mbp_mmhg`, what the filters read, the cost, the sensors'
//! path lengths, the sampled parameters and the provenance) — and the waveforms as one long table
//! (`job`, `subject`, `site`, `t_s`, `pressure_pa`, `flow_m3_s`, `area_m2`), as CSV or Parquet.
//! Beside the subjects file, `subjects.json` describes it (format, study, seed, population,
//! code versions, rows, columns); a Parquet file carries the same as key-value metadata.
//!
//! [`subjects_table`] builds the dataset in memory (what `coordinator analyze --db` can reuse);
//! [`csv`] and [`parquet`] write a [`Table`]. An empty cell is a missing value: a subject
//! without a result, or a fiducial the worker could not locate.

pub mod csv;
pub mod parquet;
mod subjects;
mod waveforms;

use std::path::{Path, PathBuf};

pub use subjects::subjects_table;
pub use waveforms::export_waveforms;

use crate::queue::{load_study, QueueError, Store, StudyKind};

/// One column of a table.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    Text(Vec<String>),
    /// Identifiers (subject index, job id): INT64 in Parquet, so they sort as numbers.
    Integer(Vec<i64>),
    Boolean(Vec<bool>),
    Number(Vec<Option<f64>>),
}

impl Column {
    pub fn len(&self) -> usize {
        match self {
            Column::Text(v) => v.len(),
            Column::Integer(v) => v.len(),
            Column::Boolean(v) => v.len(),
            Column::Number(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Named columns of equal length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub names: Vec<String>,
    pub columns: Vec<Column>,
    /// What describes the table as a whole (key → value): Parquet key-value metadata, and the
    /// sidecar `subjects.json` of a CSV.
    pub metadata: Vec<(String, String)>,
}

impl Table {
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Column::len)
    }

    pub fn push(&mut self, name: impl Into<String>, column: Column) {
        self.names.push(name.into());
        self.columns.push(column);
    }

    pub fn column(&self, name: &str) -> Option<&Column> {
        self.names.iter().position(|n| n == name).map(|i| &self.columns[i])
    }
}

/// The export's file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    /// CSV compressed with gzip (`.csv.gz`; reproducible: the same table gives the same bytes).
    CsvGzip,
    Parquet,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::CsvGzip => "csv.gz",
            Format::Parquet => "parquet",
        }
    }
}

/// Why an export failed.
#[derive(Debug)]
pub enum ExportError {
    Queue(QueueError),
    Io { path: PathBuf, error: std::io::Error },
    Parquet { path: PathBuf, error: String },
}

impl std::fmt::Display for ExportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExportError::Queue(e) => write!(f, "{e}"),
            ExportError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            ExportError::Parquet { path, error } => write!(f, "{}: writing Parquet: {error}", path.display()),
        }
    }
}

impl From<QueueError> for ExportError {
    fn from(e: QueueError) -> Self {
        ExportError::Queue(e)
    }
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Exported {
    pub subjects_file: PathBuf,
    pub subjects: usize,
    /// The waveforms' file and its rows; `None` when waveforms were left out.
    pub waveforms: Option<(PathBuf, usize)>,
}

/// Writes `subjects.<ext>` and, with `waveforms`, `waveforms.<ext>` into `out`, with
/// `study.toml` and `subjects.json`. Every file appears whole or not at all, durably
/// (`crate::durable`), and the subjects file comes last: where it is, every other file of the
/// export is complete (a published chunk is one whose `subjects.csv.gz` exists). A crash
/// mid-export leaves the previous files or none, and a rerun writes them all again.
pub async fn export(store: &Store, out: &Path, format: Format, waveforms: bool) -> Result<Exported, ExportError> {
    std::fs::create_dir_all(out).map_err(|error| ExportError::Io { path: out.to_path_buf(), error })?;
    let durable = |e: crate::durable::WriteError| ExportError::Io { path: e.path, error: e.error };
    let table = subjects_table(store).await?;
    let waveforms = if waveforms {
        let file = out.join(format!("waveforms.{}", format.extension()));
        let partial = crate::durable::partial_path(&file);
        let rows = export_waveforms(store, &partial, format).await?;
        crate::durable::commit(&partial, &file).map_err(durable)?;
        Some((file, rows))
    } else {
        None
    };
    if let Some(StudyKind::Simulate(study)) = load_study(store).await? {
        crate::durable::write(&out.join("study.toml"), study.to_toml()).map_err(durable)?;
    }
    let description: serde_json::Map<String, serde_json::Value> =
        table.metadata.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))).collect();
    let text = serde_json::to_string_pretty(&description).expect("a map of strings serialises") + "\n";
    crate::durable::write(&out.join("subjects.json"), text).map_err(durable)?;
    let subjects_file = out.join(format!("subjects.{}", format.extension()));
    let partial = crate::durable::partial_path(&subjects_file);
    match format {
        Format::Csv | Format::CsvGzip => csv::write_file(&table, &partial, format == Format::CsvGzip)?,
        Format::Parquet => parquet::write_file(&table, &partial)?,
    }
    crate::durable::commit(&partial, &subjects_file).map_err(durable)?;
    Ok(Exported { subjects_file, subjects: table.rows(), waveforms })
}
