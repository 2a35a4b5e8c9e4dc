//! The energy section's values as resolved, each remembered with its TOML key, its unit and
//! whether the file gave it: the table through which a model error about a parameter is
//! reported at the key that holds it, in the key's unit.

use crate::error::closest;
use crate::resolve::check::Check;
use hilrig_model::{ModelError, Parameter};

/// A key's unit: TOML value × `.0` / `.1` = the model's SI value (two factors, so that mF → F
/// divides by 1000 and `4.5` mF is exactly the nearest double to 4.5e-3 F); `.2` is how the
/// unit is written.
#[derive(Clone, Copy)]
pub(super) struct KeyUnit(pub(super) f64, pub(super) f64, pub(super) &'static str);

impl KeyUnit {
    fn to_si(self, value: f64) -> f64 {
        value * self.0 / self.1
    }

    fn of_si(self, si: f64) -> f64 {
        si * self.1 / self.0
    }
}

pub(super) const KW: KeyUnit = KeyUnit(1e3, 1.0, "kW");
pub(super) const MF: KeyUnit = KeyUnit(1.0, 1e3, "mF");
pub(super) const VOLT: KeyUnit = KeyUnit(1.0, 1.0, "V");
pub(super) const OHM: KeyUnit = KeyUnit(1.0, 1.0, "Ω");
pub(super) const SECONDS: KeyUnit = KeyUnit(1.0, 1.0, "s");
pub(super) const RATIO: KeyUnit = KeyUnit(1.0, 1.0, "");

/// Why a key without a preset value is required, in the two plain tables.
pub(super) const MISSING_TABLE_KEY: &str =
    "required: without a preset, give every key of the table (or start from a preset)";

/// One resolved value, remembered so a model error can be reported at its TOML key.
#[derive(Clone)]
struct Field {
    /// The model's parameter path (`dc_link.capacitance_f`).
    model: &'static str,
    /// The TOML key (`energy.dc_link.capacitance_mf`).
    key: &'static str,
    /// The value as the file gave it, in the key's unit; `None`: the preset's.
    given: Option<f64>,
    /// The value used, in the key's unit.
    value: f64,
    unit: &'static str,
}

/// Resolves the section's values and keeps, for each, where it came from.
pub(super) struct Fields<'c, 'a> {
    pub(super) c: &'c mut Check<'a>,
    fields: Vec<Field>,
    /// The preset's name, if any.
    pub(super) preset: Option<&'static str>,
    /// A missing value is not reported (its whole table's absence is).
    pub(super) quiet: bool,
}

impl<'c, 'a> Fields<'c, 'a> {
    /// No value resolved yet; `preset` is the preset's name, if any.
    pub(super) fn new(c: &'c mut Check<'a>, preset: Option<&'static str>) -> Self {
        Self {
            c,
            fields: Vec::new(),
            preset,
            quiet: false,
        }
    }
}

impl Fields<'_, '_> {
    /// The SI value of `key`: the given value (in `unit`) converted, or `base` (SI); neither:
    /// an error saying `missing`, and NaN (never validated: resolution stops at errors).
    pub(super) fn take(
        &mut self,
        model: &'static str,
        key: &'static str,
        given: Option<f64>,
        unit: KeyUnit,
        base: Option<f64>,
        missing: &str,
    ) -> f64 {
        let si = match (given, base) {
            (Some(v), _) => unit.to_si(v),
            (None, Some(b)) => b,
            (None, None) => {
                if !self.quiet {
                    self.c.fail(key, missing);
                }
                f64::NAN
            }
        };
        self.fields.push(Field {
            model,
            key,
            given,
            value: given.unwrap_or(unit.of_si(si)),
            unit: unit.2,
        });
        si
    }

    /// The model's `model` parameter took the value of `of` (a default): a problem with it is
    /// reported at `of`'s key.
    pub(super) fn alias(&mut self, model: &'static str, of: &str) {
        if let Some(field) = self.field(of) {
            let field = Field {
                model,
                ..field.clone()
            };
            self.fields.push(field);
        }
    }

    fn field(&self, model: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.model == model)
    }

    /// The model's validation error, at the TOML key with the value in the key's unit.
    pub(super) fn report(&mut self, e: &ModelError) {
        let ModelError::InvalidParameter {
            parameter, reason, ..
        } = e
        else {
            self.c.fail("energy", e.to_string());
            return;
        };
        // The energy parameters lie outside the model's lists: a path names each.
        let Parameter {
            item: None,
            field: parameter,
        } = parameter
        else {
            self.c.fail("energy", e.to_string());
            return;
        };
        let Some(field) = self.field(parameter) else {
            // A parameter this file does not spell (none today): the model's words.
            self.c.fail("energy", e.to_string());
            return;
        };
        let shown = |f: &Field| format!("{} {}", f.value, f.unit).trim_end().to_string();
        let reason = in_key_units(parameter, reason);
        let partners: Vec<&Field> = related(parameter)
            .iter()
            .filter_map(|p| self.field(p))
            .collect();
        let given_partners: Vec<&Field> = partners
            .iter()
            .copied()
            .filter(|p| p.given.is_some())
            .collect();
        // The value at fault came from the preset, but a value the file gave makes it wrong:
        // report there, saying both.
        if field.given.is_none() && !given_partners.is_empty() && reason != "must be finite" {
            let got: Vec<String> = given_partners
                .iter()
                .map(|p| format!("{} = {}", short(p.key), shown(p)))
                .collect();
            let message = format!(
                "{} = {}{} {reason}, got {}",
                short(field.key),
                shown(field),
                self.preset
                    .map_or(String::new(), |p| format!(" (preset '{p}')")),
                got.join(", ")
            );
            let key = given_partners[0].key;
            self.c.fail(key, message);
            return;
        }
        let context = if partners.is_empty() {
            String::new()
        } else {
            let list: Vec<String> = partners
                .iter()
                .map(|p| format!("{} = {}", short(p.key), shown(p)))
                .collect();
            format!(" ({})", list.join(", "))
        };
        self.c.fail(
            field.key,
            format!("{reason}{context}, got {}", shown(field)),
        );
    }
}

