//! Config errors that name the file, the key and the reason.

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
    pub fn new(file: &str, key: &str, reason: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            key: key.to_string(),
            reason: reason.into(),
            position: None,
        }
    }

    /// A TOML syntax or type error, with its line and column and the key toml names.
    pub fn from_toml(file: &str, text: &str, error: &toml::de::Error) -> Self {
        let position = error.span().map(|span| line_col(text, span.start));
        // toml's message is multi-line with a source excerpt; the first line is the reason.
        let message = error.message().trim().to_string();
        let key = key_from_message(&message).unwrap_or_default();
        Self {
            file: file.to_string(),
            key,
            reason: message,
            position,
        }
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, col)
}

/// toml says "unknown field `foo`" or "missing field `bar`": the key is between backticks.
fn key_from_message(message: &str) -> Option<String> {
    let start = message.find('`')? + 1;
    let end = start + message[start..].find('`')?;
    Some(message[start..end].to_string())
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
    }

    #[test]
    fn key_in_backticks() {
        assert_eq!(
            key_from_message("unknown field `masss`, expected ..."),
            Some("masss".into())
        );
    }
}
