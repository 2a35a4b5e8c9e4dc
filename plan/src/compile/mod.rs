//! A plan file, checked against the rig it runs on and turned into a [`Plan`]. Every problem
//! is reported at once, each naming the file, the step's line, the key and the reason; nothing
//! runs on a plan with a problem.

mod kinds;
mod motion;
mod results;
mod sweep;

use crate::derived::{COASTDOWN_RESULTS, DRIVE_RESULTS, dyno_step_names, efficiency_map_names};
use crate::program::{End, MAX_PER_STEP, MAX_STEPS, Plan, Profile, Step, StepKind, Target};
use crate::raw::{RawPlan, RawStep};
use hilrig_config::{ConfigError, ConfigErrors, Rig};
use hilrig_model::Conditions;

/// The kinds of step this build runs, with what each is for (in the refusal of another kind).
const KINDS: &str = "hold (a speed or pedals, for a duration or until a condition), ramp \
                     (a speed or grade from → to over a duration), drive (a cycle, with a trace \
                     rule), set (run-time parameters), coastdown (coasts both ways, a \
                     road-load fit), dyno_step (a speed-setpoint step on the stands) and \
                     efficiency_map (each unit's efficiency over a speed × torque grid); sweep \
                     and repeat run steps once per point or N times";

/// Why `key` cannot change while the rig runs (`None`: it is no parameter hilrig knows of as
/// fixed; see [`crate::Parameter`] for what can).
pub fn why_fixed(key: &str) -> Option<&'static str> {
    kinds::FIXED
        .iter()
        .find(|(n, _)| *n == key)
        .map(|(_, why)| *why)
}

/// Most recoveries one step may make (`on_fault` `retries`).
const MAX_RETRIES: u32 = 10;

/// A step's `on_fault`: `abort`, or a `goto` to a step of the plan (by name) with its retries.
fn on_fault(
    e: &mut Errors,
    key: &str,
    raw: &crate::raw::RawOnFault,
    steps: &[Step],
) -> Option<crate::program::OnFault> {
    use crate::raw::RawOnFault;
    let k = format!("{key}.on_fault");
    match raw {
        RawOnFault::Word(w) if w == "abort" => None,
        RawOnFault::Word(w) => {
            e.fail(
                &k,
                format!(
                    "'{}' is no fault handling: \"abort\" or {{ goto = \"STEP\", retries = N }}",
                    hilrig_config::quote::cut(w)
                ),
            );
            None
        }
        RawOnFault::Goto(g) => {
            let goto = steps.iter().position(|s| s.name == g.goto);
            if goto.is_none() {
                let names: Vec<&str> = steps.iter().map(|s| s.name.as_str()).collect();
                e.fail(
                    &format!("{k}.goto"),
                    format!(
                        "a goto to no step: '{}' (the steps: {})",
                        hilrig_config::quote::cut(&g.goto),
                        hilrig_config::quote::cut(&names.join(", "))
                    ),
                );
            }
            let retries = g.retries.unwrap_or(1);
            if !(1..=MAX_RETRIES).contains(&retries) {
                e.fail(
                    &format!("{k}.retries"),
                    format!("{retries}: a step recovers 1..={MAX_RETRIES} times"),
                );
                return None;
            }
            Some(crate::program::OnFault {
                goto: goto?,
                retries,
            })
        }
    }
}

/// The longest a coastdown may take when its step gives no `timeout_s`, s.
const COASTDOWN_TIMEOUT_S: f64 = 1800.0;

/// The rig plan file `text` names (`[plan] rig`: a config path relative to the plan's folder,
/// or `builtin:NAME`), read before the rig is loaded; `None` when it names none.
pub fn rig_of(text: &str, file: &str) -> Result<Option<String>, ConfigErrors> {
    let raw: RawPlan = toml::from_str(text).map_err(|e| ConfigError::from_toml(file, text, &e))?;
    Ok(raw.plan.rig)
}

