//! The waveforms as one long table — `job`, `subject`, `site`, `t_s`, `pressure_pa`,
//! `flow_m3_s`, `area_m2` — written a batch of jobs at a time (a full study is ~10⁸ rows).

use std::io::Write;
use std::path::Path;

use super::parquet::ParquetWriter;
use super::{csv, Column, ExportError, Format, Table};
use crate::queue::{views, Store};

/// Jobs per batch (one Parquet row group).
const BATCH_JOBS: i64 = 100;

const NAMES: [&str; 7] = ["job", "subject", "site", "t_s", "pressure_pa", "flow_m3_s", "area_m2"];

async fn batch(store: &Store, after_job: i64) -> Result<(Table, Option<i64>), ExportError> {
    let jobs: Vec<(i64, i64)> = sqlx::query_as(
        "SELECT w.job_id, j.subject_index FROM waveforms w JOIN jobs j ON j.id = w.job_id \
         WHERE w.job_id > ? ORDER BY w.job_id LIMIT ?",
    )
    .bind(after_job)
    .bind(BATCH_JOBS)
    .fetch_all(&store.reader)
    .await
    .map_err(crate::queue::QueueError::from)?;
    let mut cells: [Vec<Option<f64>>; 4] = Default::default();
    let (mut job_ids, mut subjects, mut sites, mut times) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (job_id, subject) in &jobs {
        let waveforms = views::waveforms(store, *job_id).await?;
        for site in &waveforms.sites {
            for i in 0..waveforms.samples {
                job_ids.push(*job_id);
                subjects.push(*subject);
                sites.push(site.name.clone());
                times.push(Some(i as f64 * waveforms.sample_interval_s));
                cells[0].push(Some(site.pressure_pa[i]));
                cells[1].push(Some(site.flow_m3_s[i]));
                cells[2].push(Some(site.area_m2[i]));
            }
        }
    }
    cells[3] = times;
    let [pressure, flow, area, times] = cells;
    let columns = vec![
        Column::Integer(job_ids),
        Column::Integer(subjects),
        Column::Text(sites),
        Column::Number(times),
        Column::Number(pressure),
        Column::Number(flow),
        Column::Number(area),
    ];
    let table = Table { names: NAMES.iter().map(|s| s.to_string()).collect(), columns, metadata: Vec::new() };
    Ok((table, jobs.last().map(|(id, _)| *id)))
}

/// Writes every stored waveform to `path`; the number of rows written.
pub async fn export_waveforms(store: &Store, path: &Path, format: Format) -> Result<usize, ExportError> {
    let io = |error| ExportError::Io { path: path.to_path_buf(), error };
    let parquet_error =
        |e: parquet::errors::ParquetError| ExportError::Parquet { path: path.to_path_buf(), error: e.to_string() };
    let (mut table, mut last) = batch(store, 0).await?;
    let mut rows = 0;
    match format {
        Format::Csv | Format::CsvGzip => {
            let mut file = csv::writer(path, format == Format::CsvGzip).map_err(io)?;
            writeln!(file, "{}", NAMES.join(",")).map_err(io)?;
            loop {
                let text = csv::to_string(&table);
                file.write_all(text.split_once('\n').map_or("", |(_, body)| body).as_bytes()).map_err(io)?;
                rows += table.rows();
                let Some(after) = last else { break };
                (table, last) = batch(store, after).await?;
            }
            file.finish().map_err(io)?;
        }
        Format::Parquet => {
            let mut writer = ParquetWriter::create(path, &table).map_err(parquet_error)?;
            loop {
                if table.rows() > 0 || rows == 0 {
                    writer.write(&table).map_err(parquet_error)?;
                }
                rows += table.rows();
                let Some(after) = last else { break };
                (table, last) = batch(store, after).await?;
            }
            writer.finish().map_err(parquet_error)?;
        }
    }
    Ok(rows)
}
