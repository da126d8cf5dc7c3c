//! Quoting input in error messages: what a file or a flag said is shown as
//! a short excerpt, escaped, never whole. A hostile or damaged file can
//! hold a 50 MB token or terminal control characters; a message quotes at
//! most [`MAX_CHARS`] of it and says how long it was.

/// The most characters of an input a message quotes.
pub const MAX_CHARS: usize = 40;

/// `text` in single quotes with control characters, quotes and
/// backslashes escaped, cut after [`MAX_CHARS`] characters with its full
/// length in bytes said.
pub fn quote(text: &str) -> String {
    let mut out = String::from("'");
    let mut chars = text.chars();
    for c in chars.by_ref().take(MAX_CHARS) {
        match c {
            '\'' => out.push_str("\\'"),
            c if c.is_control() || c == '\\' => out.extend(c.escape_default()),
            c => out.push(c),
        }
    }
    out.push('\'');
    if chars.next().is_some() {
        out.push_str(&format!("... ({} bytes in all)", text.len()));
    }
    out
}

/// A message that may hold input, kept to `max` characters with control
/// characters escaped (for text that is not all input, where [`quote`]
/// would add quotes that mean nothing).
pub fn clip(text: &str, max: usize) -> String {
    let mut out = String::new();
    let mut chars = text.chars();
    for c in chars.by_ref().take(max) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if chars.next().is_some() {
        out.push_str(&format!("... ({} bytes in all)", text.len()));
    }
    out
}

/// `text` with every control character escaped, the newline included, so
/// that a message naming a hostile path stays one line and cannot drive
/// the terminal it is printed on.
pub fn printable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().collect()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// The 1-based column of `token` in `line`: where it starts when it is a
/// slice of `line`, else where it is first found, else 1.
pub fn column(line: &str, token: &str) -> usize {
    let (start, at) = (line.as_ptr() as usize, token.as_ptr() as usize);
    let byte = if at >= start && at + token.len() <= start + line.len() {
        at - start
    } else {
        line.find(token).unwrap_or(0)
    };
    line[..byte].chars().count() + 1
}

/// The 1-based line and column of byte `offset` of `text` (clamped to its
/// end and to a character boundary).
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut at = offset.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |k| k + 1);
    (line, before[start..].chars().count() + 1)
}

/// A TOML parser's error on `text` said without the source it quotes
/// (its own message prints the whole offending line): `line L, column C:
/// what is wrong`, with a short excerpt from where it points.
pub fn toml_error(text: &str, e: &toml::de::Error) -> String {
    // the parser's message itself may quote a whole value
    let what = clip(e.message().trim(), 4 * MAX_CHARS);
    match e.span() {
        Some(span) => {
            let (line, col) = line_column(text, span.start);
            let start = span.start.min(text.len());
            let rest = text.get(start..).unwrap_or("");
            let token = rest.lines().next().unwrap_or("");
            format!("line {line}, column {col}: {what} (at {})", quote(token))
        }
        None => what.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_inputs_are_quoted_whole_and_escaped() {
        assert_eq!(quote("0.5"), "'0.5'");
        assert_eq!(quote(""), "''");
        assert_eq!(quote("a'b\\c"), "'a\\'b\\\\c'");
        assert_eq!(quote("x\u{1b}[2J\ny"), "'x\\u{1b}[2J\\ny'");
    }

    #[test]
    fn long_inputs_are_cut_with_their_length() {
        // awkward lengths around the cut: nothing past MAX_CHARS survives
        for n in [MAX_CHARS - 1, MAX_CHARS, MAX_CHARS + 1, 50_000_000] {
            let q = quote(&"9".repeat(n));
            let quoted = format!("'{}'", "9".repeat(n.min(MAX_CHARS)));
            if n > MAX_CHARS {
                assert_eq!(q, format!("{quoted}... ({n} bytes in all)"));
            } else {
                assert_eq!(q, quoted);
            }
        }
        // a multi-byte character is never split
        let q = quote(&"é".repeat(MAX_CHARS + 5));
        assert!(
            q.starts_with(&format!("'{}'", "é".repeat(MAX_CHARS))),
            "{q}"
        );
    }

    #[test]
    fn toml_errors_quote_an_excerpt_not_the_line() {
        let long = format!("a = 1\nb = {}\n", "x".repeat(100_000));
        let e = toml::from_str::<toml::Table>(&long).unwrap_err();
        let m = toml_error(&long, &e);
        assert!(m.starts_with("line 2, column 5: "), "{m}");
        assert!(m.len() < 300, "{} characters: {m}", m.len());
        let e = toml::from_str::<toml::Table>("\u{7f}ELF\u{1b}[2J binary").unwrap_err();
        let m = toml_error("\u{7f}ELF\u{1b}[2J binary", &e);
        assert!(!m.contains('\u{1b}'), "{m}");
    }

    #[test]
    fn printable_text_drives_no_terminal() {
        assert_eq!(
            printable("a\u{1b}]0;X\u{7}b\nc\td"),
            "a\\u{1b}]0;X\\u{7}b\\nc\\td"
        );
    }

    #[test]
    fn columns_and_lines_count_characters_from_one() {
        let line = "  1 2.5 x";
        assert_eq!(column(line, &line[4..7]), 5);
        assert_eq!(column(line, "x"), 9);
        assert_eq!(column(line, "absent"), 1);
        let text = "a = 1\nb = é?\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        assert_eq!(line_column(text, text.find('?').unwrap()), (2, 6));
        assert_eq!(line_column(text, 10_000), (3, 1));
    }
}
