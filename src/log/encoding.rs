//! Text encoding: UTF-8 with or without a byte-order mark, UTF-16 with one, and the
//! Windows code pages 1250 (Central European), 1251 (Cyrillic) and 1252 (Western) that
//! localised Bluehill installations write. Among the code pages the one whose text reads
//! most plausibly wins: known channel names found, words in one script, few stray symbols.

use std::borrow::Cow;

/// Decoded text and the name of the encoding it came in.
pub(crate) struct Decoded<'a> {
    /// the text, borrowed when the bytes were UTF-8 already
    pub text: Cow<'a, str>,
    /// "UTF-8", "UTF-8 (BOM)", "UTF-16LE", "windows-1251", ...
    pub encoding: String,
}

/// How many bytes of a non-UTF-8 file are scored to choose its code page.
const SNIFF_BYTES: usize = 64 * 1024;

/// Decode a file's bytes. Never fails: undecodable bytes become U+FFFD.
pub(crate) fn decode(bytes: &[u8]) -> Decoded<'_> {
    if let Some(rest) = bytes.strip_prefix(b"\xEF\xBB\xBF") {
        let text = String::from_utf8_lossy(rest);
        return Decoded {
            text,
            encoding: "UTF-8 (BOM)".into(),
        };
    }
    if let Some((enc, bom_len)) = encoding_rs::Encoding::for_bom(bytes) {
        let (text, _) = enc.decode_without_bom_handling(bytes.get(bom_len..).unwrap_or(&[]));
        return Decoded {
            text: Cow::Owned(text.into_owned()),
            encoding: enc.name().to_string(),
        };
    }
    if let Some(s) = utf8(bytes) {
        return Decoded {
            text: Cow::Borrowed(s),
            encoding: "UTF-8".into(),
        };
    }
    let head = &bytes[..bytes.len().min(SNIFF_BYTES)];
    // on a tie the Western page wins: its accented letters sit where 1250's do
    let candidates = [
        encoding_rs::WINDOWS_1252,
        encoding_rs::WINDOWS_1250,
        encoding_rs::WINDOWS_1251,
    ];
    let mut best = (encoding_rs::WINDOWS_1252, i64::MIN);
    for enc in candidates {
        let (text, _) = enc.decode_without_bom_handling(head);
        let score = plausibility(&text);
        if score > best.1 {
            best = (enc, score);
        }
    }
    let (text, _) = best.0.decode_without_bom_handling(bytes);
    Decoded {
        text: Cow::Owned(text.into_owned()),
        encoding: best.0.name().to_string(),
    }
}

/// Texts at least this long are checked for UTF-8 a half per thread.
const PARALLEL_MIN_BYTES: usize = 4 << 20;

/// `bytes` as text when they are UTF-8 (as [`std::str::from_utf8`]). A long text is
/// checked in two halves at once, cut before a byte that starts a character (not
/// `0b10xx_xxxx`): the whole is UTF-8 exactly when both halves are, since such a cut
/// falls between characters of a valid text and two valid texts joined are one.
fn utf8(bytes: &[u8]) -> Option<&str> {
    let whole = || std::str::from_utf8(bytes).ok();
    if bytes.len() < PARALLEL_MIN_BYTES {
        return whole();
    }
    let half = bytes.len() / 2;
    // a character is at most 4 bytes: a start within 4 bytes, or the text is not UTF-8
    // there (the whole check then says where)
    let Some(cut) = (half..half + 4).find(|&i| bytes[i] & 0xC0 != 0x80) else {
        return whole();
    };
    let (a, b) = bytes.split_at(cut);
    let both = std::thread::scope(|scope| {
        let second = scope.spawn(|| std::str::from_utf8(b).is_ok());
        let first = std::str::from_utf8(a).is_ok();
        first && second.join().expect("a UTF-8 check thread panicked")
    });
    // SAFETY: both halves are UTF-8 and the cut is between characters (doc comment), so
    // the whole is UTF-8
    both.then(|| unsafe { std::str::from_utf8_unchecked(bytes) })
}

fn is_cyrillic(c: char) -> bool {
    ('\u{0400}'..='\u{04FF}').contains(&c)
}

/// A score for how much `text` reads like real words: known channel names count most;
/// a word mixing Latin and Cyrillic letters, a Latin word made mostly of accented letters,
/// and symbols between letters count against.
fn plausibility(text: &str) -> i64 {
    let lower = text.to_lowercase();
    let mut score = 0i64;
    for name in super::names::known_names() {
        if !name.is_ascii() && lower.contains(name) {
            score += 20;
        }
    }
    for word in
        lower.split(|c: char| c.is_whitespace() || c.is_ascii_punctuation() || c.is_ascii_digit())
    {
        let (mut latin_accent, mut ascii, mut cyr, mut symbols) = (0, 0, 0, 0);
        for c in word.chars() {
            if c.is_ascii_alphabetic() {
                ascii += 1;
            } else if is_cyrillic(c) {
                cyr += 1;
            } else if c.is_alphabetic() {
                latin_accent += 1;
            } else if !c.is_ascii() {
                symbols += 1;
            }
        }
        score -= 3 * symbols;
        if cyr > 0 && ascii + latin_accent > 0 {
            score -= 5;
        }
        if latin_accent > 0 && latin_accent * 2 > ascii {
            score -= 2;
        }
    }
    score
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A long text checked in halves says what one check of the whole says: a character
    /// of 1 to 4 bytes at every offset around the middle, valid and broken (a missing
    /// byte, a stray continuation byte, a bad byte far from the middle).
    #[test]
    fn long_texts_are_utf8_exactly_when_the_whole_check_says_so() {
        let half = PARALLEL_MIN_BYTES / 2;
        for ch in ["a", "é", "€", "𝄞"] {
            for shift in 0..6 {
                let mut v = vec![b'x'; PARALLEL_MIN_BYTES + 16];
                let at = half - shift;
                v[at..at + ch.len()].copy_from_slice(ch.as_bytes());
                let mut cases: Vec<Vec<u8>> = vec![v.clone()];
                if ch.len() > 1 {
                    let mut cut = v.clone();
                    cut[at + ch.len() - 1] = b'x';
                    cases.push(cut);
                }
                let mut stray = v.clone();
                stray[half + 1] = 0x80;
                cases.push(stray);
                let mut far = v.clone();
                far[v.len() - 3] = 0xFF;
                cases.push(far);
                for b in &cases {
                    assert_eq!(utf8(b), std::str::from_utf8(b).ok(), "{ch} at -{shift}");
                }
            }
        }
    }

    #[test]
    fn utf8_with_and_without_bom() {
        assert_eq!(decode("Время;x".as_bytes()).encoding, "UTF-8");
        let d = decode(b"\xEF\xBB\xBFTime,Load");
        assert_eq!(d.encoding, "UTF-8 (BOM)");
        assert_eq!(d.text, "Time,Load");
    }

    #[test]
    fn code_pages_chosen_by_their_words() {
        for (text, enc) in [
            (
                "Czas;Przemieszczenie;Obciążenie\n(s);(mm);(N)\n",
                encoding_rs::WINDOWS_1250,
            ),
            (
                "Время;Удлинение;Нагрузка\n(s);(mm);(N)\n",
                encoding_rs::WINDOWS_1251,
            ),
            (
                "Temps;Déplacement;Force\n(s);(mm);(N)\n",
                encoding_rs::WINDOWS_1252,
            ),
        ] {
            let (bytes, _, _) = enc.encode(text);
            let d = decode(&bytes);
            assert_eq!(d.encoding, enc.name(), "{text}");
            assert_eq!(d.text, text);
        }
    }
}
