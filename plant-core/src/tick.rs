//! The plant's computation for one tick: the driver (or a controlled stop's speed ramp), the
//! vehicle step with the shaft inputs the units' answers gave, and the commands and state that
//! step produces.
//!
//! With `[energy]` equipment the core also steps the DC circuit each tick
//! (`hilrig_model::energy`): it books the electrical power of the answers the step used, then
//! plans the next interval from the units' demand at the new commands and puts the power-flow
//! controller's limit into each command (`AxleCommand::pu_torque_limit_nm`), which reaches a
//! stand through its dyno and a virtual unit through the plant's own step.

use crate::energy::EnergyCircuit;
use anyhow::{Context, Result};
use hilrig_config::{CycleSpec, Rig};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, MAX_AXLES, MAX_UNITS, NO_SESSION, PlantEnergy, PlantState, RigState,
    dyno_mode,
};
use hilrig_model::energy::EnergySystem;
use hilrig_model::{
    AxleCoupling, AxleInput, Cycle, CycleSample, Driver, PedalProfile, Pedals, Route, Vehicle,
    VehicleState,
};
use hilrig_plan::{Directive, Drive};
use hilrig_stand::PowerUnitParams;

/// A controlled stop's speed ramp: from the speed when it began, down at a constant rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopRamp {
    /// Simulated time the stop began, s.
    pub started_time_s: f64,
    /// Vehicle speed then, m/s (≥ 0).
    pub from_speed_mps: f64,
    /// Deceleration, m/s² (> 0).
    pub decel_mps2: f64,
}

impl StopRamp {
    /// The sample the brake follows at `time_s`.
    pub fn target(&self, time_s: f64, grade: f64) -> CycleSample {
        let speed = self.from_speed_mps - self.decel_mps2 * (time_s - self.started_time_s);
        CycleSample {
            speed_mps: speed.max(0.0),
            accel_mps2: if speed > 0.0 { -self.decel_mps2 } else { 0.0 },
            grade,
        }
    }
}

/// Speed-error accumulators against the cycle, km/h.
#[derive(Clone, Copy, Debug, Default)]
pub struct ErrorAcc {
    /// Samples.
    pub count: u64,
    /// Σ|e|.
    pub sum_abs: f64,
    /// Σe².
    pub sum_sq: f64,
    /// max |e|.
    pub max_abs: f64,
}

impl ErrorAcc {
    fn add(&mut self, error_kmh: f64) {
        self.count += 1;
        self.sum_abs += error_kmh.abs();
        self.sum_sq += error_kmh * error_kmh;
        self.max_abs = self.max_abs.max(error_kmh.abs());
    }
}

/// What one tick produced: a command per axle and the vehicle's state.
#[derive(Clone, Copy, Debug)]
pub struct TickOutput {
    /// `commands[..axle_count]`: one per axle, in config order.
    pub commands: [AxleCommand; MAX_AXLES],
    /// The vehicle after the step.
    pub state: PlantState,
    /// The DC circuit after the step (rigs with `[energy]` only).
    pub energy: Option<PlantEnergy>,
}

/// Electrical power a unit drew over the interval its answer covers, W (positive drawn): what
/// it measured (`pu_electrical_power_w`, a power analyser or a simulated unit's model) or, when
/// it does not know, the estimate from its measured air-gap torque `T_s + J_u·α` and speed with
/// its power unit's efficiency `pu`. 0 without a usable answer.
fn unit_electrical_power_w(pu: &PowerUnitParams, answer: Option<&AxleFeedback>) -> f64 {
    let Some(a) = answer else { return 0.0 };
    if a.pu_electrical_power_w.is_finite() {
        return a.pu_electrical_power_w;
    }
    let torque_nm = a.shaft_torque_nm + pu.inertia_kgm2 * a.shaft_accel_radps2;
    let power_w = pu.electrical_power_w(torque_nm, a.shaft_speed_radps);
    if power_w.is_finite() { power_w } else { 0.0 }
}

