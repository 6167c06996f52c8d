//! Placeholder until the Parquet branch lands.
#![allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnKind {
    UInt,
    Float,
    Text,
}
pub struct TableSchema {
    pub columns: Vec<(String, ColumnKind)>,
}
#[derive(Debug, thiserror::Error)]
#[error("parquet: {0}")]
pub struct ParquetError(String);
pub fn csv_to_parquet(
    _csv: &mut dyn std::io::Read,
    _schema: &TableSchema,
    _out: std::fs::File,
) -> Result<u64, ParquetError> {
    Err(ParquetError("todo".into()))
}
pub fn parquet_to_csv(
    _input: std::fs::File,
    _out: &mut dyn std::io::Write,
) -> Result<(TableSchema, u64), ParquetError> {
    Err(ParquetError("todo".into()))
}
