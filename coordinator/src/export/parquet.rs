//! A [`Table`] as a Parquet file: one row group per batch, numbers as optional DOUBLE (a missing
//! value is a null), identifiers as INT64, text as UTF-8 BYTE_ARRAY, flags as BOOLEAN,
//! Snappy-compressed, with the table's metadata as the file's key-value metadata.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use super::{Column, ExportError, Table};

fn schema(table: &Table) -> parquet::errors::Result<Type> {
    let mut fields = Vec::new();
    for (name, column) in table.names.iter().zip(&table.columns) {
        let field = match column {
            Column::Text(_) => Type::primitive_type_builder(name, PhysicalType::BYTE_ARRAY)
                .with_logical_type(Some(LogicalType::String))
                .with_repetition(Repetition::REQUIRED),
            Column::Integer(_) => {
                Type::primitive_type_builder(name, PhysicalType::INT64).with_repetition(Repetition::REQUIRED)
            }
            Column::Boolean(_) => {
                Type::primitive_type_builder(name, PhysicalType::BOOLEAN).with_repetition(Repetition::REQUIRED)
            }
            Column::Number(_) => {
                Type::primitive_type_builder(name, PhysicalType::DOUBLE).with_repetition(Repetition::OPTIONAL)
            }
        };
        fields.push(Arc::new(field.build()?));
    }
    Type::group_type_builder("schema").with_fields(fields).build()
}

/// A Parquet file being written batch by batch (each batch one row group).
pub struct ParquetWriter {
    writer: SerializedFileWriter<File>,
}

impl ParquetWriter {
    /// Opens `path` for tables shaped like `like` (its names and column kinds).
    pub fn create(path: &Path, like: &Table) -> parquet::errors::Result<ParquetWriter> {
        let file = File::create(path).map_err(|e| parquet::errors::ParquetError::General(e.to_string()))?;
        let metadata = like.metadata.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect::<Vec<_>>();
        let properties = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_key_value_metadata((!metadata.is_empty()).then_some(metadata))
            .build();
        let writer = SerializedFileWriter::new(file, Arc::new(schema(like)?), Arc::new(properties))?;
        Ok(ParquetWriter { writer })
    }

    pub fn write(&mut self, table: &Table) -> parquet::errors::Result<()> {
        let mut row_group = self.writer.next_row_group()?;
        let mut columns = table.columns.iter();
        while let Some(mut writer) = row_group.next_column()? {
            let column = columns.next().expect("the schema has one column per table column");
            match column {
                Column::Text(values) => {
                    let bytes: Vec<ByteArray> = values.iter().map(|v| ByteArray::from(v.as_str())).collect();
                    writer.typed::<ByteArrayType>().write_batch(&bytes, None, None)?;
                }
                Column::Integer(values) => {
                    writer.typed::<Int64Type>().write_batch(values, None, None)?;
                }
                Column::Boolean(values) => {
                    writer.typed::<BoolType>().write_batch(values, None, None)?;
                }
                Column::Number(values) => {
                    let present: Vec<f64> = values.iter().flatten().copied().collect();
                    let levels: Vec<i16> = values.iter().map(|v| i16::from(v.is_some())).collect();
                    writer.typed::<DoubleType>().write_batch(&present, Some(&levels), None)?;
                }
            }
            writer.close()?;
        }
        row_group.close()?;
        Ok(())
    }

    pub fn finish(self) -> parquet::errors::Result<()> {
        self.writer.close()?;
        Ok(())
    }
}

pub fn write_file(table: &Table, path: &Path) -> Result<(), ExportError> {
    let error =
        |e: parquet::errors::ParquetError| ExportError::Parquet { path: path.to_path_buf(), error: e.to_string() };
    let mut writer = ParquetWriter::create(path, table).map_err(error)?;
    writer.write(table).map_err(error)?;
    writer.finish().map_err(error)
}