/// What a tick needs from outside the computation: where the run is and what the loop counted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickContext {
    /// The tick number k (the commands carry it; units echo it).
    pub tick: u64,
    /// The rig's state, carried in the commands; units produce torque only while `Running`.
    pub rig_state: RigState,
    /// In a controlled stop: the ramp the brake follows (no torque is asked of any unit).
    pub stop: Option<StopRamp>,
    /// Periods the plant missed so far (realtime), recorded in the state.
    pub deadline_misses: u64,
    /// Late answers so far, all units, recorded in the state.
    pub late_feedback: u64,
    /// What a test plan has the driver do this tick, with the road grade
    /// ([`hilrig_plan::Sequencer::target`]): it takes the place of the cycle and of the pedal
    /// profile. `None` without a plan (or once it ended).
    pub plan: Option<Directive>,
    /// The run-time parameters from this tick on (a plan's `set`, `hilrig set`); `None`: the
    /// plan's directive's, or unchanged without one.
    pub conditions: Option<hilrig_model::Conditions>,
}

/// What the core keeps of each unit: the axle it drives and its power unit (for the electrical
/// power estimate and the DC circuit's demand).
pub(crate) struct UnitSlot {
    pub(crate) axle: usize,
    pub(crate) power_unit: PowerUnitParams,
}

/// The virtual vehicle, its driver and its cycle, stepped tick by tick.
pub struct PlantCore {
    vehicle: Vehicle,
    driver: Driver,
    cycle: Option<Cycle>,
    cycle_len_s: f64,
    pedal_profile: Option<PedalProfile>,
    dyno_modes: [u32; MAX_AXLES],
    period_s: f64,
    axle_count: usize,
    energy: Option<EnergyCircuit>,
    route: Route,
    regen_share: f64,
    units: Vec<UnitSlot>,
    /// Each axle's shaft input from the answer accepted for it (speed NaN: no measured speed;
    /// a torque-mode wheel holds its speed until the first answer).
    inputs: [AxleInput; MAX_AXLES],
    /// Each unit's electrical power from the answer accepted for it, W.
    unit_power_w: [f64; MAX_UNITS],
    /// Speed error against the cycle, over the cycle's length.
    pub errors: ErrorAcc,
}

impl PlantCore {
    /// The core of `rig`'s plant, at time 0.
    pub fn new(rig: &Rig) -> Result<Self> {
        if rig.axles.len() > MAX_AXLES || rig.units.len() > MAX_UNITS {
            anyhow::bail!("the rig has more axles or units than the schema carries");
        }
        let mut vehicle = Vehicle::new(rig.vehicle.clone(), rig.driver.initial_speed_mps)
            .context("cannot build the vehicle model")?;
        // Speed-mode dynos (the default) drive their wheel with the measured torque;
        // torque-mode dynos impose the measured speed on it and get the road's load torque.
        let mut dyno_modes = [dyno_mode::SPEED; MAX_AXLES];
        for unit in &rig.units {
            let coupling = unit.coupling();
            vehicle.set_coupling(unit.axle, coupling).with_context(|| {
                format!(
                    "{}: unit '{}': cannot run its dyno in torque mode",
                    rig.source.label, unit.id
                )
            })?;
            if coupling != AxleCoupling::ShaftTorque {
                dyno_modes[unit.axle] = dyno_mode::TORQUE;
            }
        }
        let (cycle, cycle_len_s) = match &rig.driver.cycle {
            CycleSpec::Table { cycle, .. } => (Some(cycle.clone()), cycle.duration_s()),
            CycleSpec::Coast => (None, 0.0),
        };
        let energy = match &rig.energy {
            None => None,
            Some(params) => Some(EnergyCircuit {
                system: EnergySystem::new(params.clone())
                    .map_err(|e| anyhow::anyhow!("{}: [energy]: {e}", rig.source.label))?,
                period_s: rig.period_s(),
                limited_ticks: 0,
            }),
        };
        Ok(Self {
            energy,
            vehicle,
            driver: Driver::new(rig.driver.params.clone()),
            cycle,
            cycle_len_s,
            // Open-loop pedals replace the driver when the config gives them (no cycle then).
            pedal_profile: rig.driver.pedal_profile.as_ref().map(|p| p.profile.clone()),
            dyno_modes,
            period_s: rig.period_s(),
            axle_count: rig.axles.len(),
            route: rig.route.clone(),
            regen_share: rig.driver.regen_share,
            units: rig
                .units
                .iter()
                .map(|u| UnitSlot {
                    axle: u.axle,
                    power_unit: u.power_unit().clone(),
                })
                .collect(),
            inputs: [AxleInput {
                shaft_speed_radps: f64::NAN,
                ..AxleInput::default()
            }; MAX_AXLES],
            unit_power_w: [0.0; MAX_UNITS],
            errors: ErrorAcc::default(),
        })
    }