/// Checks plan file `text` (labelled `file` in errors) against `rig` (its channels name the
/// rig's axles and units).
pub fn compile(text: &str, file: &str, rig: &Rig) -> Result<Plan, ConfigErrors> {
    let raw: RawPlan = toml::from_str(text).map_err(|e| ConfigError::from_toml(file, text, &e))?;
    let mut errors = Errors {
        file,
        line: None,
        found: Vec::new(),
    };
    let axles: Vec<&str> = rig.axles.iter().map(|a| a.id.as_str()).collect();
    let units: Vec<&str> = rig.units.iter().map(|u| u.id.as_str()).collect();
    let ids = Ids {
        axles: &axles,
        units: &units,
    };
    if raw.step.is_empty() {
        errors.fail("step", "a plan needs at least one [[step]]");
    }
    if raw.step.len() > MAX_STEPS {
        errors.fail(
            "step",
            format!("{} steps: a plan has at most {MAX_STEPS}", raw.step.len()),
        );
    }
    let initial_conditions = Conditions::configured(&rig.vehicle.road_load);
    let mut context = Context {
        ids,
        rig,
        conditions: initial_conditions,
    };
    let mut steps = Vec::with_capacity(raw.step.len());
    let mut faults = Vec::new();
    for (i, spanned) in raw.step.iter().enumerate() {
        errors.line = Some(hilrig_config::line_col(text, spanned.span().start).0);
        for u in sweep::unroll(&mut errors, i, spanned.get_ref()) {
            let position = steps.len();
            if let Some(mut step) = step(&mut errors, &u.key, position, &u.step, &mut context) {
                step.point = u.point;
                faults.push((errors.line, u.key.clone(), u.step.on_fault.clone()));
                steps.push(step);
            }
        }
    }
    for (i, (line, key, raw)) in faults.into_iter().enumerate() {
        errors.line = line;
        steps[i].on_fault = raw.and_then(|r| on_fault(&mut errors, &key, &r, &steps));
    }
    if steps.len() > MAX_STEPS {
        errors.line = None;
        errors.fail(
            "step",
            format!(
                "{} steps with the sweeps unrolled: a plan has at most {MAX_STEPS}",
                steps.len()
            ),
        );
    }
    // A problem in a sweep's step is found at every point: say it once.
    let mut seen = std::collections::BTreeSet::new();
    errors
        .found
        .retain(|e| seen.insert((e.key.clone(), e.reason.clone())));
    if errors.found.is_empty() {
        Ok(Plan {
            name: raw.plan.name,
            rig: raw.plan.rig,
            description: raw.plan.description,
            steps,
            initial_conditions,
            stop: (rig.safety.stop_decel_mps2, rig.run.stop_below_mps.max(0.01)),
        })
    } else {
        Err(ConfigErrors(errors.found))
    }
}

/// What the steps are compiled against: the rig, and the run-time parameters in force at
/// the step (the `set` steps before it change them).
struct Context<'a> {
    ids: Ids<'a>,
    rig: &'a Rig,
    conditions: Conditions,
}

/// The rig's axle and unit ids, for channel names.
struct Ids<'a> {
    axles: &'a [&'a str],
    units: &'a [&'a str],
}

/// The problems found so far; `line` is the current step's.
struct Errors<'a> {
    file: &'a str,
    line: Option<usize>,
    found: Vec<ConfigError>,
}

impl Errors<'_> {
    fn fail(&mut self, key: &str, reason: impl Into<String>) {
        let mut e = ConfigError::new(self.file, key, reason);
        e.position = self.line.map(|l| (l, 1));
        self.found.push(e);
    }

    /// A problem with `key` when a step has more than [`MAX_PER_STEP`] `what`.
    fn at_most(&mut self, key: &str, count: usize, what: &str) {
        if count > MAX_PER_STEP {
            self.fail(
                key,
                format!("{count} {what}: a step has at most {MAX_PER_STEP}"),
            );
        }
    }

    /// `value` if it is finite and within `low..=high`, else a problem with `key`.
    fn number(&mut self, key: &str, value: f64, low: f64, high: f64, unit: &str) -> Option<f64> {
        if value.is_finite() && (low..=high).contains(&value) {
            Some(value)
        } else {
            self.fail(key, format!("{value} is outside {low}..{high} {unit}"));
            None
        }
    }
}

