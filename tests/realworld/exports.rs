//! Real exports (`tests/data/realworld/`, provenance in its PROVENANCE.md).

use super::{bytes, check, close, read};
use crate::common::fixture;
use sysid::log::{read_log, ColumnMap, FlagKind, Quantity, ReadOptions};

#[test]
fn bluehill_group_metadata_and_extra_channels() {
    let log = read("yadbor_bluer__vero_clear.is_ccyclic_RawData__Specimen_RawData_6__first40.csv");
    check(
        &log,
        34,
        ["Time", "Extension", "Load"],
        [0.0, -2.04726, -4.319],
    );
    assert_eq!(log.metadata.len(), 2);
    assert_eq!(log.metadata[0].key, "Text Inputs : Specimen label");
    assert_eq!(log.metadata[0].value, "22L.3");
    let extra: Vec<_> = log
        .channels
        .iter()
        .filter(|c| c.quantity == Quantity::Other)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(extra, ["Segment ID", "Total Cycle Count"]);
    assert_eq!(log.channel(Quantity::Time).unwrap().unit, "sec");
    assert_eq!(log.first_data_line, 6);
}

#[test]
fn quoted_values_and_metadata_units() {
    let log = read("DVLevine_CarbonFiberData__Specimen_RawData_1__first30.csv");
    check(
        &log,
        21,
        ["Time", "Extension", "Load"],
        [0.0, 0.20005, 10.03282],
    );
    assert_eq!(log.metadata[2].unit, "mm");
    assert_eq!(log.metadata[2].value, "125.00000");
}

#[test]
fn plain_metadata_and_repeated_time() {
    let log = read("AS627_Uniaxial-Tensile-Test__Specimen_RawData_1__first40.csv");
    check(&log, 12, ["Time", "Extension", "Load"], [0.0, 0.0, -43.43]);
    assert_eq!(log.metadata.len(), 24);
    assert!(
        log.flags.iter().all(|f| f.kind == FlagKind::TimeRepeat),
        "{:?}",
        log.flags
    );
}

#[test]
fn one_metadata_line() {
    let log = read("cduartec_biomech_IFEA_lecture__Specimen_RawData_1__first14.csv");
    check(
        &log,
        10,
        ["Time", "Extension", "Load"],
        [0.0, 0.0, -0.00004],
    );
    assert_eq!(log.metadata.len(), 1);
}

#[test]
fn no_metadata_block() {
    let log = read("jpeloquin_postmech__Bluehill_Universal_data_no_header__first20.csv");
    check(
        &log,
        18,
        ["Time", "Extension", "Load"],
        [0.0, 3.8871, -0.0004],
    );
    assert!(log.metadata.is_empty());
    assert!(log.flags.is_empty(), "{:?}", log.flags);
}

#[test]
fn bluehill_universal_inline_units_other_order() {
    let log = read("gmclapp_Work_library__Specimen_RawData_1_BU_inline_units_compression_negative__first20.csv");
    check(
        &log,
        19,
        [
            "Time measurement (s)",
            "Extension (mm)",
            "Primary load measurement (N)",
        ],
        [0.0, 0.0, 0.09471],
    );
    assert_eq!(log.channel(Quantity::Force).unwrap().column, 1);
    assert_eq!(log.channel(Quantity::Force).unwrap().unit, "N");
}

#[test]
fn wavematrix_two_times_two_positions_kn() {
    let log = read("WhiteRabbit2006__WaveMatrix_Test1.Stop__first6.csv");
    check(
        &log,
        5,
        ["Total Time (s)", "Position (mm)", "Force (kN)"],
        [4.001, -15.5616898020494, -14.376105120713],
    );
    assert_eq!(log.channel(Quantity::Time).unwrap().column, 0);
    assert_eq!(log.channel(Quantity::Displacement).unwrap().column, 7);
    for other in [
        "Cycle Elapsed Time (s)",
        "Digital Position (mm)",
        "Torque (N·m)",
    ] {
        assert!(
            log.channels
                .iter()
                .any(|c| c.name == other && c.quantity == Quantity::Other),
            "{other}"
        );
    }
}