    /// The run-time parameters in force ([`hilrig_model::Conditions`]).
    pub fn conditions(&self) -> hilrig_model::Conditions {
        self.vehicle.conditions()
    }

    /// The vehicle now.
    pub fn state(&self) -> &VehicleState {
        self.vehicle.state()
    }

    /// How the dyno of axle `axle` runs ([`dyno_mode`]).
    pub fn dyno_mode(&self, axle: usize) -> u32 {
        self.dyno_modes[axle]
    }

    /// Length of the cycle, s (0 without one).
    pub fn cycle_len_s(&self) -> f64 {
        self.cycle_len_s
    }

    /// Whether the run has a cycle (or coasts / follows open-loop pedals).
    pub fn has_cycle(&self) -> bool {
        self.cycle.is_some()
    }

    /// Whether open-loop pedals drive the run (it ends only with its duration).
    pub fn has_pedal_profile(&self) -> bool {
        self.pedal_profile.is_some()
    }

    /// The energy equipment, if the rig has any.
    pub fn energy(&self) -> Option<&EnergySystem> {
        self.energy.as_ref().map(|e| &e.system)
    }

    /// Ticks on which the power-flow controller limited any unit.
    pub fn energy_limited_ticks(&self) -> u64 {
        self.energy.as_ref().map_or(0, |e| e.limited_ticks)
    }

    /// Unit `unit`'s answer for this tick's step (`None`: no usable answer — none yet, or the
    /// unit is out). It sets the shaft input of the unit's axle: the measured shaft torque and
    /// acceleration drive a speed-mode wheel; a torque-mode wheel takes the measured speed only
    /// from an answer `on_time` (to the previous tick; otherwise NaN holds it). It also books the
    /// unit's electrical power for the DC circuit: measured, or estimated from torque and speed
    /// with its efficiency. Call it for every unit before [`PlantCore::step`]. No allocation.
    pub fn accept(&mut self, unit: usize, answer: Option<&AxleFeedback>, on_time: bool) {
        let slot = &self.units[unit];
        apply_answer(&mut self.inputs[slot.axle], answer, on_time);
        self.unit_power_w[unit] = unit_electrical_power_w(&slot.power_unit, answer);
    }

