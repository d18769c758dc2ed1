//! The residual tables with the cargo feature `polars` (Parquet): `residual_table`'s tests
//! in a binary of their own, so that CI's `--features polars` line builds this module and
//! the library with the feature, not the whole suite a second time. Without the feature
//! the same module runs in `tests` (`tests/tests.rs`), where `.parquet` is refused.

#[allow(dead_code)]
mod common;
mod residual_table;
