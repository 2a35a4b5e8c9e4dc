//! `hilrig replay RUN.mcap`: re-runs a recorded rig session through the plant, without any
//! dyno process, and checks that it computes what was recorded, bit for bit.
//!
//! Why: a problem seen on the rig must be reproducible at a desk. The recording holds every
//! answer the plant consumed, tick by tick (`/axle/<axle>/feedback` with its `consumed_tick`,
//! a virtual unit's as a stand's), the config text, and every command and state the plant
//! computed from them. Replay builds the plant's own tick computation
//! ([`hilrig_plant_core::PlantCore`], the code the plant process runs) from the recorded config
//! and feeds it those answers (their shaft torque, speed and acceleration, and the electrical
//! power each unit drew, [`hilrig_plant_core::PlantCore::accept`]); every value it
//! computes must equal the recorded one exactly (floats are recorded in shortest round-trip
//! form, so equal means equal bits; a recorded `null` matches any non-finite value). The first
//! difference is reported with its tick, topic and field — where a changed model, a changed
//! build or an altered recording shows itself.
//!
//! Compared, every tick, in this order:
//! - `/plant/state`: time, speed, distance, acceleration, grade, pedals and target speed;
//! - `/plant/energy` (rigs with `[energy]` equipment): the DC circuit — time, link voltage,
//!   genset command and power, fuel power, storage power and state of charge, brake-resistor
//!   power, the units' net power and each unit's (`unit_power_w_<unit index>`, the rig's units
//!   only), the power-flow controller's motoring and generating scales, and the energy books
//!   (fuel, delivered, recuperated, stored, dissipated, unserved). Before the commands: the
//!   torque limits the commands carry come from it;
//! - `/axle/<axle>/command`, per axle: the setpoints, pedals, wheel and tyre values, torques,
//!   the dyno mode and the power unit's torque limit (`pu_torque_limit_nm`, `null` = none).
//!
//! A tick without its energy sample or command is a broken recording (an error, not a
//! difference), and so are energy samples from a rig whose config has no `[energy]`.
//!
//! A recording that does not end properly is compared as far as it is whole: a truncated file
//! (a killed logger, a half-copied file) up to the last tick that every compared topic reached
//! before the cut; a corrupt one, read with [`ReadMode::Salvage`], likewise up to the first
//! damage. [`ReplayReport::cut`] says where and why. A corrupt file read strictly is refused.
//!
//! What the plant decided from the clock and from supervision is taken from the recording as
//! input, not recomputed: whether an answer was on time (its echo is the previous tick), and
//! the rig state each command carries (a controlled stop's ramp starts where the recorded
//! status says it did).

#![warn(missing_docs)]

use hilrig_config::Rig;
use hilrig_ipc_schema::recording::{Field, Recorded, fields, topic};
use hilrig_ipc_schema::{AxleCommand, AxleFeedback, PlantEnergy, PlantState, RigState, event_kind};
use hilrig_plan::{Parameter, Sequencer};
use hilrig_plant_core::channels::channel_value;
use hilrig_plant_core::{PlantCore, StopRamp, TickContext, TickOutput};
use hilrig_report::recording::{FileEnd, ReadMode, Recording, Skipped, Table, element_column};
use std::collections::BTreeMap;
use std::path::Path;

/// Why a replay could not be done (bad input, exit 2). The message names the file and reason.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ReplayError(pub String);

/// The first value the replay computed differently from the recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    /// Plant tick.
    pub tick: u64,
    /// Recorded topic (`/axle/front/command`, `/plant/state`, `/plant/energy`).
    pub topic: String,
    /// Field (`unit_power_w_2`: element 2 of an array field).
    pub field: String,
    /// What the recording holds (NaN for a recorded `null`).
    pub recorded: f64,
    /// What the replay computed.
    pub replayed: f64,
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// Ticks replayed.
    pub ticks: u64,
    /// Values compared.
    pub values_compared: u64,
    /// The first difference; `None` when every value matched.
    pub first_difference: Option<Difference>,
    /// Where a recording that does not end properly stopped the comparison; `None` for a
    /// complete one.
    pub cut: Option<Cut>,
}

/// Where the comparison of a truncated or salvaged recording ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Cut {
    /// How the file ends ([`FileEnd::Truncated`], or [`FileEnd::Corrupt`] for a salvage).
    pub end: FileEnd,
    /// The last tick compared: every compared topic reached it before the cut.
    pub last_whole_tick: u64,
    /// Plant states read that were not compared (after that tick, or after the damage).
    pub states_not_compared: u64,
    /// What a salvage read skipped.
    pub skipped: Skipped,
}

