//! Config errors that name the file, the key and the reason, with the user's input they quote
//! cut to a few lines ([`crate::quote`]).

use crate::quote::{REASON_MAX_CHARS, cut, cut_quoted, cut_to};
use std::fmt;

/// One problem in a rig file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError {
    /// The file (or `builtin:NAME`).
    pub file: String,
    /// Dotted key, e.g. `vehicle.mass_kg` or `axle[1].unit`; empty for whole-file problems.
    pub key: String,
    /// What is wrong and, where possible, how to fix it.
    pub reason: String,
    /// 1-based line and column, when known.
    pub position: Option<(usize, usize)>,
}

impl ConfigError {
    /// A problem with `key` in `file`.
    /// The file label, the key and any input the reason quotes are cut ([`cut`]), and the
    /// reason itself to [`REASON_MAX_CHARS`].
    pub fn new(file: &str, key: &str, reason: impl Into<String>) -> Self {
        let reason = reason.into();
        Self {
            file: cut(file).into_owned(),
            key: cut(key).into_owned(),
            reason: cut_to(&cut_quoted(&reason), REASON_MAX_CHARS).into_owned(),
            position: None,
        }
    }

    /// A TOML syntax or type error, with its line and column and the dotted key it is about
    /// (`vehicle.mass_kg`, `axle[1].unit`), found from the error's position in the text.
    pub fn from_toml(file: &str, text: &str, error: &toml::de::Error) -> Self {
        let position = error.span().map(|span| line_col(text, span.start));
        // toml's message is multi-line with a source excerpt; the first line is the reason.
        let message = error.message().trim().to_string();
        let field = field_from_message(&message);
        let (document, syntax_errors) = toml::de::DeTable::parse_recoverable(text);
        if !syntax_errors.is_empty() {
            // Not TOML: no key can be trusted; quote the line the position points at.
            let line = error
                .span()
                .and_then(|span| {
                    let start = text.get(..span.start)?.rfind('\n').map_or(0, |i| i + 1);
                    let end = text
                        .get(start..)?
                        .find('\n')
                        .map_or(text.len(), |i| start + i);
                    text.get(start..end)
                })
                .map(str::trim)
                .filter(|line| !line.is_empty());
            let reason = match line {
                Some(line) if line.chars().count() <= 80 => format!("{message}, in `{line}`"),
                _ => message,
            };
            let mut e = Self::new(file, "", reason);
            e.position = position;
            return e;
        }
        let key = match (error.span(), &field) {
            (Some(span), _) => key_at(document.get_ref(), span, field.as_ref()),
            (None, Some((_, name))) => name.clone(),
            (None, None) => String::new(),
        };
        let mut e = Self::new(file, &key, explain(message, field.as_ref()));
        e.position = position;
        e
    }
}

/// 1-based line and column (in characters) of byte `offset`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before, |i| &before[i + 1..])
        .chars()
        .count()
        + 1;
    (line, col)
}

/// Which serde field error a toml message is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FieldError {
    Unknown,
    Missing,
}

/// toml says "unknown field `foo`, expected …" or "missing field `bar`": the field named.
fn field_from_message(message: &str) -> Option<(FieldError, String)> {
    let (kind, rest) = if let Some(rest) = message.strip_prefix("unknown field `") {
        (FieldError::Unknown, rest)
    } else if let Some(rest) = message.strip_prefix("missing field `") {
        (FieldError::Missing, rest)
    } else {
        return None;
    };
    Some((kind, rest[..rest.find('`')?].to_string()))
}

/// One step of a dotted key.
#[derive(Clone, Debug)]
enum Segment {
    Key(String),
    Index(usize),
}

fn join(path: &[Segment]) -> String {
    let mut key = String::new();
    for segment in path {
        match segment {
            Segment::Key(name) => {
                if !key.is_empty() {
                    key.push('.');
                }
                key.push_str(name);
            }
            Segment::Index(i) => key.push_str(&format!("[{i}]")),
        }
    }
    key
}

/// The dotted key an error at `span` is about: the innermost key or value of the `document`
/// whose span holds the error's, plus the field a "missing field" error names. Empty when the
/// error is outside every key.
fn key_at(
    document: &toml::de::DeTable,
    span: std::ops::Range<usize>,
    field: Option<&(FieldError, String)>,
) -> String {
    let mut best: Option<(usize, Vec<Segment>)> = None;
    let mut path = Vec::new();
    walk_table(document, &span, &mut path, &mut best);
    let mut path = best.map(|(_, path)| path).unwrap_or_default();
    match field {
        // At the table that lacks it: the header or the inline table.
        Some((FieldError::Missing, name)) => path.push(Segment::Key(name.clone())),
        // At the unknown key itself; `[[limitt]]` is the key `limitt`, not its first element.
        Some((FieldError::Unknown, name)) => {
            if matches!(path.last(), Some(Segment::Index(_)))
                && matches!(path.iter().rev().nth(1), Some(Segment::Key(k)) if k == name)
            {
                path.pop();
            }
            if !matches!(path.last(), Some(Segment::Key(k)) if k == name) {
                path.push(Segment::Key(name.clone()));
            }
        }
        None => {}
    }
    join(&path)
}

