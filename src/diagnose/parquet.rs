//! The residual table as Apache Parquet, through polars (`--features polars`): a
//! DataFrame of the table's columns, `file` and `regime` as strings, `line` as a
//! nullable Int64, every number as a nullable Float64 (null where the table holds NaN).

use super::table::ResidualTable;
use polars::prelude::*;

/// The table as a polars DataFrame, columns in the table's order.
pub fn to_dataframe(t: &ResidualTable) -> PolarsResult<DataFrame> {
    let numbers = |values: &[f64]| -> Vec<Option<f64>> {
        values.iter().map(|x| (!x.is_nan()).then_some(*x)).collect()
    };
    let line: Vec<Option<i64>> = t
        .line
        .iter()
        .map(|&l| (l > 0).then_some(l as i64))
        .collect();
    let mut columns = vec![
        Column::new("file".into(), &t.file),
        Column::new("line".into(), line),
        Column::new(
            t.numbers[0].name.as_str().into(),
            numbers(&t.numbers[0].values),
        ),
        Column::new("regime".into(), &t.regime),
    ];
    columns.extend(
        t.numbers[1..]
            .iter()
            .map(|c| Column::new(c.name.as_str().into(), numbers(&c.values))),
    );
    DataFrame::new(t.rows(), columns)
}

/// The table as the bytes of a Parquet file (zstd-compressed, polars' default).
pub fn to_parquet(t: &ResidualTable) -> PolarsResult<Vec<u8>> {
    let mut df = to_dataframe(t)?;
    let mut bytes = Vec::new();
    ParquetWriter::new(&mut bytes).finish(&mut df)?;
    Ok(bytes)
}