/// The recorded fields of `T` the plant computes, in table order: every number but `inputs`
/// (what the plant takes from the clock, from supervision or as a key) and the arrays.
fn computed<T: Recorded>(inputs: &[Field<T>]) -> Vec<Field<T>> {
    let example = T::default();
    T::FIELDS
        .iter()
        .filter(|f| f.number(&example).is_some())
        .filter(|f| inputs.iter().all(|i| i.name != f.name))
        .copied()
        .collect()
}

/// The fields compared per state, per energy sample (then `unit_power_w_<i>` for each of the
/// rig's units) and per command.
struct Compared {
    state: Vec<Field<PlantState>>,
    energy: Vec<Field<PlantEnergy>>,
    command: Vec<Field<AxleCommand>>,
}

impl Compared {
    fn new() -> Compared {
        let (s, e, c) = (
            fields::PLANT_STATE,
            fields::PLANT_ENERGY,
            fields::AXLE_COMMAND,
        );
        Compared {
            state: computed(&[
                s.tick,
                s.rig_state,
                s.axle_count,
                s.deadline_misses,
                s.late_feedback,
            ]),
            energy: computed(&[e.tick]),
            command: computed(&[c.tick, c.rig_state, c.axle_index]),
        }
    }
}

/// Row index per tick of a table with a tick column.
fn rows_by(table: &Table, column: &str) -> Result<BTreeMap<u64, usize>, ReplayError> {
    let ticks = table
        .numbers(column)
        .ok_or_else(|| ReplayError(format!("{} has no '{column}' field", table.topic)))?;
    Ok(ticks
        .iter()
        .enumerate()
        .map(|(row, t)| (*t as u64, row))
        .collect())
}

fn number(table: &Table, field: &str, row: usize) -> f64 {
    table.numbers(field).map_or(f64::NAN, |v| v[row])
}

/// What the replay computed for `field` of `sample` (NaN for a field that is not a number).
fn value<T>(field: &Field<T>, sample: &T) -> f64 {
    field.number(sample).unwrap_or(f64::NAN)
}

/// Equal as recorded: the same bits, or both "no number" (the logger writes NaN and ±∞ as null).
fn same(recorded: f64, replayed: f64) -> bool {
    if recorded.is_nan() {
        !replayed.is_finite()
    } else {
        recorded.to_bits() == replayed.to_bits()
    }
}

/// The rig a recording was made with: its config text, or `config` when given (then it must
/// have the recorded config hash).
/// Every run-time parameter change the recording holds (`/rig/events` kind
/// `PARAMETER_SET`): the tick it took effect, the parameter, the new value.
fn recorded_settings(rec: &Recording) -> Vec<(u64, Parameter, f64)> {
    let Some(t) = rec.table(topic::RIG_EVENTS) else {
        return Vec::new();
    };
    let f = fields::RIG_EVENT;
    let (Some(ticks), Some(kinds), Some(values), Some(keys)) = (
        t.numbers(f.tick.name),
        t.numbers(f.kind.name),
        t.numbers(f.value.name),
        t.texts(f.channel.name),
    ) else {
        return Vec::new();
    };
    (0..t.len())
        .filter(|&i| kinds[i] == f64::from(event_kind::PARAMETER_SET))
        .filter_map(|i| Some((ticks[i] as u64, Parameter::named(&keys[i])?, values[i])))
        .collect()
}

/// The ticks at which a `[[limit]]` with reaction `controlled_stop` tripped (`/rig/events`
/// kind `LIMIT_SHUTDOWN`): where a plan's `on_fault` may have begun a recovery.
fn recorded_recoveries(rec: &Recording) -> Vec<u64> {
    let Some(t) = rec.table(topic::RIG_EVENTS) else {
        return Vec::new();
    };
    let f = fields::RIG_EVENT;
    let (Some(ticks), Some(kinds), Some(reactions)) = (
        t.numbers(f.tick.name),
        t.numbers(f.kind.name),
        t.numbers(f.reaction.name),
    ) else {
        return Vec::new();
    };
    (0..t.len())
        .filter(|&i| {
            kinds[i] == f64::from(event_kind::LIMIT_SHUTDOWN)
                && reactions[i] == f64::from(hilrig_ipc_schema::reaction::CONTROLLED_STOP)
        })
        .map(|i| ticks[i] as u64)
        .collect()
}