/// What a step's kind gives it.
struct Kind {
    kind: StepKind,
    target: Target,
    grade: Profile,
    derived: Vec<String>,
    settings: Vec<crate::program::Setting>,
    drive: Option<crate::program::DriveSpec>,
    coastdown: Option<crate::program::CoastdownSpec>,
    dyno: Option<crate::program::DynoStepSpec>,
    map: Option<crate::program::EfficiencyMapSpec>,
}

impl Kind {
    fn new(kind: StepKind, target: Target) -> Kind {
        Kind {
            kind,
            target,
            grade: Profile::Hold(0.0),
            derived: Vec::new(),
            settings: Vec::new(),
            drive: None,
            coastdown: None,
            dyno: None,
            map: None,
        }
    }
}

/// Step `i` (`key` = `step[i]`).
fn step(e: &mut Errors, key: &str, i: usize, raw: &RawStep, cx: &mut Context) -> Option<Step> {
    let name = raw
        .name
        .clone()
        .unwrap_or_else(|| format!("step {}", i + 1));
    let duration_s = raw
        .duration_s
        .and_then(|d| e.number(&format!("{key}.duration_s"), d, 1e-3, 1e6, "s"));
    refuse_foreign_keys(e, key, raw);
    let kind = kind(e, key, raw, duration_s, cx)?;
    let end = match kind.kind {
        StepKind::Hold | StepKind::Ramp => motion::end(e, key, raw, duration_s, &cx.ids)?,
        StepKind::Drive => End::After(
            duration_s.unwrap_or_else(|| kind.drive.as_ref().map_or(0.0, |d| d.cycle.duration_s())),
        ),
        StepKind::Set => End::After(0.0),
        StepKind::EfficiencyMap => End::After(
            kind.map
                .as_ref()
                .map_or(0.0, |m| m.points.len() as f64 * (m.settle_s + m.measure_s)),
        ),
        StepKind::DynoStep => End::After(kind.dyno.as_ref().map_or(0.0, |d| d.settle_s + d.hold_s)),
        StepKind::Coastdown => End::Done {
            timeout_s: match raw.timeout_s {
                Some(t) => e.number(&format!("{key}.timeout_s"), t, 1.0, 1e6, "s")?,
                None => COASTDOWN_TIMEOUT_S,
            },
        },
    };
    let longest_s = match end {
        End::After(d) => d,
        End::Until { timeout_s, .. } | End::Done { timeout_s } => timeout_s,
    };
    let window = (longest_s, cx.rig.period_s());
    let measures = results::measures(e, key, &raw.measure, &cx.ids, window);
    let declared: Vec<&str> = raw.measure.iter().map(|m| m.name.as_str()).collect();
    let names: Vec<&str> = measures
        .iter()
        .map(|m| m.name.as_str())
        .chain(kind.derived.iter().map(String::as_str))
        .collect();
    let mut checks = results::checks(e, key, &raw.check, &names, &declared);
    if let Some((_, rule)) = kind.drive.as_ref().and_then(|d| d.rule) {
        checks.push(crate::program::Check {
            name: format!("trace within the {rule} rule"),
            result: measures.len() + DRIVE_RESULTS.len() - 1,
            bounds: crate::program::Bounds::Fixed {
                low: 1.0,
                high: 1.0,
            },
            severity: crate::program::Severity::Fail,
        });
    }
    Some(Step {
        name,
        kind: kind.kind,
        target: kind.target,
        grade: kind.grade,
        end,
        measures,
        derived: kind.derived,
        checks,
        dyno: kind.dyno,
        map: kind.map,
        point: Vec::new(),
        on_fault: None,
        settings: kind.settings,
        drive: kind.drive,
        coastdown: kind.coastdown,
    })
}

