//! SVG fit reports drawn with plotters. [`figure`] holds the one chart type every report
//! uses (lines and dots over labelled axes); the per-kind modules lay out their figures.

pub mod figure;
pub mod history;
pub mod index;
pub mod lineage;

pub use figure::{Figure, Series, Style};
pub mod actuator;
pub mod pump;
pub mod transient;
