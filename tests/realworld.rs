//! The reader against real exports (`tests/data/realworld/`, provenance in its PROVENANCE.md)
//! and against each variation FORMATS.md lists, as small inline files.

use crate::common::{fixture, sysid};
use std::path::Path;
use sysid::log::{read_bytes, read_log, ColumnMap, FlagKind, Log, Quantity, ReadOptions, Sign};

fn read(name: &str) -> Log {
    read_log(
        &fixture(&format!("realworld/{name}")),
        &ReadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn bytes(b: &[u8]) -> sysid::Result<Log> {
    read_bytes(b, Path::new("inline.csv"), &ReadOptions::default())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + b.abs())
}

/// rows; time, displacement and force names; first row in s, mm, N with the file's sign.
fn check(log: &Log, rows: usize, names: [&str; 3], first: [f64; 3]) {
    assert_eq!(log.rows, rows, "{}", log.path.display());
    assert_eq!(log.row_lines.len(), rows);
    let per = [1.0, 1e-3, 1.0];
    for (k, q) in [Quantity::Time, Quantity::Displacement, Quantity::Force]
        .into_iter()
        .enumerate()
    {
        let c = log
            .channel(q)
            .unwrap_or_else(|| panic!("{}: no {q:?}", log.path.display()));
        assert_eq!(c.name, names[k], "{}", log.path.display());
        assert_eq!(c.values.len(), rows);
        assert!(
            close(c.values[0] / per[k], first[k]),
            "{} {q:?}: {} vs {}",
            log.path.display(),
            c.values[0] / per[k],
            first[k]
        );
        assert_eq!(c.sign, Sign::TensionPositive);
    }
}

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
            .any(|f| f.kind == FlagKind::TimeGap && f.line == log.row_lines[i]),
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
    let i = log.row_lines.iter().position(|&l| l == 57).unwrap();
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

// ---- FORMATS.md variations, as small inline files ----

fn first3(log: &Log) -> [f64; 3] {
    [Quantity::Time, Quantity::Displacement, Quantity::Force]
        .map(|q| log.channel(q).unwrap().values[0])
}

#[test]
fn delimiters_and_decimal_marks() {
    for text in [
        "Time,Extension,Load\n(s),(mm),(N)\n0.5,1.25,-3\n1.5,1.5,-4\n",
        "Time;Extension;Load\n(s);(mm);(N)\n0,5;1,25;-3\n1,5;1,5;-4\n",
        "Time\tExtension\tLoad\n(s)\t(mm)\t(N)\n0.5\t1.25\t-3\n1.5\t1.5\t-4\n",
        "Time;Extension;Load\n(s);(mm);(N)\n5E-1;1.25e0;-3.0E+00\n1.5;1.5;-4\n",
        "\"Time\",\"Extension\",\"Load\"\n\"(s)\",\"(mm)\",\"(N)\"\n\"0.5\",\"1.25\",\"-3\"\n\"1.5\",\"1.5\",\"-4\"\n",
        "Time,Extension,Load,\n(s),(mm),(N),\n0.5,1.25,-3,\n1.5,1.5,-4,\n",
        "\"Time\",\"Extension\",\"Load\"\n\"(s)\",\"(mm)\",\"(N)\"\n\"0,5\",\"1,25\",\"-3\"\n\"1,5\",\"1,5\",\"-4\"\n",
        "Time (s),Extension (mm),Load (N)\r\n0.5,1.25,-3\r\n1.5,1.5,-4\r\n",
        "Time [s];Extension [mm];Load [N]\n0,5;1,25;-3\n1,5;1,5;-4\n",
    ] {
        let log = bytes(text.as_bytes()).unwrap_or_else(|e| panic!("{text}: {e}"));
        let f = first3(&log);
        assert!(close(f[0], 0.5) && close(f[1], 1.25e-3) && close(f[2], -3.0), "{text}: {f:?}");
        assert_eq!(log.rows, 2);
    }
}

#[test]
fn empty_unit_cells_and_bom() {
    let log = bytes(b"\xEF\xBB\xBFTime,Extension,Load,Valve\n(s),(mm),(N),\n0,1,2,1\n").unwrap();
    assert_eq!(log.format.encoding, "UTF-8 (BOM)");
    assert_eq!(log.channel(Quantity::Time).unwrap().name, "Time");
    assert_eq!(log.channel(Quantity::Valve).unwrap().values, vec![1.0]);
}

#[test]
fn windows_code_pages() {
    for (text, enc, force) in [
        (
            "Czas;Przemieszczenie;Obciążenie\n(s);(mm);(N)\n0;1;2\n",
            encoding_rs::WINDOWS_1250,
            "Obciążenie",
        ),
        (
            "Время;Удлинение;Нагрузка\n(s);(mm);(N)\n0;1;2\n",
            encoding_rs::WINDOWS_1251,
            "Нагрузка",
        ),
        (
            "Prüfzeit;Déplacement;Kraft\n(s);(mm);(N)\n0;1;2\n",
            encoding_rs::WINDOWS_1252,
            "Kraft",
        ),
    ] {
        let (b, _, _) = enc.encode(text);
        let log = bytes(&b).unwrap();
        assert_eq!(log.format.encoding, enc.name());
        assert_eq!(log.channel(Quantity::Force).unwrap().name, force);
        assert_eq!(
            log.channels
                .iter()
                .filter(|c| c.quantity != Quantity::Other)
                .count(),
            3,
            "{text}"
        );
    }
}

#[test]
fn every_unit_converts_to_si() {
    let cases = [
        ("Time", "s", 1.0),
        ("Time", "sec", 1.0),
        ("Time", "ms", 1e-3),
        ("Extension", "mm", 1e-3),
        ("Extension", "m", 1.0),
        ("Extension", "in", 0.0254),
        ("Load", "N", 1.0),
        ("Load", "kN", 1e3),
        ("Load", "lbf", 4.448_221_615_260_5),
        ("Tank pressure", "kPa", 1e3),
        ("Tank pressure", "Pa", 1.0),
        ("Tank pressure", "MPa", 1e6),
        ("Tank pressure", "bar", 1e5),
        ("Tank pressure", "psi", 6_894.757_293_168),
    ];
    for (name, unit, si) in cases {
        let log = bytes(format!("Step,{name}\n,({unit})\n1,2\n").as_bytes()).unwrap();
        let c = log.channels.iter().find(|c| c.name == name).unwrap();
        assert!(
            close(c.values[0], 2.0 * si),
            "{name} {unit}: {}",
            c.values[0]
        );
        assert_eq!(c.unit, unit);
    }
}

#[test]
fn compressive_names_are_compression_positive() {
    let log = bytes(b"Time,Compressive extension,Compressive load\n(s),(mm),(N)\n0,1,2\n").unwrap();
    for q in [Quantity::Displacement, Quantity::Force] {
        assert_eq!(log.channel(q).unwrap().sign, Sign::CompressionPositive);
    }
    assert!(
        close(log.channel(Quantity::Force).unwrap().values[0], 2.0),
        "file's own sign kept"
    );
}

fn parse_error(text: &[u8]) -> (usize, usize, String) {
    match bytes(text) {
        Err(sysid::Error::Parse {
            line,
            column,
            message,
            ..
        }) => (line, column, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn unknown_unit_names_column_and_unit() {
    let (line, column, msg) = parse_error(b"Time,Extension,Load\n(s),(furlong),(N)\n0,1,2\n");
    assert_eq!((line, column), (2, 2));
    assert!(
        msg.contains("furlong") && msg.contains("Extension"),
        "{msg}"
    );
}

#[test]
fn non_numeric_cell_names_line_and_column() {
    let (line, column, msg) =
        parse_error(b"Time,Extension,Load\n(s),(mm),(N)\n0,1,2\n0.1,abc,2\n0.2,1,2\n");
    assert_eq!((line, column), (4, 2));
    assert!(msg.contains("abc") && msg.contains("number"), "{msg}");
    // an extra channel's text is not an error
    let log = bytes(b"Time,Load,Note\n0,1,ok\n1,2,\n").unwrap();
    assert!(log.channels[2].values.iter().all(|v| v.is_nan()));
}

#[test]
fn wrong_field_count_is_an_error_and_rows_after_it_are_not_dropped() {
    let (line, _, msg) = parse_error(b"Time,Extension,Load\n(s),(mm),(N)\n0,1,2\n0.1,1\n0.2,1,2\n");
    assert_eq!(line, 4);
    assert!(msg.contains("expected 3 fields"), "{msg}");
}

#[test]
fn time_going_backwards_is_an_error() {
    let (line, column, msg) = parse_error(b"Time,Load\n0,1\n1,1\n2,1\n0.5,1\n");
    assert_eq!((line, column), (5, 1));
    assert!(msg.contains("backwards"), "{msg}");
}

#[test]
fn empty_file_and_no_data_rows() {
    for text in [
        &b""[..],
        b"\n\n  \n",
        b"Time,Extension,Load\n(s),(mm),(N)\n",
        b"Time,Extension,Load\n",
    ] {
        let (line, _, msg) = parse_error(text);
        assert!(line >= 1, "{msg}");
        assert!(
            msg.contains("no data rows") || msg.contains("empty"),
            "{msg}"
        );
    }
}

#[test]
fn inspect_json_names_channels_and_flags() {
    let out = sysid()
        .args(["inspect", "--json"])
        .arg(fixture("realworld/24Zack__Tensile_test_PE__first60.csv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f = &v["files"][0];
    assert_eq!(f["rows"], 60);
    assert_eq!(f["delimiter"], ";");
    assert_eq!(f["decimal"], ",");
    assert_eq!(f["channels"][2]["quantity"], "force");
    assert_eq!(f["channels"][2]["first"], 5.0);
    assert_eq!(f["flags"][0]["kind"], "decimal-jump");
    assert_eq!(f["flags"][0]["line"], 57);
}

#[test]
fn inspect_folder_goes_on_past_bad_files_and_exits_2() {
    let out = sysid()
        .args(["inspect", "--json"])
        .arg(fixture("realworld"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let files = v["files"].as_array().unwrap();
    assert_eq!(files.len(), 15);
    let failed: Vec<_> = files
        .iter()
        .filter(|f| f.get("error").is_some_and(|e| !e.is_null()))
        .collect();
    assert_eq!(
        failed.len(),
        2,
        "the results table and the side-by-side export"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("results table") && stderr.contains("--specimen"),
        "{stderr}"
    );
}

#[test]
fn inspect_dataset_reads_every_kind_with_the_rigs_columns() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("instron/pump")).unwrap();
    std::fs::create_dir_all(root.join("transient")).unwrap();
    std::fs::write(
        root.join("rig.toml"),
        "[columns]\nforce = \"Response (Trigger)\"\n",
    )
    .unwrap();
    std::fs::write(
        root.join("instron/pump/a.csv"),
        "Time,Extension,Load,Tank pressure\n(s),(mm),(N),(kPa)\n0,1,2,3\n0.1,1,2,3\n",
    )
    .unwrap();
    std::fs::write(
        root.join("transient/b.csv"),
        "Time,Response (Trigger),Valve\n(s),(N),\n0,1,0\n0.001,2,1\n",
    )
    .unwrap();
    let out = sysid()
        .args(["inspect", "--json"])
        .arg(root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let files = v["files"].as_array().unwrap();
    assert_eq!(files.len(), 2);
    assert_eq!(files[0]["kind"], "pump");
    assert_eq!(files[0]["channels"][3]["quantity"], "pressure");
    assert_eq!(files[0]["channels"][3]["first"], 3.0);
    assert_eq!(files[1]["kind"], "transient");
    assert_eq!(files[1]["channels"][1]["quantity"], "force");
    std::fs::write(root.join("rig.toml"), "bogus = 1\n").unwrap();
    let out = sysid().args(["inspect"]).arg(root).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "a broken rig.toml is bad input");
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus"));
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