/// The test plan the recording's run followed (none for a run without one), checked against
/// `rig` as the plant checked it.
fn recorded_plan(rec: &Recording, rig: &Rig) -> Result<Option<Sequencer>, ReplayError> {
    let Some(text) = rec.info.plan_text.as_deref() else {
        return Ok(None);
    };
    let label = format!("{} (recorded test plan)", rec.path.display());
    hilrig_plan::compile(text, &label, rig)
        .map(|p| Some(Sequencer::new(p)))
        .map_err(|e| ReplayError(e.to_string()))
}

fn recorded_rig(rec: &Recording, config: Option<&str>) -> Result<Rig, ReplayError> {
    let path = rec.path.display();
    let rig = match config {
        Some(spec) => hilrig_config::load(spec).map_err(|e| ReplayError(e.to_string()))?,
        None => {
            let text = rec.info.config_text.as_deref().ok_or_else(|| {
                ReplayError(format!(
                    "{path}: the recording holds no config text (record with `hilrig run`, or \
                     `hilrig log --config`), or pass --config"
                ))
            })?;
            let label = format!("{path} (recorded config)");
            hilrig_config::parse(text, &label, rec.path.parent()).map_err(|e| {
                ReplayError(format!(
                    "{e}\n(the recorded config refers to files that are not here: pass --config)"
                ))
            })?
        }
    };
    if let Some(hash) = &rec.info.config_hash
        && *hash != format!("{:016x}", rig.source.hash)
    {
        return Err(ReplayError(format!(
            "{path}: recorded with config hash {hash}, but {} has {:016x}: replay needs the \
             config the run used",
            rig.source.label, rig.source.hash
        )));
    }
    Ok(rig)
}

/// Replays the recording at `path` (with the rig from `config` instead of the recorded text,
/// when given), refusing a corrupt file.
pub fn replay(path: &Path, config: Option<&str>) -> Result<ReplayReport, ReplayError> {
    replay_with(path, config, ReadMode::Strict)
}

