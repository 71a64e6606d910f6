//! A published database: chunk folders `DIR/<chunk>/` (each a farm study's `coordinator export
//! --gzip --no-waveforms`: `subjects.csv.gz`, `study.toml`, and the `run.json` of its run) and
//! `DIR/manifest.json`, which names every file with its SHA-256 and gives the counts by split and
//! acceptance (each criterion recounted from the data's own columns), the code version, seed,
//! population id and simulation cost. [`write_manifest`] builds it after checking that the
//! chunks merge into one dataset; [`check_manifest`] verifies a copy against it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use analysis::Dataset;
use serde::{Deserialize, Serialize};

/// The manifest's schema name.
pub const MANIFEST_FORMAT: &str = "pulsefarm-database/1";

/// One file of the database, relative to its folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileEntry {
    pub path: String,
    pub bytes: u64,
    pub sha256: String,
}

/// The acceptance statistics of one split: subjects, those with a result, those accepted, and
/// the rejections by criterion (a subject can fail several).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitCounts {
    pub subjects: u64,
    pub simulated: u64,
    pub accepted: u64,
    pub rejected: BTreeMap<String, u64>,
    /// Σ of the workers' wall time over the split's results: core-seconds of simulation.
    pub core_seconds: f64,
}

/// One chunk's entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChunkEntry {
    pub chunk: String,
    pub study: String,
    pub first_index: u64,
    pub train: SplitCounts,
    pub test: SplitCounts,
    /// What the run recorded in `run.json` (command, times, cores), when present.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<serde_json::Value>,
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub name: String,
    pub seed: String,
    pub population_id: String,
    pub code_version: String,
    pub train: SplitCounts,
    pub test: SplitCounts,
    pub chunks: Vec<ChunkEntry>,
    pub files: Vec<FileEntry>,
}

/// A dataset file's text, decompressed when it is gzip (by its first two bytes, whatever its name).
pub fn read_dataset_text(path: &Path) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    dataset_text(bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// A dataset file's bytes as text: gunzipped when they begin as gzip does, then UTF-8.
pub fn dataset_text(bytes: Vec<u8>) -> Result<String, String> {
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut text = Vec::new();
        std::io::Read::read_to_end(&mut flate2::read::MultiGzDecoder::new(bytes.as_slice()), &mut text)
            .map_err(|e| format!("not a readable gzip file: {e}"))?;
        text
    } else {
        bytes
    };
    String::from_utf8(bytes).map_err(|e| format!("not UTF-8 text (at byte {})", e.utf8_error().valid_up_to()))
}

/// Reads a dataset file (plain or gzip CSV in the export layout).
pub fn read_dataset(path: &Path) -> Result<Dataset, String> {
    Dataset::from_csv(&read_dataset_text(path)?).map_err(|e| format!("{}: {e}", path.display()))
}

fn sha256_of(path: &Path) -> Result<(u64, String), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((bytes.len() as u64, crate::sha256_hex(&bytes)))
}

/// The chunk folders of a database: every subfolder holding `subjects.csv.gz`, by name.
fn chunk_dirs(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut chunks = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        if path.join("subjects.csv.gz").is_file() {
            chunks.push(path);
        }
    }
    chunks.sort();
    if chunks.is_empty() {
        return Err(format!("{}: no chunk folders (subfolders holding subjects.csv.gz)", dir.display()));
    }
    Ok(chunks)
}

