//! Channel names -> canonical quantities (FORMATS.md): case-insensitive, in the languages
//! real exports use, plus the user's `[columns]`. Exact names beat whole-word matches,
//! which beat containment; among whole-word matches the one with fewer other words wins
//! (`Total Time` over `Cycle Elapsed Time`, `Position` over `Digital Position`).

use super::{ColumnMap, Quantity, Sign};

/// The names each canonical quantity goes by, lowercase, words separated by one space.
const KNOWN: &[(Quantity, &[&str])] = &[
    (
        Quantity::Time,
        &[
            "time",
            "time measurement",
            "время",
            "czas",
            "godzina",
            "时间",
            "temps",
            "zeit",
            "prüfzeit",
        ],
    ),
    (
        Quantity::Displacement,
        &[
            "extension",
            "displacement",
            "position",
            "crosshead",
            "compressive extension",
            "удлинение",
            "przemieszczenie",
            "位移",
            "stroke",
            "déplacement",
            "weg",
            "traversenweg",
            "standardweg",
        ],
    ),
    (
        Quantity::Force,
        &[
            "load",
            "force",
            "primary load measurement",
            "compressive load",
            "нагрузка",
            "obciążenie",
            "载荷",
            "kraft",
            "standardkraft",
        ],
    ),
    (Quantity::Pressure, &["tank pressure", "pressure"]),
    (Quantity::Valve, &["valve", "valve command", "solenoid"]),
];

/// Words that say a column is derived from a quantity, not the quantity itself
/// (`Extension rate`, `Flexure strain (Extension)`, `压缩应变 (位移)`).
const DERIVED: &[&str] = &[
    "rate",
    "speed",
    "velocity",
    "strain",
    "stress",
    "energy",
    "modulus",
    "count",
    "应变",
    "应力",
    "odkształcenie",
    "деформация",
    "напряжение",
    "déformation",
    "dehnung",
    "spannung",
    "contrainte",
];

/// Words that do not make a name less of a match (`Total Time`, `Primary Load`).
const NEUTRAL: &[&str] = &["total", "primary", "measured", "actual", "standard", "test"];

/// Every known name, for the encoding sniffer.
pub(crate) fn known_names() -> impl Iterator<Item = &'static str> {
    KNOWN.iter().flat_map(|(_, names)| names.iter().copied())
}

/// How well a column name matches a quantity; larger is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct Score {
    level: u8,
    fewer_extra_words: i32,
}

/// The name without an inline unit (`Force (kN)`, `C_1_Temps[s]`) and without a
/// Walter+Bai channel prefix (`C_1_`), lowercase, as words joined by single spaces.
pub(crate) fn normalise(name: &str) -> String {
    let mut n = name.trim();
    if let Some(stripped) = strip_trailing_group(n) {
        n = stripped;
    }
    let lower = n.to_lowercase();
    let mut s = lower.as_str();
    let b = s.as_bytes();
    if b.len() > 4 && b[0].is_ascii_alphabetic() && b[1] == b'_' {
        let digits = b[2..].iter().take_while(|c| c.is_ascii_digit()).count();
        if digits > 0 && b.get(2 + digits) == Some(&b'_') {
            s = &s[3 + digits..];
        }
    }
    words(s).collect::<Vec<_>>().join(" ")
}

fn words(s: &str) -> impl Iterator<Item = &str> {
    s.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
}

/// `name` without a trailing `(...)` or `[...]` group, if it has one.
pub(crate) fn strip_trailing_group(name: &str) -> Option<&str> {
    let t = name.trim_end();
    let open = match t.chars().last()? {
        ')' => '(',
        ']' => '[',
        _ => return None,
    };
    let at = t.rfind(open)?;
    Some(t[..at].trim_end())
}

/// The trailing `(...)`/`[...]` group's content, if it has one.
pub(crate) fn trailing_group(name: &str) -> Option<&str> {
    let t = name.trim_end();
    let head = strip_trailing_group(t)?;
    let start = t[head.len()..].find(['(', '['])? + head.len() + 1;
    t.get(start..t.len() - 1)
}