/// Replays the recording at `path` read in `mode` ([`replay`]).
pub fn replay_with(
    path: &Path,
    config: Option<&str>,
    mode: ReadMode,
) -> Result<ReplayReport, ReplayError> {
    let rec = Recording::open_with(path, mode).map_err(|e| ReplayError(e.to_string()))?;
    let states_read = rec.table(topic::PLANT_STATE).map_or(0, |t| t.len() as u64);
    let rec = rec.into_intact_prefix();
    let rig = recorded_rig(&rec, config)?;
    let shown = path.display();
    if let Some(dropped) = &rec.dropped {
        let lost: u64 = dropped.values().sum();
        if lost > 0 {
            return Err(ReplayError(format!(
                "{shown}: the logger lost {lost} samples; a replay needs every tick"
            )));
        }
    }
    let table = |topic: &str| {
        rec.table(topic)
            .ok_or_else(|| ReplayError(format!("{shown}: no {topic} topic")))
    };
    let (state_f, cmd_f, fb_f) = (
        fields::PLANT_STATE,
        fields::AXLE_COMMAND,
        fields::AXLE_FEEDBACK,
    );
    let states = table(topic::PLANT_STATE)?;
    let state_rows = rows_by(states, state_f.tick.name)?;
    let mut commands = Vec::new();
    for axle in &rig.axles {
        let t = table(&topic::axle_command(&axle.id))?;
        commands.push((t, rows_by(t, cmd_f.tick.name)?));
    }
    let mut feedback = Vec::new();
    for unit in &rig.units {
        let t = table(&topic::axle_feedback(&rig.axles[unit.axle].id))?;
        feedback.push((t, rows_by(t, fb_f.consumed_tick.name)?));
    }
    // The DC circuit: every tick of a rig with `[energy]`, none without (the logger records the
    // topic on every rig, empty without `[energy]`).
    let label = &rig.source.label;
    let energy_topic = topic::PLANT_ENERGY;
    let energy = match (&rig.energy, rec.table(energy_topic)) {
        (Some(_), None) => {
            return Err(ReplayError(format!(
                "{shown}: no {energy_topic} topic, but {label} has [energy] equipment: replay \
                 needs the config the run used"
            )));
        }
        (Some(_), Some(t)) if t.is_empty() => {
            return Err(ReplayError(format!(
                "{shown}: {energy_topic} holds no samples, but {label} has [energy] equipment: \
                 replay needs the config the run used"
            )));
        }
        (Some(_), Some(t)) => Some((t, rows_by(t, fields::PLANT_ENERGY.tick.name)?)),
        (None, Some(t)) if !t.is_empty() => {
            return Err(ReplayError(format!(
                "{shown}: {energy_topic} holds {} samples of a DC circuit, but {label} has no \
                 [energy] equipment: replay needs the config the run used",
                t.len()
            )));
        }
        (None, _) => None,
    };
    let compared_fields = Compared::new();
    let unit_power_fields: Vec<String> = (0..rig.units.len())
        .map(|ui| element_column(fields::PLANT_ENERGY.unit_power_w.name, ui))
        .collect();
    // Where a controlled stop began: the first `stopping` status.
    let stop_at_s = rec.table(topic::RIG_STATUS).and_then(|t| {
        let status_f = fields::RIG_STATUS;
        let states = t.numbers(status_f.state.name)?;
        let times = t.numbers(status_f.time_s.name)?;
        states
            .iter()
            .position(|s| RigState::from_wire(*s as u32) == RigState::Stopping)
            .map(|row| times[row])
    });
    let Some((&last_state, _)) = state_rows.last_key_value() else {
        return Err(ReplayError(format!("{shown}: no plant state recorded")));
    };
    let whole = match rec.end {
        FileEnd::Complete => Some(last_state),
        _ => last_whole_tick(&state_rows, &commands, &feedback, energy.as_ref()),
    };
    let Some(last_tick) = whole else {
        return Err(ReplayError(format!(
            "{shown}: {}: no tick is whole before the cut",
            end_words(&rec.end)
        )));
    };
    if state_rows.range(..=last_tick).count() as u64 != last_tick + 1 {
        return Err(ReplayError(format!(
            "{shown}: the plant states are not every tick from 0 to {last_tick}"
        )));
    }
    let cut = (rec.end != FileEnd::Complete).then(|| Cut {
        end: rec.end.clone(),
        last_whole_tick: last_tick,
        states_not_compared: states_read.saturating_sub(last_tick + 1),
        skipped: rec.skipped.clone(),
    });

    let mut core = PlantCore::new(&rig).map_err(|e| ReplayError(format!("{e:#}")))?;
    let settings = recorded_settings(&rec);
    let recoveries = recorded_recoveries(&rec);
    let mut conditions = core.conditions();
    // A test plan's run: the same steps drive the duplicate, tick by tick as in the plant.
    let mut plan = recorded_plan(&rec, &rig)?;
    let mut last_answers: Vec<Option<AxleFeedback>> = vec![None; rig.units.len()];
    let mut ramp: Option<StopRamp> = None;
    let mut speed_at_stop: Option<f64> = None;
    let mut compared = 0u64;
    let note_stop_speed = |core: &PlantCore, at: &mut Option<f64>| {
        if let Some(t) = stop_at_s
            && core.state().time_s.to_bits() == t.to_bits()
        {
            *at = Some(core.state().speed_mps);
        }
    };
    note_stop_speed(&core, &mut speed_at_stop);
    for tick in 0..=last_tick {
        for (ui, (t, rows)) in feedback.iter().enumerate() {
            let answer = rows.get(&tick).map(|&row| AxleFeedback {
                tick_echo: number(t, fb_f.tick_echo.name, row) as u64,
                shaft_torque_nm: number(t, fb_f.shaft_torque_nm.name, row),
                shaft_speed_radps: number(t, fb_f.shaft_speed_radps.name, row),
                shaft_accel_radps2: number(t, fb_f.shaft_accel_radps2.name, row),
                pu_electrical_power_w: number(t, fb_f.pu_electrical_power_w.name, row),
                consumed_tick: tick,
                ..AxleFeedback::default()
            });
            let on_time = answer.is_some_and(|a| a.tick_echo + 1 == tick);
            core.accept(ui, answer.as_ref(), on_time);
            if answer.is_some() {
                last_answers[ui] = answer;
            }
        }
        let state_row = state_rows[&tick];
        let rig_state = commands
            .first()
            .and_then(|(t, rows)| rows.get(&tick).map(|&r| number(t, cmd_f.rig_state.name, r)))
            .map_or(RigState::Running, |s| RigState::from_wire(s as u32));
        if rig_state == RigState::Stopping && ramp.is_none() {
            ramp = Some(StopRamp {
                started_time_s: stop_at_s.unwrap_or(core.state().time_s),
                from_speed_mps: speed_at_stop.unwrap_or(core.state().speed_mps).max(0.0),
                decel_mps2: rig.safety.stop_decel_mps2,
            });
        }
        // The run-time parameters changed at this tick (by the plan or by `hilrig set`), as
        // the plant recorded them before its step.
        for (_, parameter, value) in settings.iter().filter(|(t, _, _)| *t == tick) {
            conditions = parameter.with(conditions, *value);
        }
        if let Some(p) = plan.as_mut() {
            p.set_conditions(conditions);
        }
        let time_s = core.state().time_s;
        let directive = plan
            .as_mut()
            .filter(|_| rig_state == RigState::Running)
            .and_then(|p| p.target(time_s));
        let out: TickOutput = core.step(&TickContext {
            tick,
            rig_state,
            stop: ramp.filter(|_| rig_state == RigState::Stopping),
            deadline_misses: number(states, state_f.deadline_misses.name, state_row) as u64,
            late_feedback: number(states, state_f.late_feedback.name, state_row) as u64,
            plan: directive,
            conditions: Some(conditions),
        });
        if let Some(p) = plan.as_mut().filter(|_| rig_state == RigState::Running) {
            let state = core.state();
            // A limit the plan answered (`on_fault`): tripped after this tick's step, as the
            // plant's stage *watch limits* saw it, before stage *plan*.
            if recoveries.contains(&tick) {
                p.fault(state.time_s, state.speed_mps);
            }
            p.observe(state.time_s, |c| {
                channel_value(c, state, |ui| last_answers.get(ui).copied().flatten())
            });
        }
        note_stop_speed(&core, &mut speed_at_stop);
        let differ = |topic: String, field: &str, recorded: f64, replayed: f64| {
            (!same(recorded, replayed)).then(|| Difference {
                tick,
                topic,
                field: field.to_string(),
                recorded,
                replayed,
            })
        };
        let found = |compared: u64, d: Difference| ReplayReport {
            ticks: tick + 1,
            values_compared: compared,
            first_difference: Some(d),
            cut: cut.clone(),
        };
        for field in &compared_fields.state {
            compared += 1;
            if let Some(d) = differ(
                states.topic.clone(),
                field.name,
                number(states, field.name, state_row),
                value(field, &out.state),
            ) {
                return Ok(found(compared, d));
            }
        }
        if let Some((t, rows)) = &energy {
            let Some(&row) = rows.get(&tick) else {
                return Err(ReplayError(format!(
                    "{shown}: {} has no sample for tick {tick}",
                    t.topic
                )));
            };
            let Some(e) = &out.energy else {
                return Err(ReplayError(format!(
                    "{label}: the plant computed no DC circuit for tick {tick} although the rig \
                     has [energy] equipment"
                )));
            };
            let values = compared_fields
                .energy
                .iter()
                .map(|f| (f.name, value(f, e)))
                .chain(
                    unit_power_fields
                        .iter()
                        .zip(e.unit_power_w)
                        .map(|(f, w)| (f.as_str(), w)),
                );
            for (field, replayed) in values {
                compared += 1;
                if let Some(d) = differ(t.topic.clone(), field, number(t, field, row), replayed) {
                    return Ok(found(compared, d));
                }
            }
        }
        for (ai, (t, rows)) in commands.iter().enumerate() {
            let Some(&row) = rows.get(&tick) else {
                return Err(ReplayError(format!(
                    "{shown}: {} has no command for tick {tick}",
                    t.topic
                )));
            };
            for field in &compared_fields.command {
                compared += 1;
                if let Some(d) = differ(
                    t.topic.clone(),
                    field.name,
                    number(t, field.name, row),
                    value(field, &out.commands[ai]),
                ) {
                    return Ok(found(compared, d));
                }
            }
        }
    }
    Ok(ReplayReport {
        ticks: last_tick + 1,
        values_compared: compared,
        first_difference: None,
        cut,
    })
}

/// Rows by tick of one recorded topic.
type Rows<'a> = (&'a Table, BTreeMap<u64, usize>);

/// The last tick that the plant states, every command, every unit's answers and the energy
/// samples all reached: in a file cut short (or cut at its first damage) the topics end at
/// different ticks, and a tick before this one has everything the plant had.
fn last_whole_tick(
    states: &BTreeMap<u64, usize>,
    commands: &[Rows<'_>],
    feedback: &[Rows<'_>],
    energy: Option<&Rows<'_>>,
) -> Option<u64> {
    let last = |rows: &BTreeMap<u64, usize>| rows.last_key_value().map(|(&t, _)| t);
    let mut whole = last(states)?;
    for (_, rows) in commands.iter().chain(feedback).chain(energy) {
        whole = whole.min(last(rows)?);
    }
    Some(whole)
}

/// How a file that did not end properly ended, in a few words.
fn end_words(end: &FileEnd) -> String {
    match end {
        FileEnd::Complete => "complete".to_string(),
        FileEnd::Truncated { at_byte, .. } => format!("truncated at byte {at_byte}"),
        FileEnd::Corrupt(d) => format!("corrupt from byte {}", d.at_byte),
    }
}

#[cfg(test)]
mod tests;
