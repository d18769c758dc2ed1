//! FORMATS.md variations, as small inline files.

use super::{bytes, close, first3, parse_error};
use sysid::log::{Quantity, Sign};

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