/// The quantity a column name means and how well it matches, or None for an extra channel.
pub(crate) fn classify(name: &str, columns: &ColumnMap) -> Option<(Quantity, Score)> {
    let wanted = name.trim().to_lowercase();
    let bare = strip_trailing_group(name.trim())
        .unwrap_or(name.trim())
        .to_lowercase();
    for (q, user) in columns {
        let u = user.trim().to_lowercase();
        if !u.is_empty() && (u == wanted || u == bare) {
            return Some((
                *q,
                Score {
                    level: 9,
                    fewer_extra_words: 0,
                },
            ));
        }
    }
    let norm = normalise(name);
    if norm.is_empty() {
        return None;
    }
    let tokens: Vec<&str> = norm.split(' ').collect();
    if tokens.iter().any(|t| DERIVED.contains(t))
        || DERIVED.iter().any(|d| !d.is_ascii() && norm.contains(d))
    {
        return None;
    }
    let mut best: Option<(Quantity, Score)> = None;
    for (q, names) in KNOWN {
        for known in names.iter() {
            let score = if norm == *known {
                Some(Score {
                    level: 4,
                    fewer_extra_words: 0,
                })
            } else {
                let k: Vec<&str> = known.split(' ').collect();
                let found = tokens.windows(k.len()).any(|w| w == k.as_slice());
                if found {
                    let extra = tokens
                        .iter()
                        .filter(|t| !k.contains(t) && !NEUTRAL.contains(t))
                        .count();
                    Some(Score {
                        level: 3,
                        fewer_extra_words: -(extra as i32),
                    })
                } else if !known.is_ascii()
                    && known.chars().all(|c| c as u32 >= 0x3000)
                    && norm.contains(known)
                {
                    Some(Score {
                        level: 2,
                        fewer_extra_words: -((norm.chars().count() - known.chars().count()) as i32),
                    })
                } else {
                    None
                }
            };
            if let Some(s) = score {
                if best.is_none_or(|(_, b)| s > b) {
                    best = Some((*q, s));
                }
            }
        }
    }
    best
}

/// The sign convention a name implies: `Compressive load`/`Compressive extension` are
/// compression-positive, everything else tension-positive (Bluehill's default).
pub(crate) fn sign_of(name: &str) -> Sign {
    let norm = normalise(name);
    if words(&norm).any(|w| w == "compressive" || w == "compression") || norm.contains("压缩") {
        Sign::CompressionPositive
    } else {
        Sign::TensionPositive
    }
}

/// For each column, its quantity: the best-matching column of each canonical quantity
/// gets it (the first on a tie); every other column is [`Quantity::Other`].
pub(crate) fn assign(names: &[&str], columns: &ColumnMap) -> Vec<Quantity> {
    let scored: Vec<Option<(Quantity, Score)>> =
        names.iter().map(|n| classify(n, columns)).collect();
    let mut out = vec![Quantity::Other; names.len()];
    for q in [
        Quantity::Time,
        Quantity::Displacement,
        Quantity::Force,
        Quantity::Pressure,
        Quantity::Valve,
    ] {
        let mut best: Option<(usize, Score)> = None;
        for (i, s) in scored.iter().enumerate() {
            if let Some((sq, sc)) = s {
                if *sq == q && best.is_none_or(|(_, b)| *sc > b) {
                    best = Some((i, *sc));
                }
            }
        }
        if let Some((i, _)) = best {
            out[i] = q;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(names: &[&str]) -> Vec<Quantity> {
        assign(names, &ColumnMap::new())
    }

    #[test]
    fn exact_and_whole_word_beat_longer_names() {
        use Quantity::*;
        assert_eq!(
            q(&[
                "Total Time (s)",
                "Cycle Elapsed Time (s)",
                "Position (mm)",
                "Force (kN)",
                "Digital Position (mm)"
            ]),
            vec![Time, Other, Displacement, Force, Other]
        );
        assert_eq!(
            q(&[
                "S/No",
                "C_1_Temps[s]",
                "C_1_Force[kN]",
                "C_1_Déform1[mm]",
                "C_1_Déplacement[mm]"
            ]),
            vec![Other, Time, Force, Other, Displacement]
        );
        assert_eq!(
            q(&[
                "Time",
                "Extension",
                "Load",
                "Flexure stress",
                "Flexure strain (Extension)"
            ]),
            vec![Time, Displacement, Force, Other, Other]
        );
        assert_eq!(
            q(&["时间", "位移", "载荷", "压缩应变 (位移)"]),
            vec![Time, Displacement, Force, Other]
        );
        assert_eq!(
            q(&["TIME", "Tank Pressure", "Valve command"]),
            vec![Time, Pressure, Valve]
        );
        assert_eq!(q(&["Extension rate"]), vec![Other]);
    }

    #[test]
    fn user_columns_win() {
        let mut m = ColumnMap::new();
        m.insert(Quantity::Force, "Response (Trigger)".into());
        assert_eq!(
            assign(&["Excitation (Trigger)", "Response (Trigger)"], &m),
            vec![Quantity::Other, Quantity::Force]
        );
    }

    #[test]
    fn compressive_names_are_compression_positive() {
        assert_eq!(sign_of("Compressive load (N)"), Sign::CompressionPositive);
        assert_eq!(sign_of("Load"), Sign::TensionPositive);
        assert_eq!(trailing_group("Force (kN)"), Some("kN"));
        assert_eq!(trailing_group("C_1_Temps[s]"), Some("s"));
        assert_eq!(trailing_group("Time"), None);
    }
}
