//! Segmenting logs: pump strokes and their phases (compression, extension), knees where
//! the check valve opens, and valve edges in actuator and transient logs.

pub mod strokes;
pub mod valve;