fn holds(outer: &std::ops::Range<usize>, inner: &std::ops::Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end && outer.start < outer.end
}

fn consider(
    span: std::ops::Range<usize>,
    target: &std::ops::Range<usize>,
    path: &[Segment],
    best: &mut Option<(usize, Vec<Segment>)>,
) {
    if holds(&span, target) && best.as_ref().is_none_or(|(len, _)| span.len() <= *len) {
        *best = Some((span.len(), path.to_vec()));
    }
}

fn walk_table(
    table: &toml::de::DeTable,
    target: &std::ops::Range<usize>,
    path: &mut Vec<Segment>,
    best: &mut Option<(usize, Vec<Segment>)>,
) {
    for (key, value) in table {
        path.push(Segment::Key(key.get_ref().to_string()));
        consider(key.span(), target, path, best);
        walk_value(value, target, path, best);
        path.pop();
    }
}

fn walk_value(
    value: &toml::Spanned<toml::de::DeValue>,
    target: &std::ops::Range<usize>,
    path: &mut Vec<Segment>,
    best: &mut Option<(usize, Vec<Segment>)>,
) {
    consider(value.span(), target, path, best);
    match value.get_ref() {
        toml::de::DeValue::Table(table) => walk_table(table, target, path, best),
        toml::de::DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                path.push(Segment::Index(i));
                walk_value(item, target, path, best);
                path.pop();
            }
        }
        _ => {}
    }
}

/// toml's message, with a suggestion for a misspelt key and serde's internal names replaced.
fn explain(message: String, field: Option<&(FieldError, String)>) -> String {
    if let Some((FieldError::Unknown, name)) = field {
        let expected = backticked(message.split_once("expected").map_or("", |(_, e)| e));
        if let Some(hint) = suggest_key(name, &expected) {
            return match message.split_once(", expected") {
                Some((head, known)) => format!("{head}: {hint} (expected{known})"),
                None => format!("{message}: {hint}"),
            };
        }
        return message;
    }
    if message.starts_with("data did not match any variant of untagged enum RawTyre") {
        return "a tyre is a preset name (e.g. \"dry_asphalt\"), or { mu_max, slip_at_peak }, \
                or Magic Formula { b, c, d, e }, or Burckhardt { c1, c2, c3 } (numbers, no other \
                keys)"
            .to_string();
    }
    // serde names Rust types: say what to write.
    let mut message = message;
    for (rust, words) in [
        ("expected f64", "expected a number"),
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected usize", "expected a whole number ≥ 0"),
    ] {
        if message.ends_with(rust) {
            message = format!("{}{words}", &message[..message.len() - rust.len()]);
        }
    }
    message
}

/// The words between backticks in `text`.
fn backticked(text: &str) -> Vec<&str> {
    text.split('`').skip(1).step_by(2).collect()
}

/// "did you mean `mass_kg`?" for an unknown key, when a known one is close: the same name with
/// another unit suffix (`mass_lb`, `max_speed_kmh`), the name without its unit (`mass`), or a
/// misspelling (at most a third of the letters edited).
fn suggest_key(name: &str, known: &[&str]) -> Option<String> {
    let stem = |key: &str| {
        key.rsplit_once('_')
            .map_or(key, |(stem, _)| stem)
            .to_string()
    };
    // Known keys that end in a unit, with the unit in words.
    let with_unit = known.iter().filter_map(|k| {
        let (stem, suffix) = k.rsplit_once('_')?;
        Some((*k, stem, unit_words(suffix)?))
    });
    for (key, key_stem, unit) in with_unit {
        if name.contains('_') && stem(name) == key_stem {
            return Some(format!(
                "did you mean `{key}`? A key's last word is its unit: give the value in {unit}"
            ));
        }
        if name == key_stem {
            return Some(format!(
                "did you mean `{key}`? Keys name their unit: give the value in {unit}"
            ));
        }
    }
    closest(name, known).map(|k| format!("did you mean `{k}`?"))
}

/// The known word `word` begins, if only one; else the known word nearest to `word` by edit
/// distance, if about a third of it at most is edited (and less than half).
pub(crate) fn closest<'a>(word: &str, known: &[&'a str]) -> Option<&'a str> {
    // The word is the start of exactly one known word (`speed` → `speed_mps`).
    let prefix = format!("{word}_");
    let mut starting = known.iter().filter(|k| k.starts_with(&prefix));
    if let (Some(only), None) = (starting.next(), starting.next())
        && !word.is_empty()
    {
        return Some(only);
    }
    let limit = (word.chars().count().div_ceil(3))
        .max(1)
        .min(word.chars().count() / 2);
    known
        .iter()
        .map(|k| (edit_distance(word, k), *k))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

