//! Sweep tables as Parquet: [`csv_to_parquet`] converts the CSV that `evdevs sweep` writes
//! into a typed Parquet file, [`parquet_to_csv`] turns such a file back into the same CSV
//! bytes (so shards in either format merge, and round trips can be tested).
//!
//! The sweep table is `point,cycle,<parameter paths…>,status,<metric keys…>`: a header row,
//! then one row per (point, cycle). Its [`TableSchema`] says which columns are numbers:
//!
//! | [`ColumnKind`] | CSV cell | Parquet column |
//! | --- | --- | --- |
//! | `UInt` | an unsigned integer | `INT64`, logical type `INTEGER(64, unsigned)`, required |
//! | `Float` | a number as [`table::number`] prints it (`1400`, `0.3`, `1.5e-15`), or empty for null | `DOUBLE`, optional (empty cell = null) |
//! | `Text` | any text (a cycle name, a status, a parameter's RON) | `BYTE_ARRAY`, logical type `STRING`, required |
//!
//! Files are written with the Parquet 1.0 data pages and dictionary encoding (the cycle,
//! status and parameter columns repeat a few values), uncompressed (no codec is built in), in
//! row groups of at most [`ROW_GROUP_ROWS`] rows or about [`ROW_GROUP_BYTES`] of buffered
//! cells, whichever comes first: memory stays bounded whatever the number of rows. pandas,
//! polars, DuckDB and Spark read them.
//!
//! Reading accepts what a sweep table can be after another tool rewrote it: any of the three
//! column types above, required or optional (a null prints as an empty cell), in row groups of
//! any size (read in batches of [`READ_BATCH`] rows). Nested or other column types are
//! refused with [`ParquetError::UnsupportedColumn`].
//!
//! Neither function makes its output atomic: the caller writes into a temporary file and
//! renames it once the function returned `Ok`.

use std::fs::File;
use std::io::{Read, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use parquet::basic::{ConvertedType, LogicalType, Repetition, Type as PhysicalType};
use parquet::column::reader::{get_typed_column_reader, ColumnReaderImpl};
use parquet::data_type::{ByteArray, ByteArrayType, DataType, DoubleType, Int64Type};
use parquet::file::properties::{WriterProperties, WriterVersion};
use parquet::file::reader::{FileReader, RowGroupReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnDescriptor, Type};

use super::table;

/// Most rows in one row group written by [`csv_to_parquet`].
pub const ROW_GROUP_ROWS: usize = 65_536;
/// Approximate most bytes of cells buffered for one row group by [`csv_to_parquet`] (8 per
/// number, the length of each text) \[B\]: a row group closes early when its text is long.
pub const ROW_GROUP_BYTES: usize = 64 << 20;
/// Rows read from each column at a time by [`parquet_to_csv`].
pub const READ_BATCH: usize = 4096;

/// The type of one column of a sweep table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnKind {
    /// An unsigned integer (`point`): Parquet `UInt64`, never null.
    UInt,
    /// A number (a numeric parameter or metric): Parquet `Float64`, null for an empty cell.
    Float,
    /// Text (`cycle`, `status`, a non-numeric parameter's RON): a Parquet UTF-8 string.
    Text,
}

/// The columns of a sweep table, in order, with their types.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TableSchema {
    /// `(name, kind)` of each column, in the order of the CSV header.
    pub columns: Vec<(String, ColumnKind)>,
}

impl TableSchema {
    /// The column names, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.columns.iter().map(|(name, _)| name.as_str())
    }
}

