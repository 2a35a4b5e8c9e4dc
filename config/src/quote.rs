//! Quoting user input in errors, bounded: an error that echoes a 20 MB rig name or a whole
//! file floods the terminal and can leak what the file holds. Input longer than
//! [`QUOTE_MAX_CHARS`] is cut to its start and end, with a marker between that says so and how
//! long it was.

use std::borrow::Cow;

/// The most characters of user input an error quotes.
pub const QUOTE_MAX_CHARS: usize = 80;

/// Characters kept from the end of cut input (a path's file name, a name's last word).
const TAIL_CHARS: usize = 24;

/// The most characters of one error's reason: a backstop for input no quote delimits (a path
/// written unquoted), above the longest reason the config writes (a list of the keys a table
/// accepts).
pub const REASON_MAX_CHARS: usize = 2_000;

/// `text`, or [`QUOTE_MAX_CHARS`] characters of it — its start and its last
/// [`TAIL_CHARS`] — around "… (cut: N bytes in all) …".
pub fn cut(text: &str) -> Cow<'_, str> {
    cut_to(text, QUOTE_MAX_CHARS)
}

/// `text`, or `max_chars` characters of it (at least [`TAIL_CHARS`] of them its end) around
/// "… (cut: N bytes in all) …".
pub fn cut_to(text: &str, max_chars: usize) -> Cow<'_, str> {
    let chars = text.chars().count();
    if chars <= max_chars {
        return Cow::Borrowed(text);
    }
    let tail = TAIL_CHARS.min(max_chars);
    let head_end = text
        .char_indices()
        .nth(max_chars - tail)
        .map_or(text.len(), |(i, _)| i);
    let tail_start = text
        .char_indices()
        .nth(chars - tail)
        .map_or(text.len(), |(i, _)| i);
    Cow::Owned(format!(
        "{}… (cut: {} bytes in all) …{}",
        &text[..head_end],
        text.len(),
        &text[tail_start..]
    ))
}

/// `message` with every quoted run (between `'…'`, `"…"` or `` `…` ``) longer than
/// [`QUOTE_MAX_CHARS`] cut as [`cut`] does; an error from another crate (the TOML parser's,
/// a cycle's header) quotes input this way. A quote opens only after a non-alphanumeric
/// character (or at the start) and closes only before one, so the apostrophe of "unit's" is
/// no quote.
pub fn cut_quoted(message: &str) -> Cow<'_, str> {
    if message.chars().count() <= QUOTE_MAX_CHARS {
        return Cow::Borrowed(message);
    }
    let mut out = String::with_capacity(message.len().min(4 * QUOTE_MAX_CHARS));
    let mut rest = message;
    let mut changed = false;
    while let Some((open, quote)) = opening_quote(message, rest) {
        let inner_start = open + quote.len_utf8();
        let Some(len) = closing_quote(&rest[inner_start..], quote) else {
            break;
        };
        let inner = &rest[inner_start..inner_start + len];
        out.push_str(&rest[..inner_start]);
        let shown = cut(inner);
        changed |= matches!(shown, Cow::Owned(_));
        out.push_str(&shown);
        rest = &rest[inner_start + len..];
        out.push(quote);
        rest = &rest[quote.len_utf8()..];
    }
    if !changed {
        return Cow::Borrowed(message);
    }
    out.push_str(rest);
    Cow::Owned(out)
}

const QUOTES: [char; 3] = ['\'', '"', '`'];

/// The first opening quote in `rest` (a suffix of `whole`): its byte offset in `rest` and the
/// quote character.
fn opening_quote(whole: &str, rest: &str) -> Option<(usize, char)> {
    let base = whole.len() - rest.len();
    rest.char_indices().find_map(|(i, ch)| {
        let before = whole[..base + i].chars().next_back();
        (QUOTES.contains(&ch) && before.is_none_or(|b| !b.is_alphanumeric())).then_some((i, ch))
    })
}

/// Length in bytes of the quoted text before the closing `quote` in `inner`.
fn closing_quote(inner: &str, quote: char) -> Option<usize> {
    inner.char_indices().find_map(|(i, ch)| {
        let after = inner[i + ch.len_utf8()..].chars().next();
        (ch == quote && after.is_none_or(|a| !a.is_alphanumeric())).then_some(i)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_input_is_quoted_whole() {
        assert_eq!(cut("rear"), "rear");
        let exactly = "µ".repeat(QUOTE_MAX_CHARS);
        assert_eq!(cut(&exactly), exactly.as_str());
    }

    #[test]
    fn long_input_is_cut_with_its_length() {
        let long = format!("{}{}", "x".repeat(20_000_000), "/the-end.toml");
        let shown = cut(&long);
        assert!(shown.len() < 140, "{shown}");
        assert!(shown.starts_with(&"x".repeat(QUOTE_MAX_CHARS - TAIL_CHARS)));
        assert!(
            shown.ends_with("… (cut: 20000013 bytes in all) …xxxxxxxxxxx/the-end.toml"),
            "{shown}"
        );
        // Characters, not bytes: a multi-byte character is never split.
        let wide = "µ".repeat(200);
        assert_eq!(
            cut(&wide).chars().filter(|c| *c == 'µ').count(),
            QUOTE_MAX_CHARS
        );
    }

    #[test]
    fn quoted_runs_in_a_message_are_cut() {
        let long = "y".repeat(1000);
        let message = format!("the unit's name '{long}' is not valid: use `a-z`, got \"{long}\"");
        let shown = cut_quoted(&message);
        assert!(shown.len() < 300, "{shown}");
        assert!(shown.starts_with("the unit's name 'yyyy"), "{shown}");
        assert!(shown.contains("bytes in all) …yyyy"), "{shown}");
        assert!(
            shown.contains("yyy' is not valid: use `a-z`, got \"yyy"),
            "{shown}"
        );
        assert!(shown.ends_with("(cut: 1000 bytes in all) …yyyyyyyyyyyyyyyyyyyyyyyy\""));
        // Nothing long quoted: the message as it is.
        let plain = format!(
            "the dyno's torque cannot hold the unit's peak {}",
            "z".repeat(90)
        );
        assert!(matches!(cut_quoted(&plain), Cow::Borrowed(_)));
        // An unclosed quote is left alone.
        let open = format!("'{long}");
        assert_eq!(cut_quoted(&open), open.as_str());
    }
}
