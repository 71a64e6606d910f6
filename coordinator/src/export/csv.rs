//! A [`Table`] as CSV, through the one CSV writer (`analysis::csv_text`): a header line,
//! numbers in Rust's shortest round-trip form, `true`/`false`, an empty cell for a missing value,
//! a cell quoted when it holds a comma, quote or line break.

use std::io::Write;
use std::path::Path;

use super::{Column, ExportError, Table};

fn cell(column: &Column, row: usize) -> String {
    match column {
        Column::Text(v) => v[row].clone(),
        Column::Integer(v) => v[row].to_string(),
        Column::Boolean(v) => v[row].to_string(),
        Column::Number(v) => analysis::csv_text::number(v[row]),
    }
}

/// The table's rows as text cells, as the CSV writes them.
pub fn cells(table: &Table) -> impl Iterator<Item = Vec<String>> + '_ {
    (0..table.rows()).map(|row| table.columns.iter().map(|c| cell(c, row)).collect())
}

/// The table as CSV text.
pub fn to_string(table: &Table) -> String {
    analysis::csv_text::to_string(&table.names, cells(table))
}

/// Writes the table to `path`, gzip-compressed when `gzip` (with a zero timestamp, so the same
/// table always gives the same bytes).
pub fn write_file(table: &Table, path: &Path, gzip: bool) -> Result<(), ExportError> {
    let io = |error| ExportError::Io { path: path.to_path_buf(), error };
    let mut file = writer(path, gzip).map_err(io)?;
    file.write_all(to_string(table).as_bytes()).map_err(io)?;
    file.finish().map_err(io)
}

/// A buffered file writer, plain or gzip; `finish` flushes it (and ends the gzip stream).
pub(super) struct CsvWriter(WriterKind);

enum WriterKind {
    Plain(std::io::BufWriter<std::fs::File>),
    Gzip(flate2::write::GzEncoder<std::io::BufWriter<std::fs::File>>),
}

pub(super) fn writer(path: &Path, gzip: bool) -> std::io::Result<CsvWriter> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    Ok(CsvWriter(if gzip {
        WriterKind::Gzip(flate2::GzBuilder::new().mtime(0).write(file, flate2::Compression::best()))
    } else {
        WriterKind::Plain(file)
    }))
}

impl CsvWriter {
    pub(super) fn finish(self) -> std::io::Result<()> {
        match self.0 {
            WriterKind::Plain(mut file) => file.flush(),
            WriterKind::Gzip(encoder) => encoder.finish()?.flush(),
        }
    }
}

impl Write for CsvWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.0 {
            WriterKind::Plain(file) => file.write(buf),
            WriterKind::Gzip(encoder) => encoder.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.0 {
            WriterKind::Plain(file) => file.flush(),
            WriterKind::Gzip(encoder) => encoder.flush(),
        }
    }
}