/// An error converting a sweep table between CSV and Parquet.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ParquetError {
    /// The schema has no column.
    #[error("a sweep table needs at least one column")]
    NoColumns,
    /// Two columns of the schema share a name.
    #[error("column {0:?} appears twice")]
    DuplicateColumn(String),
    /// The CSV header is not the schema's list of names.
    #[error("the CSV header {found:?} is not the table's columns {expected:?}")]
    HeaderMismatch {
        /// The schema's names.
        expected: Vec<String>,
        /// The header read.
        found: Vec<String>,
    },
    /// A CSV cell that its column's kind cannot hold.
    #[error("line {line}, column {column:?}: {value:?} is not {expected}")]
    BadCell {
        /// The line of the CSV (1 = the header).
        line: u64,
        /// The column's name.
        column: String,
        /// The cell (lossily decoded when it is not UTF-8).
        value: String,
        /// What the column holds (`"an unsigned integer"`, …).
        expected: &'static str,
    },
    /// The CSV could not be read (malformed, a row with a different number of cells, I/O).
    #[error("reading the CSV table: {0}")]
    CsvRead(#[source] csv::Error),
    /// The CSV could not be written.
    #[error("writing the CSV table: {0}")]
    CsvWrite(#[source] csv::Error),
    /// A Parquet column that is not one of a sweep table's types.
    #[error(
        "column {column:?}: {found} is not a sweep table column (UInt64, Float64 or UTF-8 string)"
    )]
    UnsupportedColumn {
        /// The column's path.
        column: String,
        /// Its Parquet type.
        found: String,
    },
    /// The columns of one row group hold different numbers of rows.
    #[error("row group {group}: column {column:?} has {found} rows, the row group {expected}")]
    RowCount {
        /// The row group (from 0).
        group: usize,
        /// The column's name.
        column: String,
        /// Rows in the row group's metadata.
        expected: u64,
        /// Rows read from the column.
        found: u64,
    },
    /// The Parquet library refused to write, or to read a malformed file.
    #[error("Parquet: {0}")]
    Format(#[from] parquet::errors::ParquetError),
    /// The Parquet library panicked reading a malformed file (the panic's message).
    #[error("malformed Parquet file: {0}")]
    Malformed(String),
}

type Result<T> = std::result::Result<T, ParquetError>;

/// Converts a sweep CSV (its header must equal the schema's names) into Parquet: typed columns
/// (UInt64 for [`ColumnKind::UInt`], Float64 nullable for [`ColumnKind::Float`] — an empty
/// cell is null —, UTF-8 strings for [`ColumnKind::Text`]), in row groups of bounded size
/// (streaming: memory bounded whatever the row count). Returns the number of rows.
///
/// A number is stored as parsed and [`parquet_to_csv`] prints it with [`table::number`]: a
/// cell the sweep wrote comes back byte for byte, another spelling of the same number (`1e3`,
/// `+1.0`) comes back as the sweep prints it (`1000`, `1`), and a non-finite one (`NaN`,
/// `inf`) is stored as null, as the sweep writes it (an empty cell).
pub fn csv_to_parquet(csv: &mut dyn Read, schema: &TableSchema, out: File) -> Result<u64> {
    convert(csv, schema, out, ROW_GROUP_ROWS, ROW_GROUP_BYTES)
}

fn convert(
    csv: &mut dyn Read,
    schema: &TableSchema,
    out: File,
    max_rows: usize,
    max_bytes: usize,
) -> Result<u64> {
    let root = parquet_schema(schema)?;
    let mut rd = csv::ReaderBuilder::new().has_headers(true).from_reader(csv);
    check_header(&mut rd, schema)?;
    let mut writer = SerializedFileWriter::new(out, root, writer_properties())?;
    let mut group = RowGroup::new(schema);
    let mut record = csv::ByteRecord::new();
    let mut rows = 0u64;
    while rd
        .read_byte_record(&mut record)
        .map_err(ParquetError::CsvRead)?
    {
        group.push(schema, &record)?;
        rows += 1;
        if group.rows >= max_rows || group.bytes >= max_bytes {
            group.write(&mut writer)?;
        }
    }
    if group.rows > 0 {
        group.write(&mut writer)?;
    }
    writer.close()?;
    Ok(rows)
}

fn writer_properties() -> Arc<WriterProperties> {
    Arc::new(
        WriterProperties::builder()
            .set_writer_version(WriterVersion::PARQUET_1_0)
            .set_created_by(format!("evdevs {}", env!("CARGO_PKG_VERSION")))
            .build(),
    )
}

/// The Parquet message type of a schema: one top-level column per entry.
fn parquet_schema(schema: &TableSchema) -> Result<Arc<Type>> {
    if schema.columns.is_empty() {
        return Err(ParquetError::NoColumns);
    }
    let mut fields = Vec::with_capacity(schema.columns.len());
    for (i, (name, kind)) in schema.columns.iter().enumerate() {
        if schema.columns[..i].iter().any(|(n, _)| n == name) {
            return Err(ParquetError::DuplicateColumn(name.clone()));
        }
        let (physical, logical, repetition) = match kind {
            ColumnKind::UInt => (
                PhysicalType::INT64,
                Some(LogicalType::Integer {
                    bit_width: 64,
                    is_signed: false,
                }),
                Repetition::REQUIRED,
            ),
            ColumnKind::Float => (PhysicalType::DOUBLE, None, Repetition::OPTIONAL),
            ColumnKind::Text => (
                PhysicalType::BYTE_ARRAY,
                Some(LogicalType::String),
                Repetition::REQUIRED,
            ),
        };
        let field = Type::primitive_type_builder(name, physical)
            .with_repetition(repetition)
            .with_logical_type(logical)
            .build()?;
        fields.push(Arc::new(field));
    }
    Ok(Arc::new(
        Type::group_type_builder("sweep")
            .with_fields(fields)
            .build()?,
    ))
}

