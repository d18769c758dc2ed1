//! Any table the synth writer can produce reads back the same (within the written
//! resolution) through the log reader: random styles, random small tables.

use proptest::prelude::*;
use std::path::Path;
use sysid::log::{read_bytes, Quantity, ReadOptions, Sign};
use sysid::synth::{write_table, Column, Delimiter, TextEncoding, WriterStyle};

const QUANTA: [(Quantity, f64); 5] = [
    (Quantity::Time, 1e-4),
    (Quantity::Displacement, 1e-8),
    (Quantity::Force, 1e-4),
    (Quantity::Pressure, 0.1),
    (Quantity::Valve, 1.0),
];

fn style() -> impl Strategy<Value = WriterStyle> {
    let delim = prop_oneof![
        Just(Delimiter::Comma),
        Just(Delimiter::Semicolon),
        Just(Delimiter::Tab)
    ];
    let enc = prop_oneof![
        Just(TextEncoding::Utf8),
        Just(TextEncoding::Utf8Bom),
        Just(TextEncoding::Windows1252)
    ];
    let units = (
        prop::sample::select(vec!["s", "ms"]),
        prop::sample::select(vec!["mm", "m", "in"]),
        prop::sample::select(vec!["N", "kN", "lbf"]),
        prop::sample::select(vec!["kPa", "Pa", "MPa", "bar", "psi"]),
    );
    (
        delim,
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
        enc,
        units,
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(
                delimiter,
                comma,
                quoted,
                inline_units,
                encoding,
                (tu, lu, fu, pu),
                compressive,
                metadata,
                crlf,
            )| WriterStyle {
                delimiter,
                // a decimal comma goes with `;` or tab, as real exports do
                decimal_comma: comma && delimiter != Delimiter::Comma,
                quoted,
                inline_units,
                encoding,
                time_unit: tu.into(),
                length_unit: lu.into(),
                force_unit: fu.into(),
                pressure_unit: pu.into(),
                compressive,
                metadata,
                crlf,
            },
        )
}

/// A small table: time rising with a random step, then extension, load, pressure, maybe valve.
fn table() -> impl Strategy<Value = (Vec<f64>, Vec<Vec<f64>>, bool)> {
    (2usize..40, 1e-3f64..0.5, any::<bool>()).prop_flat_map(|(rows, dt, valve)| {
        let col = |lo: f64, hi: f64| prop::collection::vec(lo..hi, rows);
        (
            Just((0..rows).map(|i| i as f64 * dt).collect::<Vec<f64>>()),
            (
                col(-0.1, 0.1),
                col(-500.0, 500.0),
                col(0.0, 4e5),
                prop::collection::vec(0u8..2, rows),
            ),
            Just(valve),
        )
            .prop_map(|(t, (x, f, p, v), valve)| {
                (
                    t,
                    vec![x, f, p, v.into_iter().map(f64::from).collect()],
                    valve,
                )
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn written_tables_read_back(style in style(), (t, cols, with_valve) in table()) {
        let mut columns = vec![Column { quantity: Quantity::Time, values: &t, quantum: QUANTA[0].1 }];
        let n = if with_valve { 4 } else { 3 };
        for (i, c) in cols.iter().take(n).enumerate() {
            columns.push(Column { quantity: QUANTA[i + 1].0, values: c, quantum: QUANTA[i + 1].1 });
        }
        let meta = vec![
            ("General : Start Date".to_string(), "15/12/2026 9:00 AM".to_string()),
            ("General : Operator".to_string(), "Jürgen".to_string()),
        ];
        let bytes = write_table(&style, &meta, &columns);
        let log = read_bytes(&bytes, Path::new("roundtrip.csv"), &ReadOptions::default())
            .map_err(|e| TestCaseError::fail(format!("{e}\nstyle {style:?}\n{}", String::from_utf8_lossy(&bytes))))?;
        prop_assert_eq!(log.rows, t.len());
        if style.metadata {
            prop_assert!(log.metadata.iter().any(|m| m.value == "Jürgen"), "metadata {:?}", log.metadata);
        }
        for c in &columns {
            let ch = log.channel(c.quantity).ok_or_else(|| TestCaseError::fail(format!("no {:?} channel; style {style:?}", c.quantity)))?;
            let flip = ch.sign == Sign::CompressionPositive && matches!(c.quantity, Quantity::Force | Quantity::Displacement);
            prop_assert_eq!(flip, style.compressive && matches!(c.quantity, Quantity::Force | Quantity::Displacement));
            for (i, (want, got)) in c.values.iter().zip(&ch.values).enumerate() {
                let got = if flip { -got } else { *got };
                let tol = 0.5 * c.quantum * (1.0 + 1e-9) + 1e-12 * want.abs();
                prop_assert!((got - want).abs() <= tol, "{:?} row {i}: wrote {want}, read {got} (tol {tol}); style {style:?}", c.quantity);
            }
        }
    }
}

/// A small simulated data set, made once.
fn sim() -> &'static sysid::synth::SimData {
    static SIM: std::sync::OnceLock<sysid::synth::SimData> = std::sync::OnceLock::new();
    SIM.get_or_init(|| {
        let mut cfg = sysid::synth::SynthConfig::default();
        cfg.pump.runs.truncate(1);
        cfg.pump.target_kpa = 20.0;
        cfg.actuator.p_t0_kpa.truncate(1);
        cfg.transient.p_t0_kpa.truncate(1);
        cfg.transient.duration_s = 0.1;
        sysid::synth::simulate(&cfg).unwrap()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn simulated_logs_read_back_in_any_style(style in style(), which in 0usize..3) {
        let log = &sim().logs[which];
        let bytes = sysid::synth::log_bytes(&style, log);
        let read = read_bytes(&bytes, Path::new(&log.path), &ReadOptions::default())
            .map_err(|e| TestCaseError::fail(format!("{e}\nstyle {style:?}")))?;
        prop_assert_eq!(read.rows, log.t.len());
        let m = &log.measured;
        // written resolutions: time exact on the grid, 1e-8 m, 1e-4 N, 0.1 Pa
        for (q, want, tol) in [
            (Quantity::Time, &log.t, 1e-9),
            (Quantity::Displacement, &m.extension, 5e-9),
            (Quantity::Force, &m.load, 5e-5),
            (Quantity::Pressure, &m.p_tank, 0.05),
            (Quantity::Valve, &m.valve, 0.0),
        ] {
            if want.is_empty() {
                prop_assert!(read.channel(q).is_none());
                continue;
            }
            let ch = read.channel(q).ok_or_else(|| TestCaseError::fail(format!("no {q:?}")))?;
            let s = if ch.sign == Sign::CompressionPositive { -1.0 } else { 1.0 };
            for (w, g) in want.iter().zip(&ch.values) {
                prop_assert!((s * g - w).abs() <= tol * (1.0 + 1e-9) + 1e-12 * w.abs(), "{q:?}: wrote {w}, read {}", s * g);
            }
        }
    }
}
