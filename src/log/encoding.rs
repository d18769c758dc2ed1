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
    if let Ok(s) = std::str::from_utf8(bytes) {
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