#[test]
fn russian_semicolon_decimal_comma() {
    let log = read("Ya4alex_instron-tensile__Specimen_RawData_1.csv");
    check(
        &log,
        27,
        ["Время", "Удлинение", "Нагрузка"],
        [0.0, 0.0, 0.03241],
    );
    assert_eq!((log.format.delimiter, log.format.decimal), (';', ','));
    assert_eq!(log.metadata.len(), 14);
}

#[test]
fn polish_cp1250_with_a_time_gap() {
    let log = read(
        "lukaszrychlowski_tensile__Specimen_RawData_1_pl-PL__first30.reconstructed_cp1250.csv",
    );
    check(
        &log,
        19,
        ["Godzina", "Przemieszczenie", "Obciążenie"],
        [0.0, 0.0, 0.27211],
    );
    assert_eq!(log.format.encoding, "windows-1250");
    let t = &log.channel(Quantity::Time).unwrap().values;
    let i = t
        .iter()
        .position(|v| close(*v, 34.482))
        .expect("the row at 34.482 s");
    assert!(close(t[i - 1], 8.059));
    assert!(
        log.flags
            .iter()
            .any(|f| f.kind == FlagKind::TimeGap && Some(f.line) == log.row_lines.get(i)),
        "{:?}",
        log.flags
    );
    assert!(log.metadata[1].key.starts_with("Właściwości próbki"));
}

#[test]
fn chinese_names() {
    let log = read("StephenQiu628_Cyclic-compression__Specimen_RawData_1_zh-CN__first30.csv");
    check(&log, 21, ["时间", "位移", "载荷"], [0.0, 0.0, -0.00562]);
    assert!(log
        .channels
        .iter()
        .any(|c| c.name == "压缩应变 (位移)" && c.quantity == Quantity::Other));
}

#[test]
fn shimadzu_specimen_row_bare_units() {
    let log = read("raballito__Exemple_Shimadzu_Tract_L100_D2__first40.csv");
    check(
        &log,
        37,
        ["Temps", "Stroke", "Force"],
        [0.0, 0.0000125, -0.06357829],
    );
    assert!(log
        .metadata
        .iter()
        .any(|m| m.key == "Specimen" && m.value == "C35"));
}

#[test]
fn walter_bai_prefixed_bracket_units() {
    let log = read("raballito__Exemple_WB100kN_Tract_L100_D2__first8.csv");
    check(
        &log,
        7,
        ["C_1_Temps[s]", "C_1_Déplacement[mm]", "C_1_Force[kN]"],
        [0.0100761599996986, 0.126647487282753, 42.2203280031681],
    );
    let deform = log
        .channels
        .iter()
        .find(|c| c.name == "C_1_Déform1[mm]")
        .unwrap();
    assert_eq!(deform.quantity, Quantity::Other);
}

#[test]
fn corrupted_decimal_point_is_flagged_not_repaired() {
    let log = read("24Zack__Tensile_test_PE__first60.csv");
    check(
        &log,
        60,
        ["Time", "Displacement", "Force"],
        [0.0, 0.1366, 5.0],
    );
    let first = log
        .flags
        .iter()
        .find(|f| f.kind == FlagKind::DecimalJump)
        .expect("a decimal-jump flag");
    assert_eq!(first.line, 57);
    assert_eq!(first.channel.as_deref(), Some("Displacement"));
    let d = &log.channel(Quantity::Displacement).unwrap().values;
    let i = log.row_lines.iter().position(|l| l == 57).unwrap();
    assert!(close(d[i], 10.114e-3), "kept as written: {}", d[i]);
    assert!(
        log.flags
            .iter()
            .all(|f| f.channel.as_deref() == Some("Displacement")),
        "{:?}",
        log.flags
    );
}