/// The step's kind and what it gives.
fn kind(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    duration_s: Option<f64>,
    cx: &mut Context,
) -> Option<Kind> {
    Some(match raw.kind.as_str() {
        "hold" if raw.unit_torque.is_some() => Kind {
            grade: Profile::Hold(motion::held_grade(e, key, raw)?),
            ..Kind::new(StepKind::Hold, kinds::unit_torque(e, key, raw, cx.rig)?)
        },
        "hold" | "ramp" => {
            let (kind, (target, grade)) = if raw.kind == "hold" {
                (StepKind::Hold, motion::hold(e, key, raw)?)
            } else {
                (StepKind::Ramp, motion::ramp(e, key, raw, duration_s)?)
            };
            Kind {
                grade,
                ..Kind::new(kind, target)
            }
        }
        "drive" => Kind {
            drive: Some(kinds::drive(e, key, raw, cx.rig)?),
            derived: DRIVE_RESULTS.iter().map(|n| n.to_string()).collect(),
            ..Kind::new(StepKind::Drive, Target::Cycle)
        },
        "set" => Kind {
            settings: kinds::set(e, key, raw, cx.rig, &mut cx.conditions),
            ..Kind::new(StepKind::Set, Target::Previous)
        },
        "coastdown" => Kind {
            coastdown: Some(kinds::coastdown(e, key, raw, cx.rig, &cx.conditions)?),
            derived: COASTDOWN_RESULTS.iter().map(|n| n.to_string()).collect(),
            ..Kind::new(StepKind::Coastdown, Target::Coastdown)
        },
        "efficiency_map" => {
            let spec = kinds::efficiency_map(e, key, raw, cx.rig)?;
            Kind {
                derived: efficiency_map_names(&spec),
                map: Some(spec),
                ..Kind::new(StepKind::EfficiencyMap, Target::DynoStep)
            }
        }
        "dyno_step" => {
            let spec = kinds::dyno_step(e, key, raw, cx.rig)?;
            Kind {
                derived: dyno_step_names(&spec.units),
                dyno: Some(spec),
                ..Kind::new(StepKind::DynoStep, Target::DynoStep)
            }
        }
        other => {
            e.fail(
                &format!("{key}.kind"),
                format!(
                    "'{}' is not a kind of step; this build runs {KINDS}",
                    hilrig_config::quote::cut(other)
                ),
            );
            return None;
        }
    })
}

/// Keys that belong to another kind of step.
fn refuse_foreign_keys(e: &mut Errors, key: &str, raw: &RawStep) {
    let kind = raw.kind.as_str();
    let foreign = [
        (raw.cycle.is_some() && kind != "drive", "cycle", "drive"),
        (
            raw.compliance.is_some() && kind != "drive",
            "compliance",
            "drive",
        ),
        (raw.set.is_some() && kind != "set", "set", "set"),
        (
            raw.unit_torque.is_some() && kind != "hold",
            "unit_torque",
            "hold",
        ),
        (raw.points.is_some() && kind != "sweep", "points", "sweep"),
        (raw.times.is_some() && kind != "repeat", "times", "repeat"),
        (
            !raw.step.is_empty() && !matches!(kind, "sweep" | "repeat"),
            "step",
            "sweep or repeat",
        ),
        (
            raw.speed_rpm.is_some() && kind != "dyno_step",
            "speed_rpm",
            "dyno_step",
        ),
        (
            raw.settle_s.is_some() && kind != "dyno_step",
            "settle_s",
            "dyno_step",
        ),
        (
            raw.hold_s.is_some() && kind != "dyno_step",
            "hold_s",
            "dyno_step",
        ),
        (
            raw.units.is_some() && kind != "dyno_step",
            "units",
            "dyno_step",
        ),
        (
            raw.unit_pedal.is_some() && kind != "dyno_step",
            "unit_pedal",
            "dyno_step",
        ),
        (
            raw.duration_s.is_some()
                && matches!(kind, "set" | "coastdown" | "dyno_step" | "efficiency_map"),
            "duration_s",
            "hold, ramp or drive",
        ),
        (
            raw.until.is_some() && !matches!(kind, "hold"),
            "until",
            "hold",
        ),
    ];
    for (present, name, owner) in foreign {
        if present {
            e.fail(
                &format!("{key}.{name}"),
                format!("{name} belongs to a {owner} step, not to a {kind} step"),
            );
        }
    }
}
