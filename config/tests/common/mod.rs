//! What the config tests share: a refused config and the error it must name.

use hilrig_config::{ConfigError, ConfigErrors, parse};

/// Parses `text` as `label`, which must be refused.
pub fn refused(label: &str, text: &str) -> ConfigErrors {
    match parse(text, label, None) {
        Ok(_) => panic!("{label}: a broken config was accepted"),
        Err(e) => e,
    }
}

/// The error at `key` whose reason has every word of `words`; asserts its message names the
/// file label and the key, and prints it.
pub fn named<'a>(
    errors: &'a ConfigErrors,
    label: &str,
    key: &str,
    words: &[&str],
) -> &'a ConfigError {
    let Some(e) = errors
        .0
        .iter()
        .find(|e| e.key == key && words.iter().all(|w| e.reason.contains(w)))
    else {
        panic!("{label}: no error at `{key}` mentioning {words:?}:\n{errors}");
    };
    let message = e.to_string();
    println!("{message}");
    assert_eq!(e.file, label);
    assert!(message.starts_with(label), "names the file: {message}");
    assert!(
        message.contains(&format!(": {key}: ")),
        "names the key: {message}"
    );
    e
}
