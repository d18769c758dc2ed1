//! Pump strokes: compression and extension phases from the displacement's trend.
