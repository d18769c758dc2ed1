//! Valve edges: where the `Valve` channel goes from 0 to 1.