/// Edit distance in characters: insertions, deletions, substitutions and swaps of two
/// neighbours (`raer` → `rear`) each count 1 (optimal string alignment).
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    // Rows i-2, i-1 and i of the distance table.
    let mut before: Vec<usize> = vec![0; b.len() + 1];
    let mut previous: Vec<usize> = (0..=b.len()).collect();
    let mut row: Vec<usize> = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        row[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            row[j] = (previous[j - 1] + cost)
                .min(previous[j] + 1)
                .min(row[j - 1] + 1);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                row[j] = row[j].min(before[j - 2] + 1);
            }
        }
        std::mem::swap(&mut before, &mut previous);
        std::mem::swap(&mut previous, &mut row);
    }
    previous[b.len()]
}

/// A key's unit suffix in words (`mps2` → `m/s²`); None for suffixes that are no unit.
fn unit_words(suffix: &str) -> Option<&'static str> {
    Some(match suffix {
        "kg" => "kg",
        "m" => "m",
        "s" => "s",
        "nm" => "N·m",
        "kw" => "kW",
        "rpm" => "rpm",
        "hz" => "Hz",
        "mps" => "m/s",
        "mps2" => "m/s²",
        "radps" => "rad/s",
        "radps2" => "rad/s²",
        "kgm2" => "kg·m²",
        "kgpm3" => "kg/m³",
        "m2" => "m²",
        "kmh" => "km/h",
        "h" => "H",
        "n" => "N",
        "us" => "µs",
        "v" => "V",
        "a" => "A",
        "ah" => "A·h",
        "ohm" => "Ω",
        "f" => "F",
        "mf" => "mF",
        _ => return None,
    })
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((line, col)) = self.position {
            write!(f, ":{line}:{col}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": {}", self.key)?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for ConfigError {}

/// Every problem found in one file (never empty).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigErrors(pub Vec<ConfigError>);

impl From<ConfigError> for ConfigErrors {
    fn from(e: ConfigError) -> Self {
        Self(vec![e])
    }
}

impl fmt::Display for ConfigErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigErrors {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column() {
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
        assert_eq!(line_col("ab", 0), (1, 1));
        // Columns count characters; an offset inside a character does not panic.
        assert_eq!(line_col("µ = 1", 3), (1, 3));
        assert_eq!(line_col("µ = 1", 1), (1, 1));
        assert_eq!(line_col("ab", 99), (1, 3));
    }

    #[test]
    fn field_in_backticks() {
        assert_eq!(
            field_from_message("unknown field `masss`, expected ..."),
            Some((FieldError::Unknown, "masss".into()))
        );
        assert_eq!(
            field_from_message("missing field `id`"),
            Some((FieldError::Missing, "id".into()))
        );
        assert_eq!(field_from_message("invalid type: integer `1`"), None);
    }

    #[test]
    fn keys_are_dotted_from_the_position() {
        let text = "[rig]\nname = \"x\"\n[[axle]]\nid = \"a\"\n[[axle]]\nid = 3\n";
        let document = toml::de::DeTable::parse(text).unwrap();
        let key_at = |_: &str, span, field| key_at(document.get_ref(), span, field);
        let at = text.rfind('3').unwrap();
        assert_eq!(key_at(text, at..at + 1, None), "axle[1].id");
        let at = text.rfind("[[axle]]").unwrap();
        let missing = (FieldError::Missing, "unit".to_string());
        assert_eq!(key_at(text, at..at + 8, Some(&missing)), "axle[1].unit");
        let at = text.find("name").unwrap();
        let unknown = (FieldError::Unknown, "name".to_string());
        assert_eq!(key_at(text, at..at + 4, Some(&unknown)), "rig.name");
        // Outside every key: the field alone, or nothing.
        assert_eq!(key_at(text, 0..text.len(), Some(&missing)), "unit");
        assert_eq!(key_at(text, 0..text.len(), None), "");
    }

    #[test]
    fn suggestions() {
        let known = ["mass_kg", "cg_height_m", "rolling_coeff"];
        assert!(
            suggest_key("mass_lb", &known)
                .unwrap()
                .contains("`mass_kg`? A key's last word is its unit: give the value in kg")
        );
        assert!(suggest_key("mass", &known).unwrap().contains("`mass_kg`"));
        assert_eq!(
            suggest_key("roling_coeff", &known).unwrap(),
            "did you mean `rolling_coeff`?"
        );
        assert_eq!(suggest_key("colour", &known), None);
        // A misspelt word that is no unit is a misspelling, not a unit swap.
        let gears = [
            "gear_ratio",
            "gear_efficiency_drive",
            "gear_efficiency_overrun",
        ];
        assert_eq!(
            suggest_key("gear_efficiency_drve", &gears).unwrap(),
            "did you mean `gear_efficiency_drive`?"
        );
        assert_eq!(suggest_key("gear", &gears), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "ab"), 2);
        assert_eq!(edit_distance("ab", ""), 2);
        assert_eq!(edit_distance("raer", "rear"), 1);
        assert_eq!(edit_distance("µs", "us"), 1);
    }
}