fn check_header(rd: &mut csv::Reader<&mut dyn Read>, schema: &TableSchema) -> Result<()> {
    let header = rd.byte_headers().map_err(ParquetError::CsvRead)?;
    if header.iter().eq(schema.names().map(str::as_bytes)) {
        return Ok(());
    }
    Err(ParquetError::HeaderMismatch {
        expected: schema.names().map(str::to_string).collect(),
        found: header
            .iter()
            .map(|h| String::from_utf8_lossy(h).into_owned())
            .collect(),
    })
}

/// The cells of one column buffered for a row group.
enum Cells {
    /// `u64` values, their bits stored as `i64` (Parquet's physical type for UInt64).
    UInt(Vec<i64>),
    /// The non-null values, and one definition level per row (0 = null, 1 = a value).
    Float(Vec<f64>, Vec<i16>),
    Text(Vec<ByteArray>),
}

/// The rows of the row group being filled, column by column.
struct RowGroup {
    columns: Vec<Cells>,
    rows: usize,
    bytes: usize,
}

impl RowGroup {
    fn new(schema: &TableSchema) -> Self {
        let columns = schema
            .columns
            .iter()
            .map(|(_, kind)| match kind {
                ColumnKind::UInt => Cells::UInt(Vec::new()),
                ColumnKind::Float => Cells::Float(Vec::new(), Vec::new()),
                ColumnKind::Text => Cells::Text(Vec::new()),
            })
            .collect();
        RowGroup {
            columns,
            rows: 0,
            bytes: 0,
        }
    }

    /// Appends one CSV record (whose length the reader checked against the header).
    fn push(&mut self, schema: &TableSchema, record: &csv::ByteRecord) -> Result<()> {
        for (c, (cells, cell)) in self.columns.iter_mut().zip(record).enumerate() {
            let bad = |expected| ParquetError::BadCell {
                line: record.position().map_or(0, |p| p.line()),
                column: schema.columns[c].0.clone(),
                value: String::from_utf8_lossy(cell).into_owned(),
                expected,
            };
            match cells {
                Cells::UInt(values) => {
                    let v = parse::<u64>(cell).ok_or_else(|| bad("an unsigned integer"))?;
                    values.push(v as i64);
                    self.bytes += 8;
                }
                Cells::Float(_, defs) if cell.is_empty() => defs.push(0),
                Cells::Float(values, defs) => {
                    let v = parse::<f64>(cell).ok_or_else(|| bad("a number"))?;
                    if v.is_finite() {
                        values.push(v);
                        defs.push(1);
                        self.bytes += 8;
                    } else {
                        defs.push(0);
                    }
                }
                Cells::Text(values) => {
                    std::str::from_utf8(cell).map_err(|_| bad("UTF-8 text"))?;
                    values.push(ByteArray::from(cell.to_vec()));
                    self.bytes += cell.len() + 8;
                }
            }
        }
        self.rows += 1;
        Ok(())
    }

    /// Writes the buffered rows as one row group and empties the buffers.
    fn write(&mut self, writer: &mut SerializedFileWriter<File>) -> Result<()> {
        let mut group = writer.next_row_group()?;
        for cells in &mut self.columns {
            let Some(mut column) = group.next_column()? else {
                return Err(parquet::errors::ParquetError::General(
                    "the row group has fewer columns than the schema".into(),
                )
                .into());
            };
            match cells {
                Cells::UInt(values) => column.typed::<Int64Type>().write_batch(values, None, None),
                Cells::Float(values, defs) => {
                    column
                        .typed::<DoubleType>()
                        .write_batch(values, Some(defs), None)
                }
                Cells::Text(values) => column
                    .typed::<ByteArrayType>()
                    .write_batch(values, None, None),
            }?;
            column.close()?;
            match cells {
                Cells::UInt(values) => values.clear(),
                Cells::Float(values, defs) => {
                    values.clear();
                    defs.clear();
                }
                Cells::Text(values) => values.clear(),
            }
        }
        group.close()?;
        self.rows = 0;
        self.bytes = 0;
        Ok(())
    }
}

fn parse<T: std::str::FromStr>(cell: &[u8]) -> Option<T> {
    std::str::from_utf8(cell).ok()?.parse().ok()
}

