//! What every resolver shares: [`Check`], which collects the file's problems instead of
//! stopping at the first, its rules for numbers and ids, and the unit conversions of keys.

use crate::error::{ConfigError, ConfigErrors};
use crate::resolve::plausible::Plausible;

/// km/h per m/s: `_kmh` keys hold speeds the model takes in m/s.
pub(crate) const KMH_PER_MPS: f64 = 3.6;

/// rad/s of `rpm` (`_rpm` keys hold speeds the stand takes in rad/s).
pub(crate) fn radps_of_rpm(rpm: f64) -> f64 {
    rpm * std::f64::consts::PI / 30.0
}

/// rpm of `radps`, for a default given in rad/s and shown at an `_rpm` key.
pub(crate) fn rpm_of_radps(radps: f64) -> f64 {
    radps * 30.0 / std::f64::consts::PI
}

/// Collects problems instead of stopping at the first.
pub(crate) struct Check<'a> {
    file: &'a str,
    pub(crate) errors: Vec<ConfigError>,
}

impl<'a> Check<'a> {
    /// No problems yet in `file`.
    pub(crate) fn new(file: &'a str) -> Self {
        Self {
            file,
            errors: Vec::new(),
        }
    }

    /// The problems, if any; else `value`.
    pub(crate) fn finish<T>(self, value: impl FnOnce() -> T) -> Result<T, ConfigErrors> {
        if self.errors.is_empty() {
            Ok(value())
        } else {
            Err(ConfigErrors(self.errors))
        }
    }
}

impl Check<'_> {
    /// A problem with `key`.
    pub(crate) fn fail(&mut self, key: &str, reason: impl Into<String>) {
        self.errors.push(ConfigError::new(self.file, key, reason));
    }

    /// Whether no problem was found so far.
    pub(crate) fn clean(&self) -> bool {
        self.errors.is_empty()
    }

    /// `value` (default `default`) must be finite and satisfy `ok`; `rule` says what is expected.
    /// A bad value is reported and replaced by the default, so what depends on it is checked
    /// against a sensible number.
    pub(crate) fn num(
        &mut self,
        key: &str,
        value: Option<f64>,
        default: f64,
        unit: &str,
        rule: &str,
        ok: impl Fn(f64) -> bool,
    ) -> f64 {
        let v = value.unwrap_or(default);
        if self.bad(key, v, unit, rule, ok) {
            return default;
        }
        v
    }

    /// A value the file must give (serde made sure it did): it must be finite and satisfy `ok`.
    /// A bad value is reported and returned as it is: the rig is refused, and nothing that is
    /// still checked depends on it.
    pub(crate) fn required(
        &mut self,
        key: &str,
        value: f64,
        unit: &str,
        rule: &str,
        ok: impl Fn(f64) -> bool,
    ) -> f64 {
        self.bad(key, value, unit, rule, ok);
        value
    }

    /// [`Check::num`] with the plausible `range` as the rule.
    pub(crate) fn within(
        &mut self,
        key: &str,
        value: Option<f64>,
        default: f64,
        range: &Plausible,
    ) -> f64 {
        self.num(key, value, default, range.unit, &range.rule(), |v| {
            range.holds(v)
        })
    }

    /// [`Check::required`] with the plausible `range` as the rule.
    pub(crate) fn required_within(&mut self, key: &str, value: f64, range: &Plausible) -> f64 {
        self.required(key, value, range.unit, &range.rule(), |v| range.holds(v))
    }

    /// Reports `v` at `key` unless it is finite and satisfies `ok`; whether it was reported.
    fn bad(&mut self, key: &str, v: f64, unit: &str, rule: &str, ok: impl Fn(f64) -> bool) -> bool {
        let bad = !v.is_finite() || !ok(v);
        if bad {
            self.fail(
                key,
                format!("must be {rule}, got {} {unit}", Shown(v))
                    .trim_end()
                    .to_string(),
            );
        }
        bad
    }

    /// `value` must be an id: it names shared-memory services.
    pub(crate) fn id(&mut self, key: &str, value: &str) {
        let ok = !value.is_empty()
            && value.len() <= 32
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            self.fail(
                key,
                format!(
                    "'{value}' is not a valid id: use 1 to 32 letters, digits, '-' or '_' \
                     (it names shared-memory services)"
                ),
            );
        }
    }

    /// A SCHED_FIFO priority at `key`: 1 to 99 (a bad one is reported and dropped).
    pub(crate) fn fifo_priority(&mut self, key: &str, value: Option<i32>) -> Option<i32> {
        match value {
            Some(p) if !(1..=99).contains(&p) => {
                self.fail(key, format!("SCHED_FIFO priorities are 1 to 99, got {p}"));
                None
            }
            other => other,
        }
    }
}

/// A value as an error shows it: plain decimals for everyday magnitudes, the exponent form
/// for tiny or huge ones (`1e-300`, not three hundred zeros).
struct Shown(f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let magnitude = v.abs();
        if v.is_finite() && v != 0.0 && !(1e-4..1e9).contains(&magnitude) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}