/// The model's `reason` for `parameter`, with any bound in the key's unit where that differs
/// from the model's (the model's words otherwise, also should they change).
fn in_key_units(parameter: &str, reason: &'static str) -> &'static str {
    match (parameter, reason) {
        ("dc_link.capacitance_f", "must be in (0, 1000]") => "must be in (0, 1000000] mF",
        _ => reason,
    }
}

/// The parameters a model rule compares `parameter` with.
fn related(parameter: &str) -> &'static [&'static str] {
    match parameter {
        "dc_link.nominal_voltage_v" => &["dc_link.min_voltage_v"],
        "dc_link.max_voltage_v" => &["dc_link.nominal_voltage_v"],
        "storage.ocv_full_v" => &["storage.ocv_empty_v"],
        "storage.soc_max" => &["storage.soc_min"],
        "storage.initial_soc" | "storage.target_soc" => &["storage.soc_min", "storage.soc_max"],
        "storage.max_voltage_v" => &["storage.min_voltage_v"],
        "storage.initial_voltage_v" | "storage.target_voltage_v" => {
            &["storage.min_voltage_v", "storage.max_voltage_v"]
        }
        "brake_resistor.threshold_voltage_v" => {
            &["dc_link.nominal_voltage_v", "dc_link.max_voltage_v"]
        }
        _ => &[],
    }
}

/// `energy.dc_link.min_voltage_v` → `dc_link.min_voltage_v`: enough inside an energy error.
fn short(key: &str) -> &str {
    key.strip_prefix("energy.").unwrap_or(key)
}

/// ` (did you mean 'x'?)` when a known word is close to `word`, else nothing.
pub(super) fn did_you_mean(word: &str, known: &[&str]) -> String {
    closest(word, known).map_or(String::new(), |k| format!(" (did you mean '{k}'?)"))
}