/// The inverse of [`csv_to_parquet`]: a Parquet sweep table back to its CSV text, byte-identical
/// to what was converted (numbers printed with [`table::number`], quoted as the csv crate's
/// default writer quotes),
/// so Parquet shard files can be merged and round trips tested. Returns the table's schema,
/// read from the file's column types, and its number of rows.
///
/// On an error, `out` may hold part of the table. The parquet crate panics on some malformed
/// files instead of returning an error: such a panic is caught and returned as
/// [`ParquetError::Malformed`] (the panic hook still prints it; with `panic = "abort"` the
/// process aborts).
pub fn parquet_to_csv(input: File, out: &mut dyn Write) -> Result<(TableSchema, u64)> {
    catch_unwind(AssertUnwindSafe(|| copy_table(input, out))).unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "non-string panic payload".into());
        Err(ParquetError::Malformed(message))
    })
}

fn copy_table(input: File, out: &mut dyn Write) -> Result<(TableSchema, u64)> {
    let reader = SerializedFileReader::new(input)?;
    let descr = reader.metadata().file_metadata().schema_descr_ptr();
    let schema = TableSchema {
        columns: descr
            .columns()
            .iter()
            .map(|c| Ok((c.name().to_string(), column_kind(c)?)))
            .collect::<Result<_>>()?,
    };
    if schema.columns.is_empty() {
        return Err(ParquetError::NoColumns);
    }
    let mut wtr = csv::Writer::from_writer(out);
    wtr.write_record(schema.names())
        .map_err(ParquetError::CsvWrite)?;
    let mut rows = 0u64;
    for g in 0..reader.num_row_groups() {
        rows += copy_row_group(reader.get_row_group(g)?.as_ref(), g, &schema, &mut wtr)?;
    }
    wtr.flush().map_err(|e| ParquetError::CsvWrite(e.into()))?;
    Ok((schema, rows))
}

/// The kind of a leaf column, if it is a top-level column of one of the three types.
fn column_kind(c: &ColumnDescriptor) -> Result<ColumnKind> {
    let unsupported = || ParquetError::UnsupportedColumn {
        column: c.path().string(),
        found: format!(
            "{} {} ({:?}, {})",
            c.self_type().get_basic_info().repetition(),
            c.physical_type(),
            c.logical_type(),
            c.converted_type()
        ),
    };
    if c.path().parts().len() != 1 || c.max_rep_level() != 0 {
        return Err(unsupported());
    }
    let logical = c.logical_type();
    match c.physical_type() {
        PhysicalType::INT64
            if logical
                == Some(LogicalType::Integer {
                    bit_width: 64,
                    is_signed: false,
                })
                || c.converted_type() == ConvertedType::UINT_64 =>
        {
            Ok(ColumnKind::UInt)
        }
        PhysicalType::DOUBLE if logical.is_none() => Ok(ColumnKind::Float),
        PhysicalType::BYTE_ARRAY
            if logical == Some(LogicalType::String)
                || c.converted_type() == ConvertedType::UTF8 =>
        {
            Ok(ColumnKind::Text)
        }
        _ => Err(unsupported()),
    }
}

/// Writes the rows of one row group as CSV records; returns their number.
fn copy_row_group(
    group: &dyn RowGroupReader,
    g: usize,
    schema: &TableSchema,
    wtr: &mut csv::Writer<&mut dyn Write>,
) -> Result<u64> {
    let mut columns = (0..schema.columns.len())
        .map(|i| ColumnCursor::new(group, i, schema.columns[i].1))
        .collect::<Result<Vec<_>>>()?;
    let expected = u64::try_from(group.metadata().num_rows()).unwrap_or(0);
    let mut done = 0u64;
    let mut cell = Vec::new();
    loop {
        let mut batch = None;
        for (c, column) in columns.iter_mut().enumerate() {
            let n = column.fill(READ_BATCH)?;
            if *batch.get_or_insert(n) != n {
                return Err(row_count(g, schema, c, expected, done + n as u64));
            }
        }
        let n = batch.unwrap_or(0);
        if n == 0 {
            break;
        }
        for row in 0..n {
            for (c, column) in columns.iter_mut().enumerate() {
                cell.clear();
                column
                    .format(row, &mut cell)
                    .ok_or_else(|| row_count(g, schema, c, expected, done + row as u64))?;
                wtr.write_field(&cell).map_err(ParquetError::CsvWrite)?;
            }
            wtr.write_record(None::<&[u8]>)
                .map_err(ParquetError::CsvWrite)?;
        }
        done += n as u64;
    }
    if done != expected {
        return Err(row_count(g, schema, 0, expected, done));
    }
    Ok(done)
}

