//! The lines of a text table (CSV) as every table reader here wants them: a UTF-8 BOM dropped,
//! each line trimmed and numbered from 1 (for error messages), blank lines and `#` comments
//! skipped. One rule for drive cycles, pedal profiles, grade profiles and identification
//! records, so a file that one of them accepts the others read the same way.

/// `(line number from 1, trimmed line)` for each line of `text` that holds data or a header.
pub fn table_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bom_blank_lines_and_comments_are_skipped_and_lines_keep_their_numbers() {
        let lines: Vec<_> = table_lines("\u{feff}t,v\r\n\n# note\n 1,2 \n").collect();
        assert_eq!(lines, [(1, "t,v"), (4, "1,2")]);
    }
}