    /// One tick: pedals from the driver (in a controlled stop, `ctx.stop`'s ramp with no torque
    /// asked of any unit), one vehicle step of Δ with the accepted shaft inputs, then each
    /// axle's command. With energy equipment the DC circuit is stepped with the accepted units'
    /// electrical powers and the commands carry the next interval's torque limits. No allocation.
    pub fn step(&mut self, ctx: &TickContext) -> TickOutput {
        let TickContext {
            tick,
            rig_state,
            stop,
            deadline_misses,
            late_feedback,
            plan,
            conditions,
        } = *ctx;
        let period_s = self.period_s;
        let axle_count = self.axle_count;
        if let Some(c) = conditions.or(plan.map(|d| d.conditions))
            && c != self.vehicle.conditions()
        {
            // Checked before they got here (the plan's compiler, the control service) against
            // this vehicle's road load and the ranges, so the vehicle takes them.
            let _ = self.vehicle.set_conditions(c);
        }
        let time_s = self.vehicle.state().time_s;
        let (target, cycle_grade) = match (plan, self.cycle.as_mut()) {
            (Some(d), _) => (plan_target(&d), d.grade),
            (None, Some(c)) => {
                let s = c.sample(time_s);
                (Some(s), s.grade)
            }
            (None, None) => (None, 0.0),
        };
        let speed_mps = self.vehicle.state().speed_mps;
        // A plan's recovery brings the rig to a standstill as a controlled stop does.
        let stop = stop.or(plan.and_then(|d| d.stop).map(|s| StopRamp {
            started_time_s: s.started_time_s,
            from_speed_mps: s.from_speed_mps,
            decel_mps2: s.decel_mps2,
        }));
        let stop_target = stop.map(|ramp| ramp.target(time_s, cycle_grade));
        let pedals = match (stop_target, target, plan, self.pedal_profile.as_mut()) {
            (Some(ramp), _, _, _) => Pedals {
                accel: 0.0,
                ..self.driver.update(period_s, ramp, speed_mps)
            },
            (None, Some(t), _, _) => self.driver.update(period_s, t, speed_mps),
            (
                None,
                None,
                Some(Directive {
                    drive: Drive::Pedals { accel, brake },
                    ..
                }),
                _,
            ) => Pedals { accel, brake },
            (None, None, _, Some(profile)) => profile.sample(time_s),
            (None, None, _, None) => Pedals::default(),
        };
        let grade = self
            .route
            .grade_at(self.vehicle.state().distance_m)
            .unwrap_or(cycle_grade);
        if let Some(t) = target
            && plan.is_none()
            && time_s <= self.cycle_len_s
            && stop_target.is_none()
        {
            self.errors.add((speed_mps - t.speed_mps) * 3.6);
        }
        // Regeneration is a torque request: none in a controlled stop, all friction.
        let regen_share = if stop_target.is_some() {
            0.0
        } else {
            self.regen_share
        };
        let friction_brake = pedals.brake * (1.0 - regen_share);
        for input in self.inputs.iter_mut().take(axle_count) {
            input.brake = friction_brake;
        }
        if let Some(dyno) = plan.and_then(|d| d.dyno) {
            off_the_vehicle(&mut self.inputs[..axle_count], dyno.axles);
        }
        self.vehicle.step_on_route(
            period_s,
            &self.route,
            cycle_grade,
            &self.inputs[..axle_count],
        );

        let state = self.vehicle.state();
        let regen = pedals.brake * regen_share;
        let running = rig_state == RigState::Running;
        let rig_state = rig_state.to_wire();
        let mut commands = [AxleCommand::default(); MAX_AXLES];
        for (ai, axle) in state.axles.iter().take(axle_count).enumerate() {
            commands[ai] = AxleCommand {
                tick,
                time_s: state.time_s,
                rig_state,
                axle_index: ai as u32,
                shaft_speed_setpoint_radps: axle.shaft_speed_radps,
                shaft_accel_setpoint_radps2: axle.shaft_accel_radps2,
                pedal: pedals.accel,
                regen,
                brake: friction_brake,
                omega_radps: axle.omega_radps,
                slip: axle.slip,
                fx_n: axle.fx_n,
                fz_n: axle.fz_n,
                brake_torque_nm: axle.brake_torque_nm,
                shaft_torque_used_nm: self.inputs[ai].shaft_torque_nm,
                dyno_torque_setpoint_nm: axle.dyno_torque_setpoint_nm,
                dyno_mode: self.dyno_modes[ai],
                reserved: 0,
                pu_torque_limit_nm: f64::INFINITY,
                // The plant's ports stamp the run's on the way out.
                session_id: NO_SESSION,
            };
        }
        if let Some(dyno) = plan.and_then(|d| d.dyno) {
            step_dynos(&mut commands[..axle_count], dyno);
        }
        if let Some((unit, torque_nm)) = plan.and_then(|d| d.unit_torque) {
            ask_one_unit(&mut commands[..axle_count], &self.units, unit, torque_nm);
        }
        let energy = self.energy.as_mut().map(|circuit| {
            circuit.step(
                &self.units,
                tick,
                state.time_s,
                &self.unit_power_w,
                running,
                &mut commands,
            )
        });
        TickOutput {
            energy,
            commands,
            state: PlantState {
                tick,
                time_s: state.time_s,
                rig_state,
                axle_count: axle_count as u32,
                speed_mps: state.speed_mps,
                distance_m: state.distance_m,
                accel_mps2: state.accel_mps2,
                grade,
                pedal: pedals.accel,
                brake: pedals.brake,
                target_speed_mps: stop_target
                    .or(target)
                    .map_or(0.0, |t: CycleSample| t.speed_mps),
                deadline_misses,
                late_feedback,
            },
        }
    }
}