/// The counts of one split of a dataset; the criteria are judged again from the data's columns
/// (`brachial_<arm>_<sbp|dbp>_mmhg`, `reflection_coefficient`) with `pulse::acceptance`.
fn split_counts(dataset: &Dataset, split: analysis::Split) -> Result<SplitCounts, String> {
    let column = |name: &str| dataset.column(name).ok_or_else(|| format!("the dataset has no column `{name}`"));
    use analysis::layout;
    let [ls, ld, rs, rd, rf, wall, hr] = [
        layout::BRACHIAL_LEFT_SBP,
        layout::BRACHIAL_LEFT_DBP,
        layout::BRACHIAL_RIGHT_SBP,
        layout::BRACHIAL_RIGHT_DBP,
        layout::REFLECTION_COEFFICIENT,
        layout::WALL_TIME,
        layout::HEART_RATE,
    ]
    .map(column);
    let (ls, ld, rs, rd, rf, wall, hr) = (ls?, ld?, rs?, rd?, rf?, wall?, hr?);
    let mut counts = SplitCounts::default();
    for row in (0..dataset.rows()).filter(|&row| dataset.split(row) == split) {
        counts.subjects += 1;
        if hr[row].is_none() {
            continue; // no result: failed permanently, or never run
        }
        counts.simulated += 1;
        counts.accepted += u64::from(dataset.accepted(row));
        counts.core_seconds += wall[row].unwrap_or(0.0);
        let probe = pulse::acceptance::BrachialProbe {
            position: pulse::acceptance::BRACHIAL_PROBE_POSITION,
            left_sbp_mmhg: ls[row].unwrap_or(f64::NAN),
            left_dbp_mmhg: ld[row].unwrap_or(f64::NAN),
            right_sbp_mmhg: rs[row].unwrap_or(f64::NAN),
            right_dbp_mmhg: rd[row].unwrap_or(f64::NAN),
        };
        let mut criteria: Vec<&str> =
            pulse::acceptance::brachial_rejections(&probe).iter().map(|r| r.criterion()).collect();
        criteria.extend(pulse::acceptance::reflection_rejection(rf[row].unwrap_or(f64::NAN)).map(|r| r.criterion()));
        criteria.sort_unstable();
        criteria.dedup();
        for criterion in criteria {
            *counts.rejected.entry(criterion.to_string()).or_default() += 1;
        }
    }
    Ok(counts)
}

fn add(total: &mut SplitCounts, part: &SplitCounts) {
    total.subjects += part.subjects;
    total.simulated += part.simulated;
    total.accepted += part.accepted;
    total.core_seconds += part.core_seconds;
    for (criterion, n) in &part.rejected {
        *total.rejected.entry(criterion.clone()).or_default() += n;
    }
}

/// Builds the manifest of the database in `dir` (its name is the folder's), after checking that
/// its chunks merge into one dataset (one seed, population and code version; no subject twice).
pub fn build_manifest(dir: &Path) -> Result<(Manifest, Dataset), String> {
    let name = dir
        .canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| dir.display().to_string());
    let mut parts = Vec::new();
    let mut chunks = Vec::new();
    let mut files = Vec::new();
    for chunk_dir in chunk_dirs(dir)? {
        let chunk = chunk_dir.file_name().expect("a subfolder has a name").to_string_lossy().into_owned();
        let dataset = read_dataset(&chunk_dir.join("subjects.csv.gz"))?;
        let study_file = chunk_dir.join("study.toml");
        let study_text = std::fs::read_to_string(&study_file).map_err(|e| format!("{}: {e}", study_file.display()))?;
        let study =
            protocol::farm::StudyFile::from_toml(&study_text).map_err(|e| format!("{}: {e}", study_file.display()))?;
        let run_file = chunk_dir.join("run.json");
        let run = match std::fs::read_to_string(&run_file) {
            Ok(text) => Some(serde_json::from_str(&text).map_err(|e| format!("{}: {e}", run_file.display()))?),
            Err(_) => None,
        };
        let counts = |split| split_counts(&dataset, split).map_err(|e| format!("{chunk}: {e}"));
        chunks.push(ChunkEntry {
            chunk: chunk.clone(),
            study: study.name.clone(),
            first_index: study.first_index,
            train: counts(analysis::Split::Train)?,
            test: counts(analysis::Split::Test)?,
            run,
        });
        for file in ["subjects.csv.gz", "study.toml", "run.json"] {
            let path = chunk_dir.join(file);
            if path.is_file() {
                let (bytes, sha256) = sha256_of(&path)?;
                files.push(FileEntry { path: format!("{chunk}/{file}"), bytes, sha256 });
            }
        }
        parts.push((format!("{}/subjects.csv.gz", chunk_dir.display()), dataset));
    }
    let merged = Dataset::merge(parts).map_err(|e| format!("the chunks cannot be merged: {e}"))?;
    let provenance = |key: &str| merged.provenance().get(key).cloned().unwrap_or_default();
    let (mut train, mut test) = (SplitCounts::default(), SplitCounts::default());
    for chunk in &chunks {
        add(&mut train, &chunk.train);
        add(&mut test, &chunk.test);
    }
    let manifest = Manifest {
        format: MANIFEST_FORMAT.to_string(),
        name,
        seed: provenance(analysis::layout::SEED),
        population_id: provenance(analysis::layout::POPULATION_ID),
        code_version: provenance(analysis::layout::CODE_VERSION),
        train,
        test,
        chunks,
        files,
    };
    Ok((manifest, merged))
}

