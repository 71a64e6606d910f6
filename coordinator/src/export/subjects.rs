//! The dataset table: one row per subject, from the jobs and their results.

use analysis::grid::Target;
use analysis::layout;
use ppg_sensors::{Feature, Origin, PAIRS, SENSORS};
use protocol::farm::{JobResult, SimulateResult};
use pulse::haemodynamics::keys;
use serde_json::Value;

use super::{Column, Table};
use crate::queue::{load_study, population_id, QueueError, Store, StudyKind};

/// How a numeric column reads its value from a stored result (none: missing).
type ColumnReader = Box<dyn Fn(&SimulateResult) -> Option<f64>>;

/// (column, reader) of every numeric column, in the layout's order: HR, the targets, each
/// sensor's PTTs and PATs, each pair's differences, MBP, what the filters read, the cost and the
/// path lengths.
fn numeric_columns() -> Vec<(String, ColumnReader)> {
    let mut columns: Vec<(String, ColumnReader)> = vec![(layout::HEART_RATE.to_string(), Box::new(|r| Some(r.hr_bpm)))];
    for target in Target::ALL {
        let value = move |r: &SimulateResult| match target {
            Target::AorticPulseWaveVelocity => r.targets.apwv_m_s,
            Target::DiastolicPressure => r.targets.dbp_mmhg,
            Target::SystolicPressure => r.targets.sbp_mmhg,
            Target::StrokeVolume => r.targets.sv_ml,
        };
        columns.push((target.column().to_string(), Box::new(move |r| Some(value(r)))));
    }
    for sensor in SENSORS {
        for origin in Origin::ALL {
            for feature in Feature::ALL {
                let reader = move |r: &SimulateResult| r.timings.get(sensor.key)?.get(origin, feature).value();
                columns.push((ppg_sensors::site_column(sensor.key, origin, feature), Box::new(reader)));
            }
        }
    }
    for pair in PAIRS {
        for feature in Feature::ALL {
            let reader = move |r: &SimulateResult| r.differences.get(pair.name)?.get(feature).value();
            columns.push((ppg_sensors::pair_column(&pair, feature), Box::new(reader)));
        }
    }
    let summary = |key: &'static str| -> ColumnReader { Box::new(move |r| r.summary.get(key).copied()) };
    columns.push((layout::AORTIC_MEAN_PRESSURE.to_string(), summary(keys::AORTIC_MBP_MMHG)));
    // What the acceptance filters read (so the published data can be filtered again), and what
    // the subject cost.
    for (column, key) in [
        (layout::BRACHIAL_LEFT_SBP, keys::BRACHIAL_LEFT_SBP_MMHG),
        (layout::BRACHIAL_LEFT_DBP, keys::BRACHIAL_LEFT_DBP_MMHG),
        (layout::BRACHIAL_RIGHT_SBP, keys::BRACHIAL_RIGHT_SBP_MMHG),
        (layout::BRACHIAL_RIGHT_DBP, keys::BRACHIAL_RIGHT_DBP_MMHG),
    ] {
        columns.push((column.to_string(), summary(key)));
    }
    columns.push((layout::REFLECTION_COEFFICIENT.to_string(), Box::new(|r| r.acceptance.reflection_coefficient)));
    columns.push((layout::WALL_TIME.to_string(), Box::new(|r| Some(r.provenance.wall_time_s))));
    columns.push((layout::TIME_STEP.to_string(), Box::new(|r| Some(r.provenance.time_step_s))));
    for sensor in SENSORS {
        let reader = move |r: &SimulateResult| r.path_length_cm.get(sensor.key).copied();
        columns.push((layout::path_length(sensor.key), Box::new(reader)));
    }
    columns
}

/// A stored result, read as the typed result it was validated as; a noop job's (the farm's own
/// tests) simulated nothing.
fn stored_result(index: i64, text: &str) -> Result<Option<SimulateResult>, QueueError> {
    match serde_json::from_str::<JobResult>(text) {
        Ok(JobResult::Simulate(result)) => Ok(Some(result)),
        Ok(JobResult::Noop(_)) => Ok(None),
        Ok(other) => {
            Err(QueueError::Corrupt(format!("subject {index}: a {} result, not a simulation's", other.kind())))
        }
        Err(e) => Err(QueueError::Corrupt(format!("subject {index}: the stored result does not read as one: {e}"))),
    }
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
        results.push(result.as_deref().map(|text| stored_result(*index, text)).transpose()?.flatten());
    }
    let mut table = Table::default();
    table.push(layout::SUBJECT, Column::Integer(rows.iter().map(|r| r.0).collect()));
    table.push(layout::SPLIT, Column::Text(rows.iter().map(|r| r.1.clone()).collect()));
    let accepted = results.iter().map(|r| r.as_ref().is_some_and(|r| r.acceptance.accepted));
    table.push(layout::ACCEPTED, Column::Boolean(accepted.collect()));
    // Whether the subject has a result (a permanent failure or a job not yet run has none), and
    // which criteria rejected it: one flag each, false without a result.
    table.push(layout::SIMULATED, Column::Boolean(results.iter().map(Option::is_some).collect()));
    for criterion in pulse::acceptance::CRITERIA {
        let rejected = results.iter().map(|r| r.as_ref().is_some_and(|r| r.acceptance.rejected_by(criterion)));
        table.push(layout::rejected(criterion), Column::Boolean(rejected.collect()));
    }
    for (name, read) in numeric_columns() {
        let values = results.iter().map(|r| r.as_ref().and_then(|r| read(r))).collect();
        table.push(name, Column::Number(values));
    }
    for name in parameter_names(&rows) {
        let values = variables.iter().map(|v| v.get(&name).and_then(Value::as_f64)).collect();
        table.push(name, Column::Number(values));
    }
    // Provenance (analysis::PROVENANCE_COLUMNS): what lets chunks of one database be merged, and
    // refused when they are not one database.
    let constant = |value: String| Column::Text(vec![value; rows.len()]);
    table.push(layout::SEED, constant(study.as_ref().map(|s| s.seed.to_string()).unwrap_or_default()));
    table.push(layout::POPULATION_ID, constant(study.as_ref().map(population_id).unwrap_or_default()));
    table.push(layout::CODE_VERSION, Column::Text(rows.iter().map(|r| r.4.clone().unwrap_or_default()).collect()));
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
        ("format".into(), layout::FORMAT.into()),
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
