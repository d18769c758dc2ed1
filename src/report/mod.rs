//! SVG fit reports drawn with plotters. [`figure`] holds the one chart type every report
//! uses (lines and dots over labelled axes, shaded bands beneath); [`band`] puts the
//! model's 95 % band on the force figures; the per-kind modules lay out their figures.

pub mod band;
pub mod figure;
pub mod history;
pub mod index;
pub mod lineage;

pub use figure::{Figure, Series, Style};
pub mod actuator;
pub mod pump;
pub mod transient;
