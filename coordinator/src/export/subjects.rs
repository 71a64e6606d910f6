//! The dataset table: one row per subject, from the jobs and their results.

use protocol::farm::{DIFFERENCE_NAMES, SENSOR_SITES};
use serde_json::Value;

use super::{Column, Table};
use crate::queue::{load_study, population_id, QueueError, Store, StudyKind};

/// Fiducial suffixes of the column names (foot, peak, steepest rise, dicrotic notch).
const FIDUCIALS: [&str; 4] = ["ff", "p", "d", "dat"];

/// (column, path into the result JSON) of every numeric column, in the layout's order.
fn numeric_columns() -> Vec<(String, Vec<String>)> {
    let path = |parts: &[&str]| parts.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let mut columns = vec![
        ("hr_bpm".to_string(), path(&["hr_bpm"])),
        ("apwv_m_s".to_string(), path(&["targets", "apwv_m_s"])),
        ("dbp_mmhg".to_string(), path(&["targets", "dbp_mmhg"])),
        ("sbp_mmhg".to_string(), path(&["targets", "sbp_mmhg"])),
        ("sv_ml".to_string(), path(&["targets", "sv_ml"])),
    ];
    for site in SENSOR_SITES {
        for kind in ["ptt", "pat"] {
            for fiducial in FIDUCIALS {
                // summary.json calls the PTT of the dicrotic notch `dat_ms`.
                let field = match (kind, fiducial) {
                    ("ptt", "dat") => "dat_ms".to_string(),
                    _ => format!("{kind}_{fiducial}_ms"),
                };
                columns.push((format!("{site}_{kind}_{fiducial}_ms"), path(&["timings", site, &field])));
            }
        }
    }
    for pair in DIFFERENCE_NAMES {
        // The wire names the pair `LCA-Fem`; the column `LCA_Fem_…` (analysis::grid owns it).
        let stem = analysis::grid::pair_column_stem(pair);
        for fiducial in FIDUCIALS {
            let field = format!("{fiducial}_ms");
            columns.push((format!("{stem}_ptt_{fiducial}_ms"), path(&["differences", pair, &field])));
        }
    }
    columns.push(("mbp_mmhg".to_string(), path(&["summary", "aortic_mbp_mmhg"])));
    // What the acceptance filters read (so the published data can be filtered again), and what
    // the subject cost.
    for arm in ["left", "right"] {
        for bound in ["sbp", "dbp"] {
            let field = format!("brachial_{arm}_{bound}_mmhg");
            columns.push((field.clone(), path(&["summary", &field])));
        }
    }
    columns.push(("reflection_coefficient".to_string(), path(&["acceptance", "reflection_coefficient"])));
    columns.push(("wall_time_s".to_string(), path(&["provenance", "wall_time_s"])));
    columns.push(("time_step_s".to_string(), path(&["provenance", "time_step_s"])));
    for site in SENSOR_SITES {
        columns.push((format!("{site}_path_length_cm"), path(&["path_length_cm", site])));
    }
    columns
}

/// A number at `path`, or missing (absent, or a `{"missing": code}` timing).
fn number_at(result: &Value, path: &[String]) -> Option<f64> {
    path.iter().try_fold(result, |value, key| value.get(key))?.as_f64()
}

/// The sampled parameters' names, in the order the study stored them.
fn parameter_names(rows: &[(i64, String, String, Option<String>, Option<String>)]) -> Vec<String> {
    rows.first()
        .and_then(|(_, _, variables, _, _)| serde_json::from_str::<serde_json::Map<String, Value>>(variables).ok())
        .map(|map| map.keys().cloned().collect())
        .unwrap_or_default()
}