#[test]
fn side_by_side_specimens_refused_or_picked() {
    let path = fixture(
        "realworld/raballito__Exemple_MS_Shimadzu_Tract_multispecimen_sidebyside__first8.csv",
    );
    let e = read_log(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    for want in ["CuivreC1", "CuivreC1+N", "AcierC70", "--specimen"] {
        assert!(e.contains(want), "{e}");
    }
    let first = [
        [0.0, 0.000075, 143.954],
        [0.0, 0.0000625, 237.023],
        [0.0, 0.00005, 81.86976],
    ];
    for (k, f) in first.iter().enumerate() {
        let opts = ReadOptions {
            specimen: Some(k + 1),
            ..Default::default()
        };
        let log = read_log(&path, &opts).unwrap();
        check(&log, 5, ["Temps", "Stroke", "Force"], *f);
        assert_eq!(log.channels.len(), 4);
        assert_eq!(log.channel(Quantity::Time).unwrap().column, 4 * k);
    }
    assert!(read_log(
        &path,
        &ReadOptions {
            specimen: Some(4),
            ..Default::default()
        }
    )
    .is_err());
}

#[test]
fn results_table_is_refused() {
    let path = fixture("realworld/Ya4alex_instron-tensile__23-17-46-11_1.is_tens_Results.csv");
    let e = read_log(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("results table") && e.contains("raw data"), "{e}");
    // the content says so, not the name
    let copy = tempfile::Builder::new().suffix(".csv").tempfile().unwrap();
    std::fs::copy(&path, copy.path()).unwrap();
    let e = read_log(copy.path(), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("results table"), "{e}");
}

#[test]
fn labview_lvm_with_user_columns() {
    let path = fixture("realworld/lvm/ladisk_lvm_read__short.lvm");
    let mut columns = ColumnMap::new();
    columns.insert(Quantity::Force, "Excitation (Trigger)".into());
    let log = read_log(
        &path,
        &ReadOptions {
            columns,
            specimen: None,
        },
    )
    .unwrap();
    assert_eq!(log.rows, 10);
    assert_eq!(log.format.decimal, ',');
    let f = log.channel(Quantity::Force).unwrap();
    assert_eq!(f.unit, "Newtons");
    assert!(close(f.values[0], 0.914018));
    // no X values in the file: time is the header's X0 + i Delta_X
    let t = log.channel(Quantity::Time).unwrap();
    assert!(close(t.values[9], 9.0 * 3.90625e-5), "{:?}", t.values);
    for name in [
        "multi_time_column",
        "no_decimal_separator",
        "with_empty_fields",
    ] {
        let p = fixture(&format!("realworld/lvm/ladisk_lvm_read__{name}.lvm"));
        let log = read_log(&p, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(log.rows >= 3, "{name}");
        assert_eq!(
            log.channel(Quantity::Time).unwrap().name,
            "X_Value",
            "{name}"
        );
    }
}

#[test]
fn russian_export_in_cp1251_and_utf16_reads_the_same() {
    let utf8 = std::fs::read(fixture(
        "realworld/Ya4alex_instron-tensile__Specimen_RawData_1.csv",
    ))
    .unwrap();
    let text = String::from_utf8(utf8).unwrap();
    let (cp1251, _, lossy) = encoding_rs::WINDOWS_1251.encode(&text);
    assert!(!lossy);
    let mut utf16 = vec![0xFF, 0xFE];
    utf16.extend(text.encode_utf16().flat_map(|u| u.to_le_bytes()));
    for (b, enc) in [(cp1251.into_owned(), "windows-1251"), (utf16, "UTF-16LE")] {
        let log = bytes(&b).unwrap();
        assert_eq!(log.format.encoding, enc);
        check(
            &log,
            27,
            ["Время", "Удлинение", "Нагрузка"],
            [0.0, 0.0, 0.03241],
        );
        assert_eq!(log.metadata[0].key, "Дата начала");
    }
}