fn row_count(g: usize, schema: &TableSchema, c: usize, expected: u64, found: u64) -> ParquetError {
    ParquetError::RowCount {
        group: g,
        column: schema.columns[c].0.clone(),
        expected,
        found,
    }
}

/// One column of a row group being read in batches.
enum ColumnCursor {
    UInt(Batch<Int64Type>),
    Float(Batch<DoubleType>),
    Text(Batch<ByteArrayType>),
}

impl ColumnCursor {
    fn new(group: &dyn RowGroupReader, i: usize, kind: ColumnKind) -> Result<Self> {
        let nullable = group.metadata().column(i).column_descr().max_def_level() > 0;
        let reader = group.get_column_reader(i)?;
        Ok(match kind {
            ColumnKind::UInt => ColumnCursor::UInt(Batch::new(reader, nullable)),
            ColumnKind::Float => ColumnCursor::Float(Batch::new(reader, nullable)),
            ColumnKind::Text => ColumnCursor::Text(Batch::new(reader, nullable)),
        })
    }

    /// Reads the next batch of at most `max` rows; returns its number of rows.
    fn fill(&mut self, max: usize) -> Result<usize> {
        match self {
            ColumnCursor::UInt(b) => b.fill(max),
            ColumnCursor::Float(b) => b.fill(max),
            ColumnCursor::Text(b) => b.fill(max),
        }
    }

    /// Appends the cell of the batch's `row` (rows taken in order) to `out`: nothing for a
    /// null, the number as [`table::number`] prints it, the text's bytes. `None` when the batch has no
    /// value left (a malformed file).
    fn format(&mut self, row: usize, out: &mut Vec<u8>) -> Option<()> {
        // Writing into a `Vec` cannot fail.
        match self {
            ColumnCursor::UInt(b) => {
                if let Some(&v) = b.cell(row)? {
                    let _ = write!(out, "{}", v as u64);
                }
            }
            ColumnCursor::Float(b) => {
                if let Some(&v) = b.cell(row)? {
                    out.extend_from_slice(table::number(v).as_bytes());
                }
            }
            ColumnCursor::Text(b) => {
                if let Some(v) = b.cell(row)? {
                    out.extend_from_slice(v.data());
                }
            }
        }
        Some(())
    }
}

/// A batch of rows read from one column: the non-null values and, when the column is
/// optional, one definition level per row.
struct Batch<T: DataType> {
    reader: ColumnReaderImpl<T>,
    nullable: bool,
    values: Vec<T::T>,
    defs: Vec<i16>,
    next: usize,
}

impl<T: DataType> Batch<T> {
    fn new(reader: parquet::column::reader::ColumnReader, nullable: bool) -> Self {
        Batch {
            reader: get_typed_column_reader::<T>(reader),
            nullable,
            values: Vec::new(),
            defs: Vec::new(),
            next: 0,
        }
    }

    fn fill(&mut self, max: usize) -> Result<usize> {
        self.values.clear();
        self.defs.clear();
        self.next = 0;
        let defs = self.nullable.then_some(&mut self.defs);
        let (rows, _, _) = self
            .reader
            .read_records(max, defs, None, &mut self.values)?;
        Ok(rows)
    }