/// The dataset of every subject, in subject order.
pub async fn subjects_table(store: &Store) -> Result<Table, QueueError> {
    let rows: Vec<(i64, String, String, Option<String>, Option<String>)> = sqlx::query_as(
        "SELECT j.subject_index, j.split, j.variables_json, r.result_json, r.code_version FROM jobs j \
         LEFT JOIN results r ON r.job_id = j.id ORDER BY j.subject_index",
    )
    .fetch_all(&store.reader)
    .await?;
    let study = match load_study(store).await? {
        Some(StudyKind::Simulate(study)) => Some(study),
        _ => None,
    };
    let corrupt = |index: i64, e: serde_json::Error| QueueError::Corrupt(format!("subject {index}: {e}"));
    let mut results = Vec::with_capacity(rows.len());
    let mut variables = Vec::with_capacity(rows.len());
    for (index, _, vars, result, _) in &rows {
        variables.push(serde_json::from_str::<Value>(vars).map_err(|e| corrupt(*index, e))?);
        results.push(result.as_deref().map(serde_json::from_str::<Value>).transpose().map_err(|e| corrupt(*index, e))?);
    }
    let mut table = Table::default();
    table.push("subject", Column::Integer(rows.iter().map(|r| r.0).collect()));
    table.push("split", Column::Text(rows.iter().map(|r| r.1.clone()).collect()));
    let accepted =
        results.iter().map(|r| r.as_ref().and_then(|r| r["acceptance"]["accepted"].as_bool()).unwrap_or(false));
    table.push("accepted", Column::Boolean(accepted.collect()));
    // Whether the subject has a result (a permanent failure or a job not yet run has none), and
    // which criteria rejected it: one flag each, false without a result.
    table.push("simulated", Column::Boolean(results.iter().map(Option::is_some).collect()));
    for criterion in pulse::acceptance::CRITERIA {
        let rejected = results.iter().map(|r| {
            r.as_ref()
                .and_then(|r| r["acceptance"]["reasons"].as_array())
                .is_some_and(|reasons| reasons.iter().any(|reason| reason["criterion"] == criterion))
        });
        table.push(format!("rejected_{criterion}"), Column::Boolean(rejected.collect()));
    }
    for (name, path) in numeric_columns() {
        let values = results.iter().map(|r| r.as_ref().and_then(|r| number_at(r, &path))).collect();
        table.push(name, Column::Number(values));
    }
    for name in parameter_names(&rows) {
        let values = variables.iter().map(|v| v.get(&name).and_then(Value::as_f64)).collect();
        table.push(name, Column::Number(values));
    }
    // Provenance (analysis::PROVENANCE_COLUMNS): what lets chunks of one database be merged, and
    // refused when they are not one database.
    let constant = |value: String| Column::Text(vec![value; rows.len()]);
    table.push("seed", constant(study.as_ref().map(|s| s.seed.to_string()).unwrap_or_default()));
    table.push("population_id", constant(study.as_ref().map(population_id).unwrap_or_default()));
    table.push("code_version", Column::Text(rows.iter().map(|r| r.4.clone().unwrap_or_default()).collect()));
    table.metadata = metadata(&table, study.as_ref(), &rows);
    Ok(table)
}

/// What describes the dataset: its format, the study it comes from and its columns.
fn metadata(
    table: &Table,
    study: Option<&protocol::farm::StudyFile>,
    rows: &[(i64, String, String, Option<String>, Option<String>)],
) -> Vec<(String, String)> {
    let mut code_versions: Vec<&str> = rows.iter().filter_map(|r| r.4.as_deref()).collect();
    code_versions.sort_unstable();
    code_versions.dedup();
    let count = |split: &str| rows.iter().filter(|r| r.1 == split).count().to_string();
    vec![
        ("format".into(), DATASET_FORMAT.into()),
        ("study".into(), study.map(|s| s.name.clone()).unwrap_or_default()),
        ("seed".into(), study.map(|s| s.seed.to_string()).unwrap_or_default()),
        ("population_id".into(), study.map(population_id).unwrap_or_default()),
        ("code_versions".into(), code_versions.join("; ")),
        ("exported_by".into(), format!("coordinator {}", env!("CARGO_PKG_VERSION"))),
        ("rows".into(), rows.len().to_string()),
        ("train_rows".into(), count("train")),
        ("test_rows".into(), count("test")),
        ("columns".into(), table.names.join(",")),
        (
            "missing_values".into(),
            "an empty cell (CSV) or a null (Parquet): no result, or a fiducial the worker could not locate".into(),
        ),
    ]
}

/// The dataset layout's name and version: 2 has integer ids, the acceptance flags and
/// underscore pair names (`LCA_Fem`); 1 (`LCA-Fem`, no flags) is still read by `analyze`.
pub const DATASET_FORMAT: &str = "pulsefarm-dataset/2";
