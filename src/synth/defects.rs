//! Measurement defects the simulator can hide in its logs, beside the physics: isolated
//! single-sample glitches and a misplaced decimal mark. They act on the measured channels
//! after the noise, never on the rig's physics, so they are what a fit must see through or
//! name (issues 9 and 13). A load-cell offset is the catalogue's `load-cell-offset`
//! (`synth --offset` sets it), so it has one code path, the effect's.

use super::Channels;
use crate::dataset::Kind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The defects of a simulated data set (all off by default).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Defects {
    /// isolated glitches: this many single samples per log, at seeded random rows away
    /// from each other, each `±spike_n` N on the force
    #[serde(default)]
    pub spikes: usize,
    /// the glitches' amplitude, N
    #[serde(default)]
    pub spike_n: f64,
    /// misplaced decimal marks: rows of one channel written x10
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub decimal_slips: Vec<DecimalSlip>,
}

/// Rows of one log where a channel is written x10 (the 24Zack export's defect).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecimalSlip {
    /// the log, by name (`pump_01`)
    pub log: String,
    /// the first file line written x10
    pub line: usize,
    /// how many consecutive rows
    pub rows: usize,
    /// `extension`, `load` or `pressure`
    pub channel: String,
}

impl Defects {
    /// Whether any defect is switched on.
    pub fn any(&self) -> bool {
        self.spikes > 0 || !self.decimal_slips.is_empty()
    }

    /// The rows of a log of `n` rows that carry a glitch, seeded by (`seed`, kind, index):
    /// spread out so that no two are neighbours.
    pub fn spike_rows(&self, seed: u64, kind: Kind, index: usize, n: usize) -> Vec<usize> {
        if self.spikes == 0 || n < 3 * self.spikes + 2 {
            return vec![];
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_5b1c);
        let kind_no = Kind::ALL.iter().position(|k| *k == kind).unwrap_or(0) as u64;
        rng.set_stream((kind_no << 32) | index as u64);
        let mut rows: Vec<usize> = Vec::with_capacity(self.spikes);
        while rows.len() < self.spikes {
            let i = rng.random_range(1..n - 1);
            if rows.iter().all(|&j| j.abs_diff(i) > 2) {
                rows.push(i);
            }
        }
        rows.sort_unstable();
        rows
    }

    /// Apply the defects to one log's measured channels: `name` is the log's name,
    /// `first_data_line` the file line of its first row.
    pub(crate) fn apply(
        &self,
        (seed, kind, index): (u64, Kind, usize),
        name: &str,
        first_data_line: usize,
        m: &mut Channels,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xa11_5e9);
        rng.set_stream(index as u64);
        for i in self.spike_rows(seed, kind, index, m.load.len()) {
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            m.load[i] += sign * self.spike_n;
        }
        for s in self.decimal_slips.iter().filter(|s| s.log == name) {
            let channel = match s.channel.as_str() {
                "extension" => &mut m.extension,
                "load" => &mut m.load,
                _ => &mut m.p_tank,
            };
            let first = s.line.saturating_sub(first_data_line);
            let end = (first + s.rows).min(channel.len());
            channel[first.min(end)..end]
                .iter_mut()
                .for_each(|v| *v *= 10.0);
        }
    }
}
