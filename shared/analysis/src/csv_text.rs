//! The one CSV writer of pulsefarm's tables (the dataset, the export's tables, `tables.csv`):
//! the `csv` crate, a cell quoted only when it holds a comma, quote or line break, `\n` line
//! ends, numbers in Rust's shortest round-trip form and an empty cell for a missing one.

/// A number's cell: shortest round-trip text, empty when missing.
pub fn number(value: Option<f64>) -> String {
    value.map_or(String::new(), |v| v.to_string())
}

/// The CSV text of a header and its rows.
pub fn to_string<H, R, C>(header: H, rows: R) -> String
where
    H: IntoIterator,
    H::Item: AsRef<[u8]>,
    R: IntoIterator<Item = C>,
    C: IntoIterator,
    C::Item: AsRef<[u8]>,
{
    let mut bytes = Vec::new();
    write(&mut bytes, header, rows).expect("writing CSV into memory cannot fail");
    String::from_utf8(bytes).expect("CSV of UTF-8 cells is UTF-8")
}

/// Writes a header and its rows as CSV to `out`.
pub fn write<W, H, R, C>(out: W, header: H, rows: R) -> std::io::Result<()>
where
    W: std::io::Write,
    H: IntoIterator,
    H::Item: AsRef<[u8]>,
    R: IntoIterator<Item = C>,
    C: IntoIterator,
    C::Item: AsRef<[u8]>,
{
    let mut writer = csv::WriterBuilder::new()
        .quote_style(csv::QuoteStyle::Necessary)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(out);
    let io = |error: csv::Error| match error.into_kind() {
        csv::ErrorKind::Io(error) => error,
        other => std::io::Error::other(format!("{other:?}")),
    };
    writer.write_record(header).map_err(io)?;
    for row in rows {
        writer.write_record(row).map_err(io)?;
    }
    writer.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_quoted_only_when_they_must_be() {
        let text = to_string(["a", "b,c"], [vec!["1", ""], vec!["say \"hi\"", "x\ny"]]);
        assert_eq!(text, "a,\"b,c\"\n1,\n\"say \"\"hi\"\"\",\"x\ny\"\n");
    }

    #[test]
    fn numbers_are_shortest_round_trip_and_missing_is_empty() {
        assert_eq!(number(Some(0.1 + 0.2)), "0.30000000000000004");
        assert_eq!(number(Some(1e-5)), "0.00001");
        assert_eq!(number(Some(75.0)), "75");
        assert_eq!(number(None), "");
    }
}
