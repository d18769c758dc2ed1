//! Segmenting logs: the motion between samples (direction, speed, reversals), pump strokes and their phases (compression, extension), knees where
//! the check valve opens, and valve edges in actuator and transient logs.

pub mod motion;
pub mod strokes;
pub mod valve;
