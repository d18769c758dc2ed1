//! Property tests of the reader: whatever the bytes, it never panics, and it either reads
//! or says where it stopped (a line number), for arbitrary bytes and for valid fixture
//! files mutated by byte flips, truncation and inserted delimiters, quotes and newlines.

use crate::common::fixture;
use proptest::prelude::*;
use std::path::Path;
use sysid::log::{read_bytes, ReadOptions};

const FIXTURES: &[&str] = &[
    "yadbor_bluer__vero_clear.is_ccyclic_RawData__Specimen_RawData_6__first40.csv",
    "24Zack__Tensile_test_PE__first60.csv",
    "lukaszrychlowski_tensile__Specimen_RawData_1_pl-PL__first30.reconstructed_cp1250.csv",
    "raballito__Exemple_MS_Shimadzu_Tract_multispecimen_sidebyside__first8.csv",
    "WhiteRabbit2006__WaveMatrix_Test1.Stop__first6.csv",
    "raballito__Exemple_WB100kN_Tract_L100_D2__first8.csv",
    "lvm/ladisk_lvm_read__short.lvm",
];

fn fixtures() -> Vec<Vec<u8>> {
    FIXTURES
        .iter()
        .map(|f| std::fs::read(fixture(&format!("realworld/{f}"))).unwrap())
        .collect()
}

/// Read and check the outcome: a log whose shape is consistent, or an error that says where.
fn outcome(bytes: &[u8]) -> Result<(), TestCaseError> {
    match read_bytes(bytes, Path::new("mutated.csv"), &ReadOptions::default()) {
        Ok(log) => {
            prop_assert_eq!(log.row_lines.len(), log.rows);
            prop_assert!(log.rows > 0);
            for c in &log.channels {
                prop_assert_eq!(c.values.len(), log.rows);
            }
            let lines: Vec<usize> = log.row_lines.iter().collect();
            prop_assert!(lines.windows(2).all(|w| w[0] < w[1]));
        }
        Err(sysid::Error::Parse {
            line, ref message, ..
        }) => {
            prop_assert!(line >= 1, "no line in: {}", message);
        }
        Err(sysid::Error::File { ref message, .. }) => {
            prop_assert!(
                message.contains("line ") || message.contains("specimen"),
                "no line in: {}",
                message
            );
        }
        Err(e) => prop_assert!(false, "unexpected error kind: {}", e),
    }
    Ok(())
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, u8),
    Delete(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let inserted = prop_oneof![
        Just(b','),
        Just(b';'),
        Just(b'\t'),
        Just(b'"'),
        Just(b'\n'),
        Just(b'\r'),
        any::<u8>()
    ];
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), inserted).prop_map(|(i, b)| Mutation::Insert(i, b)),
        any::<usize>().prop_map(Mutation::Delete),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let n = bytes.len().max(1);
    match *m {
        Mutation::Flip(i, b) if !bytes.is_empty() => bytes[i % n] ^= b,
        Mutation::Truncate(i) => bytes.truncate(i % n),
        Mutation::Insert(i, b) => bytes.insert(i % (bytes.len() + 1), b),
        Mutation::Delete(i) if !bytes.is_empty() => {
            bytes.remove(i % n);
        }
        _ => {}
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        outcome(&bytes)?;
    }

    #[test]
    fn arbitrary_text_tables_never_panic(cells in proptest::collection::vec("[0-9a-z.,;\"\t\n -]{0,8}", 0..200)) {
        outcome(cells.concat().as_bytes())?;
    }

    #[test]
    fn mutated_fixtures_read_or_say_where(which in 0..FIXTURES.len(), muts in proptest::collection::vec(mutation(), 1..6)) {
        let mut bytes = fixtures()[which].clone();
        for m in &muts {
            apply(&mut bytes, m);
        }
        outcome(&bytes)?;
    }
}