/// Writes `dir/manifest.json` (whole or not at all); the manifest written.
pub fn write_manifest(dir: &Path) -> Result<Manifest, String> {
    let (manifest, _) = build_manifest(dir)?;
    let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises") + "\n";
    crate::durable::write(&dir.join("manifest.json"), text).map_err(|e| e.to_string())?;
    Ok(manifest)
}

/// A manifest's text read and checked on its own: its JSON, its format, and every file path
/// inside the database's folder (relative, with no `..`, no root and no empty part), so that a
/// damaged or hostile manifest cannot make the check read `/dev/zero` or a file outside.
pub fn parse_manifest(text: &str) -> Result<Manifest, Vec<String>> {
    let manifest: Manifest = serde_json::from_str(text).map_err(|e| vec![e.to_string()])?;
    if manifest.format != MANIFEST_FORMAT {
        return Err(vec![format!("format {:?}, expected {MANIFEST_FORMAT:?}", manifest.format)]);
    }
    let outside: Vec<String> = manifest
        .files
        .iter()
        .filter(|file| !inside_the_folder(&file.path))
        .map(|file| format!("the file path {:?} is not inside the database's folder", file.path))
        .collect();
    if outside.is_empty() {
        Ok(manifest)
    } else {
        Err(outside)
    }
}

fn inside_the_folder(path: &str) -> bool {
    !path.is_empty()
        && !path.contains('\\')
        && path.split('/').all(|part| !part.is_empty() && part != "." && part != ".." && !part.contains('\0'))
}

/// Checks the files of `dir` against its `manifest.json`: every listed file present with its
/// size and SHA-256, and no chunk file left unlisted. Every problem, each naming its file.
pub fn check_manifest(dir: &Path) -> Result<Manifest, Vec<String>> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(|e| vec![format!("{}: {e}", path.display())])?;
    let manifest = parse_manifest(&text).map_err(|problems| {
        problems.into_iter().map(|problem| format!("{}: {problem}", path.display())).collect::<Vec<_>>()
    })?;
    let mut problems = Vec::new();
    for file in &manifest.files {
        let on_disk = dir.join(&file.path);
        match sha256_of(&on_disk) {
            Err(e) => problems.push(e),
            Ok((bytes, sha256)) if (bytes, &sha256) != (file.bytes, &file.sha256) => problems.push(format!(
                "{}: {bytes} bytes with SHA-256 {sha256}; the manifest lists {} bytes with {}",
                on_disk.display(),
                file.bytes,
                file.sha256
            )),
            Ok(_) => {}
        }
    }
    if let Ok(chunks) = chunk_dirs(dir) {
        for chunk in chunks {
            let name = chunk.file_name().expect("a subfolder has a name").to_string_lossy().into_owned();
            if !manifest.chunks.iter().any(|c| c.chunk == name) {
                problems.push(format!("{}: a chunk the manifest does not list", chunk.display()));
            }
        }
    }
    if problems.is_empty() {
        Ok(manifest)
    } else {
        Err(problems)
    }
}
