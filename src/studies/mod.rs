//! Studies over many runs: sweep tables converted to Parquet ([`parquet`]) and plotted ([`plot`]).

pub mod parquet;
pub mod plot;