/// What an axle's input is this tick, from the answer the plant consumed (`None`: no usable
/// answer — none yet, or the unit is out): the measured shaft torque and acceleration drive a
/// speed-mode wheel; a torque-mode wheel takes the measured speed only from an answer to the
/// previous tick (NaN holds it).
fn apply_answer(input: &mut AxleInput, answer: Option<&AxleFeedback>, on_time: bool) {
    match answer {
        Some(a) => {
            input.shaft_torque_nm = a.shaft_torque_nm;
            input.shaft_speed_radps = if on_time {
                a.shaft_speed_radps
            } else {
                f64::NAN
            };
            input.shaft_accel_radps2 = a.shaft_accel_radps2;
        }
        None => {
            input.shaft_torque_nm = 0.0;
            input.shaft_speed_radps = f64::NAN;
            input.shaft_accel_radps2 = 0.0;
        }
    }
}

/// A plan's `dyno_step`: the stands of the axles it names track its setpoint instead of their
/// wheel's speed, their units at its pedal (the vehicle is held by its brakes meanwhile).
fn step_dynos(commands: &mut [AxleCommand], dyno: hilrig_plan::DynoSetpoint) {
    for (ai, c) in commands.iter_mut().enumerate() {
        if dyno.axles & (1 << ai) != 0 {
            c.shaft_speed_setpoint_radps = dyno.speed_radps;
            c.shaft_accel_setpoint_radps2 = 0.0;
            c.pedal = dyno.pedal;
            c.regen = 0.0;
        }
    }
}

/// A plan's hold of one unit's torque: that unit's axle gets the pedal its characteristic
/// needs for `torque_nm` at its shaft speed, every other axle none (no regeneration either).
fn ask_one_unit(commands: &mut [AxleCommand], units: &[UnitSlot], unit: usize, torque_nm: f64) {
    for c in commands.iter_mut() {
        c.pedal = 0.0;
        c.regen = 0.0;
    }
    let Some(slot) = units.get(unit) else { return };
    let Some(c) = commands.get_mut(slot.axle) else {
        return;
    };
    let envelope_nm = slot
        .power_unit
        .torque_limit_nm(c.shaft_speed_setpoint_radps);
    if envelope_nm > 0.0 {
        c.pedal = (torque_nm / envelope_nm).clamp(0.0, 1.0);
    }
}

/// A `dyno_step`'s stands do not drive their virtual wheels: their axles' shaft inputs are
/// none (the brakes hold the wheels).
fn off_the_vehicle(inputs: &mut [AxleInput], axles: u32) {
    for (ai, input) in inputs.iter_mut().enumerate() {
        if axles & (1 << ai) != 0 {
            input.shaft_torque_nm = 0.0;
            input.shaft_accel_radps2 = 0.0;
            input.shaft_speed_radps = f64::NAN;
        }
    }
}

/// The driver's target of a plan's directive: a speed to track (with the directive's grade),
/// or none when the plan holds the pedals itself.
fn plan_target(d: &Directive) -> Option<CycleSample> {
    match d.drive {
        Drive::Speed {
            speed_mps,
            accel_mps2,
        } => Some(CycleSample {
            speed_mps,
            accel_mps2,
            grade: d.grade,
        }),
        Drive::Pedals { .. } => None,
    }
}
