//! Text that workers send and the coordinator stores and serves: identifiers (`worker_id`,
//! `host`, `version`) are refused if they hold characters that can disguise what a terminal, a
//! log or the dashboard shows; free text (a failure's `error` and `log_tail`) keeps its lines and
//! tabs, with every other such character escaped before it is stored.

/// Characters that make text misleading when shown: C0 and C1 controls and DEL
/// ([`char::is_control`]), and the invisible format characters — bidirectional embeddings,
/// overrides and isolates (U+202A–U+202E, U+2066–U+2069, U+200E, U+200F, U+061C), zero-width
/// characters (U+200B–U+200D, U+2060, U+FEFF) and the line and paragraph separators.
pub fn is_disguising(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200B}'..='\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
        || matches!(c, '\u{061C}' | '\u{2028}' | '\u{2029}' | '\u{2060}' | '\u{FEFF}')
}

/// Why `value` is not an identifier of at most `max_chars` characters, if it is not: empty, too
/// long, or holding a character of [`is_disguising`] (named with its position).
pub fn identifier_problem(value: &str, max_chars: usize) -> Option<String> {
    if value.is_empty() {
        return Some("empty".into());
    }
    let length = value.chars().count();
    if length > max_chars {
        return Some(format!("{length} characters, at most {max_chars}"));
    }
    value
        .chars()
        .enumerate()
        .find(|(_, c)| is_disguising(*c))
        .map(|(i, c)| format!("character {} is U+{:04X}, a control or invisible character", i + 1, c as u32))
}

/// `text` with every character of [`is_disguising`] except newline and tab written as `\u{…}`,
/// so stored texts show what was sent without acting on a terminal or a page.
pub fn escape_disguising(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        if is_disguising(c) && c != '\n' && c != '\t' {
            escaped.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            escaped.push(c);
        }
    }
    escaped
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_with_controls_or_invisible_characters_are_refused() {
        assert_eq!(identifier_problem("node-07.cluster", 200), None);
        assert_eq!(identifier_problem("Zürich-λ", 200), None, "letters of any script are fine");
        assert_eq!(identifier_problem("", 200).as_deref(), Some("empty"));
        assert_eq!(identifier_problem("abc", 2).as_deref(), Some("3 characters, at most 2"));
        for (value, position, code) in [
            ("a\0b", 2, "0000"),
            ("w\n", 2, "000A"),
            ("\u{1b}[31mred", 1, "001B"),
            ("evil\u{202E}txt.exe", 5, "202E"),
            ("zero\u{200B}width", 5, "200B"),
            ("del\u{7f}", 4, "007F"),
            ("c1\u{9b}", 3, "009B"),
        ] {
            let problem = identifier_problem(value, 200).unwrap();
            assert_eq!(problem, format!("character {position} is U+{code}, a control or invisible character"));
        }
    }

    #[test]
    fn free_text_keeps_lines_and_tabs_and_escapes_the_rest() {
        assert_eq!(escape_disguising("line 1\n\tline 2"), "line 1\n\tline 2");
        assert_eq!(escape_disguising("\u{1b}[2Jcleared\r"), "\\u{1b}[2Jcleared\\u{d}");
        assert_eq!(escape_disguising("a\0b\u{202E}c"), "a\\u{0}b\\u{202e}c");
        assert_eq!(escape_disguising("ünïcödé ✓"), "ünïcödé ✓");
    }
}