    /// The cell of `row`: `Some(None)` for a null, `None` past the batch's data.
    fn cell(&mut self, row: usize) -> Option<Option<&T::T>> {
        if self.nullable && *self.defs.get(row)? == 0 {
            return Some(None);
        }
        let v = self.values.get(self.next)?;
        self.next += 1;
        Some(Some(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::data_type::Int32Type;
    use parquet::file::writer::SerializedColumnWriter;
    use std::io::{Seek, SeekFrom};

    fn schema(params: &[(&str, ColumnKind)], metrics: &[&str]) -> TableSchema {
        let mut columns = vec![
            ("point".to_string(), ColumnKind::UInt),
            ("cycle".to_string(), ColumnKind::Text),
        ];
        columns.extend(params.iter().map(|(n, k)| (n.to_string(), *k)));
        columns.push(("status".to_string(), ColumnKind::Text));
        columns.extend(metrics.iter().map(|m| (m.to_string(), ColumnKind::Float)));
        TableSchema { columns }
    }

    /// A sweep table as `evdevs sweep` writes it: `points` points on two cycles, every
    /// seventh point failed (an error with commas, quotes and a line break; empty metrics),
    /// a text parameter in RON, metrics that are sometimes null and span f64's range.
    fn sweep_csv(points: u64) -> (TableSchema, Vec<u8>) {
        let schema = schema(
            &[
                ("wheels.road_load.mass_kg", ColumnKind::Float),
                ("battery.capacity", ColumnKind::Text),
            ],
            &["battery_wh_per_km", "energy_kwh.aero", "fuel_l"],
        );
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(schema.names()).unwrap();
        for p in 0..points {
            for cycle in ["hwfet", "udds"] {
                let failed = p % 7 == 3;
                let mass = table::number(1200.0 + p as f64 * 0.1);
                let capacity = format!("EnergyWh({:?})", 40_000.0 + p as f64);
                let status = if failed {
                    "battery: \"soc\" out of range, 1.2 > 1\nat t = 3 s".to_string()
                } else {
                    "ok".to_string()
                };
                let wh = table::number(100.0 / (p as f64 + 3.0));
                let aero = if p % 5 == 0 {
                    String::new()
                } else {
                    table::number(1e-300 * p as f64)
                };
                let fuel = table::number(f64::MAX / (p as f64 + 1.0));
                let metrics = if failed {
                    ["", "", ""].map(String::from)
                } else {
                    [wh, aero, fuel]
                };
                let mut row = vec![p.to_string(), cycle.to_string(), mass, capacity, status];
                row.extend(metrics);
                w.write_record(&row).unwrap();
            }
        }
        (schema, w.into_inner().unwrap())
    }

    fn to_parquet(csv: &[u8], schema: &TableSchema, rows: usize, bytes: usize) -> (File, u64) {
        let mut file = tempfile::tempfile().unwrap();
        let n = convert(
            &mut &csv[..],
            schema,
            file.try_clone().unwrap(),
            rows,
            bytes,
        )
        .unwrap();
        file.seek(SeekFrom::Start(0)).unwrap();
        (file, n)
    }

    fn back(file: File) -> (TableSchema, u64, Vec<u8>) {
        let mut out = Vec::new();
        let (schema, n) = parquet_to_csv(file, &mut out).unwrap();
        (schema, n, out)
    }

    fn row_groups(file: &File) -> usize {
        SerializedFileReader::new(file.try_clone().unwrap())
            .unwrap()
            .num_row_groups()
    }

    #[test]
    fn round_trip_is_byte_identical_across_many_row_groups() {
        let (schema, csv) = sweep_csv(50);
        assert!(csv.windows(2).any(|w| w == b",,"), "has empty cells");
        let (file, n) = to_parquet(&csv, &schema, 7, ROW_GROUP_BYTES);
        assert_eq!(n, 100);
        assert_eq!(row_groups(&file), 100usize.div_ceil(7));
        let (read_schema, m, out) = back(file);
        assert_eq!((read_schema, m), (schema, 100));
        assert_eq!(
            String::from_utf8(out).unwrap(),
            String::from_utf8(csv).unwrap()
        );
    }

    #[test]
    fn long_row_groups_are_read_in_batches() {
        let (schema, csv) = sweep_csv(READ_BATCH as u64 + 123);
        let (file, n) = to_parquet(&csv, &schema, ROW_GROUP_ROWS, ROW_GROUP_BYTES);
        assert_eq!(n as usize, 2 * (READ_BATCH + 123));
        assert_eq!(row_groups(&file), 1);
        assert!(back(file).2 == csv);
    }

    #[test]
    fn long_text_closes_row_groups_early() {
        let (schema, csv) = sweep_csv(40);
        // Each row buffers at least 5 numbers and 3 texts: 64 bytes hold at most one row.
        let (file, _) = to_parquet(&csv, &schema, ROW_GROUP_ROWS, 64);
        assert_eq!(row_groups(&file), 80);
        assert!(back(file).2 == csv);
    }

    #[test]
    fn extreme_values_and_an_empty_table_round_trip() {
        let schema = schema(&[], &["x"]);
        let mut csv = b"point,cycle,status,x\n".to_vec();
        let (file, n) = to_parquet(&csv, &schema, 10, ROW_GROUP_BYTES);
        assert_eq!((row_groups(&file), n), (0, 0));
        assert!(back(file).2 == csv);
        let xs = [
            f64::MIN_POSITIVE,
            -0.0,
            1e15,
            12972.0,
            0.1 + 0.2,
            -1.5e-15,
            f64::NAN,
        ];
        for (p, x) in [u64::MAX, 0, 1 << 63, 7, 8, 9, 10].into_iter().zip(xs) {
            writeln!(csv, "{p},\"a \"\"b\"\"\",ok,{}", table::number(x)).unwrap();
        }
        assert!(String::from_utf8_lossy(&csv).contains(",ok,0\n") && csv.ends_with(b",ok,\n"));
        let (file, n) = to_parquet(&csv, &schema, 2, ROW_GROUP_BYTES);
        assert_eq!(n, 7);
        assert_eq!(
            String::from_utf8(back(file).2).unwrap(),
            String::from_utf8(csv).unwrap()
        );
    }

    #[test]
    fn other_spellings_come_back_as_the_sweep_prints_them() {
        let schema = schema(&[], &["x"]);
        let csv = "point,cycle,status,x\n0,c,ok,1e3\n1,c,ok,NaN\n2,c,ok,+1.0\n3,c,ok,-inf\n4,c,ok,2.5E-20\n";
        let (file, _) = to_parquet(csv.as_bytes(), &schema, 10, ROW_GROUP_BYTES);
        let reader = SerializedFileReader::new(file.try_clone().unwrap()).unwrap();
        let stats = reader
            .metadata()
            .row_group(0)
            .column(3)
            .statistics()
            .cloned();
        assert_eq!(
            stats.and_then(|s| s.null_count_opt()),
            Some(2),
            "NaN and -inf are null"
        );
        let out = String::from_utf8(back(file).2).unwrap();
        assert_eq!(
            out,
            "point,cycle,status,x\n0,c,ok,1000\n1,c,ok,\n2,c,ok,1\n3,c,ok,\n4,c,ok,2.5e-20\n"
        );
    }

    #[test]
    fn the_file_has_typed_columns() {
        let (schema, csv) = sweep_csv(3);
        let (file, _) = to_parquet(&csv, &schema, 10, ROW_GROUP_BYTES);
        let reader = SerializedFileReader::new(file).unwrap();
        let descr = reader.metadata().file_metadata().schema_descr_ptr();
        let col = |i: usize| {
            let c = descr.column(i);
            (c.physical_type(), c.converted_type(), c.max_def_level())
        };
        assert_eq!(col(0), (PhysicalType::INT64, ConvertedType::UINT_64, 0));
        assert_eq!(col(1), (PhysicalType::BYTE_ARRAY, ConvertedType::UTF8, 0));
        assert_eq!(col(2), (PhysicalType::DOUBLE, ConvertedType::NONE, 1));
        assert_eq!(col(3), (PhysicalType::BYTE_ARRAY, ConvertedType::UTF8, 0));
        assert_eq!(reader.metadata().file_metadata().num_rows(), 6);
    }

    fn convert_err(csv: &str, schema: &TableSchema) -> ParquetError {
        let file = tempfile::tempfile().unwrap();
        csv_to_parquet(&mut csv.as_bytes(), schema, file).unwrap_err()
    }

    #[test]
    fn bad_tables_are_typed_errors() {
        let s = schema(&[("m", ColumnKind::Float)], &["e"]);
        let e = convert_err("point,cycle,m,status,x\n", &s);
        assert!(
            matches!(&e, ParquetError::HeaderMismatch { found, .. } if found[4] == "x"),
            "{e}"
        );
        let e = convert_err(
            "point,cycle,m,status,e\n0,udds,1,ok,2\n-1,udds,1,ok,2\n",
            &s,
        );
        assert!(
            matches!(&e, ParquetError::BadCell { line: 3, column, value, .. }
                if column == "point" && value == "-1"),
            "{e}"
        );
        let e = convert_err("point,cycle,m,status,e\n0,udds,heavy,ok,2\n", &s);
        assert!(
            matches!(&e, ParquetError::BadCell { line: 2, column, .. } if column == "m"),
            "{e}"
        );
        let e = convert_err("point,cycle,m,status,e\n0,udds,1,ok\n", &s);
        assert!(matches!(e, ParquetError::CsvRead(_)), "{e}");
        let e = convert_err(
            "point,point\n",
            &schema(&[("point", ColumnKind::UInt)], &[]),
        );
        assert!(
            matches!(&e, ParquetError::DuplicateColumn(c) if c == "point"),
            "{e}"
        );
        let e = convert_err("", &TableSchema::default());
        assert!(matches!(e, ParquetError::NoColumns), "{e}");
    }

    #[test]
    fn a_file_that_is_not_parquet_or_cut_short_is_an_error() {
        let (schema, csv) = sweep_csv(20);
        let (mut file, _) = to_parquet(&csv, &schema, 8, ROW_GROUP_BYTES);
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).unwrap();
        for len in [0, 4, bytes.len() / 2, bytes.len() - 1] {
            let mut cut = tempfile::tempfile().unwrap();
            cut.write_all(&bytes[..len]).unwrap();
            cut.seek(SeekFrom::Start(0)).unwrap();
            let e = parquet_to_csv(cut, &mut Vec::new()).unwrap_err();
            assert!(matches!(e, ParquetError::Format(_)), "{len}: {e}");
        }
    }

    /// A file as another tool may write it: `fields`, one row group of three rows.
    fn foreign(fields: Vec<Type>, fill: impl Fn(usize, &mut SerializedColumnWriter)) -> File {
        let fields = fields.into_iter().map(Arc::new).collect();
        let root = Type::group_type_builder("schema")
            .with_fields(fields)
            .build()
            .unwrap();
        let mut file = tempfile::tempfile().unwrap();
        let props = Arc::new(WriterProperties::builder().build());
        let mut w =
            SerializedFileWriter::new(file.try_clone().unwrap(), Arc::new(root), props).unwrap();
        let mut group = w.next_row_group().unwrap();
        let mut i = 0;
        while let Some(mut column) = group.next_column().unwrap() {
            fill(i, &mut column);
            column.close().unwrap();
            i += 1;
        }
        group.close().unwrap();
        w.close().unwrap();
        file.seek(SeekFrom::Start(0)).unwrap();
        file
    }

    fn field(name: &str, t: PhysicalType, logical: Option<LogicalType>, r: Repetition) -> Type {
        Type::primitive_type_builder(name, t)
            .with_repetition(r)
            .with_logical_type(logical)
            .build()
            .unwrap()
    }

    #[test]
    fn optional_columns_of_other_writers_read_nulls_as_empty_cells() {
        let uint = LogicalType::Integer {
            bit_width: 64,
            is_signed: false,
        };
        let fields = vec![
            field(
                "point",
                PhysicalType::INT64,
                Some(uint),
                Repetition::OPTIONAL,
            ),
            field(
                "cycle",
                PhysicalType::BYTE_ARRAY,
                Some(LogicalType::String),
                Repetition::OPTIONAL,
            ),
        ];
        let file = foreign(fields, |i, column| {
            let defs = [[1, 0, 1], [1, 1, 0]][i];
            if i == 0 {
                column
                    .typed::<Int64Type>()
                    .write_batch(&[1, 3], Some(&defs), None)
                    .unwrap();
            } else {
                let v = [ByteArray::from("a"), ByteArray::from("b,c")];
                column
                    .typed::<ByteArrayType>()
                    .write_batch(&v, Some(&defs), None)
                    .unwrap();
            }
        });
        let (schema, n, out) = back(file);
        assert_eq!(n, 3);
        assert_eq!(schema.columns[0], ("point".to_string(), ColumnKind::UInt));
        assert_eq!(schema.columns[1], ("cycle".to_string(), ColumnKind::Text));
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "point,cycle\n1,a\n,\"b,c\"\n3,\n"
        );
    }

    #[test]
    fn other_column_types_are_refused() {
        let fields = vec![field("n", PhysicalType::INT32, None, Repetition::REQUIRED)];
        let file = foreign(fields, |_, column| {
            column
                .typed::<Int32Type>()
                .write_batch(&[1, 2, 3], None, None)
                .unwrap();
        });
        let e = parquet_to_csv(file, &mut Vec::new()).unwrap_err();
        assert!(
            matches!(&e, ParquetError::UnsupportedColumn { column, .. } if column == "n"),
            "{e}"
        );
    }

    /// Single-byte corruptions: the parquet crate panics on some of them (about 4 % of all
    /// flips of a small file); every one must come back as a value, never as a panic.
    #[test]
    fn corrupt_bytes_never_panic() {
        let (schema, csv) = sweep_csv(30);
        let (mut file, _) = to_parquet(&csv, &schema, 16, ROW_GROUP_BYTES);
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).unwrap();
        let mut malformed = 0;
        for i in (0..bytes.len()).step_by(3) {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            let mut t = tempfile::tempfile().unwrap();
            t.write_all(&b).unwrap();
            t.seek(SeekFrom::Start(0)).unwrap();
            let result = catch_unwind(AssertUnwindSafe(|| parquet_to_csv(t, &mut Vec::new())));
            let result = result.unwrap_or_else(|_| panic!("flipping byte {i} panicked"));
            malformed += matches!(result, Err(ParquetError::Malformed(_))) as usize;
        }
        assert!(
            malformed > 0,
            "no flip reached a panic of the parquet crate: a weak test"
        );
    }
}
