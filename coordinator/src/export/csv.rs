//! A [`Table`] as CSV: a header line, numbers in Rust's shortest round-trip form, `true`/`false`,
//! an empty cell for a missing value. Text cells are quoted when they hold a comma, quote or
//! line break.

use std::io::Write;
use std::path::Path;

use super::{Column, ExportError, Table};

/// One cell of text, quoted if it must be.
pub fn quote(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

pub fn number(value: Option<f64>) -> String {
    value.map_or(String::new(), |v| v.to_string())
}

fn cell(column: &Column, row: usize) -> String {
    match column {
        Column::Text(v) => quote(&v[row]),
        Column::Boolean(v) => v[row].to_string(),
        Column::Number(v) => number(v[row]),
    }
}

/// The table as CSV text.
pub fn to_string(table: &Table) -> String {
    let mut out = table.names.iter().map(|n| quote(n)).collect::<Vec<_>>().join(",");
    out.push('\n');
    for row in 0..table.rows() {
        let cells: Vec<String> = table.columns.iter().map(|c| cell(c, row)).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

pub fn write_file(table: &Table, path: &Path) -> Result<(), ExportError> {
    let io = |error| ExportError::Io { path: path.to_path_buf(), error };
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    file.write_all(to_string(table).as_bytes()).map_err(io)?;
    file.flush().map_err(io)
}
