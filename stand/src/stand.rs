//! The stand itself: state, sub-stepping, the dyno speed controller and the mechanics.
//!
//! One sub-step (length `h ≤ sub_step_s`) does, in this order:
//! 1. setpoint: the plant's setpoint extrapolated with its derivative to the start of the
//!    sub-step, then rate-limited; the feed-forward acceleration is the rate of the limited
//!    setpoint (the commanded derivative while the limiter is not active);
//! 2. dyno torque command, by [`DynoMode`]:
//!    - speed mode: speed PI + inertia feed-forward on the dyno's encoder speed, clamped to the
//!      drive's torque/power limits, back-calculation anti-windup;
//!    - torque mode: the plant's torque setpoint, clamped to the same limits; steps 1 and the PI
//!      are bypassed but *track* (see "Bumpless mode switching" below);
//! 3. dyno torque: first-order lag (exact discretisation `1 − e^(−h/τ)`) of the command, clamped;
//! 4. power unit: request from pedal/regen through the speed characteristic; then either the
//!    envelope model (same lag, clamped to the envelope) or the induction model, which runs its
//!    own electrical steps (20 kHz by default) over the sub-step at the sub-step's starting
//!    speed and returns its mean air-gap torque (the code a [`crate::VirtualPowerUnit`] runs
//!    too, [`crate::power_unit`]; capped by [`Stand::set_pu_torque_limit_nm`] if set);
//! 5. mechanics with all torques held over the sub-step (zero-order hold, as a real drive's
//!    current loop holds its reference between updates):
//!    - rigid: `(J_pu + J_dy)·α = T_pu − T_dy − T_f`, forward Euler — exact for held torques;
//!    - compliant: two inertias and a spring-damper integrated with the implicit midpoint rule,
//!      which is A-stable (any stiffness) and conserves the spring energy exactly, so the energy
//!      books balance to round-off;
//! 6. energy bookkeeping with the sub-step's midpoint speeds: for a held torque T the work
//!    `T·ω_mid·h` equals the kinetic-energy change it causes, exactly;
//! 7. the sensor samples the true shaft torque of the sub-step.
//!
//! Everything is plain f64 arithmetic on fixed-size state: no allocation, no I/O, and the same
//! inputs give bit-identical outputs.
//!
//! # Torque mode
//!
//! In [`DynoMode::Torque`] the dyno is a torque source: the plant computes the load torque the
//! road would put on the shaft and sends it as `dyno_torque_setpoint_nm` (same sign as
//! [`StandMeasurement::dyno_torque_nm`]: positive acts against forward rotation, i.e. brakes
//! while ω > 0; it is *not* multiplied by sign(ω), so a positive setpoint at standstill turns
//! the shaft backwards). The shaft speed then results from the stand's own mechanics; on a rigid
//! stand with a constant PU torque and setpoint and both lags
//!
//! `J·ω(t) = J·ω₀ + (T_pu∞ − T_dy∞ − T_f)·t − (T_pu∞ − T_pu0)·τ_pu·(1 − e^(−t/τ_pu))
//!           + (T_dy∞ − T_dy0)·τ_dy·(1 − e^(−t/τ_dy))`,  `J = J_pu + J_dyno`,
//!
//! which `tests/torque_mode.rs` checks. A setpoint that is not finite is replaced by the last
//! finite one (initially the equilibrium torque of [`Stand::new`]).
//!
//! # Bumpless mode switching
//!
//! While in torque mode the speed loop tracks the drive: the rate-limited setpoint is held at
//! the encoder speed and the PI integrator at `I = −T_cmd − J_ff·α_enc`, with α_enc the encoder
//! acceleration over the previous sub-step — the value for which the PI, given ω* = ω and
//! α* = α_enc, would command exactly the torque the drive is applying (in a steady ramp `I` is
//! the disturbance estimate `−(T_pu − T_f)`, as after a long speed-mode run). The first
//! speed-mode sub-step therefore starts from the torque the drive had, plus only
//! `kp·(ω* − ω) + J_ff·(α* − α_enc)`: a plant that continues the shaft's motion sees no bump; one
//! that commands another speed or acceleration gets the PI's answer to that difference (the
//! setpoint slews from the actual speed at the rate limit).
//! Switching speed → torque replaces the PI output by the setpoint at once; the drive's torque
//! lag smooths that step, and the plant should send a setpoint close to the torque the drive is
//! applying (`StandMeasurement::dyno_torque_nm`) if it wants no bump.

use crate::error::StandError;
use crate::induction::InductionDiagnostics;
use crate::params::{FRICTION_SMOOTH_SPEED_RADPS, PU_FRICTION_SHARE, StandParams, clamp_unit};
use crate::power_unit::{PowerUnitCore, sanitise_torque_limit_nm};
use crate::sensor::TorqueSensor;

/// Largest setpoint magnitude accepted, rad/s; larger commands are clamped (sanitation only:
/// it keeps extrapolation and error arithmetic finite for absurd inputs).
const SETPOINT_SANITY_LIMIT_RADPS: f64 = 1e9;
/// Largest setpoint derivative accepted, rad/s² (sanitation, as above; the rate limit applies
/// afterwards).
const ACCEL_SANITY_LIMIT_RADPS2: f64 = 1e12;
/// Relative slack when dividing the tick into sub-steps, so that e.g. 1e-3 / 1e-4 gives 10
/// sub-steps and not 11 because of rounding.
const SUBSTEP_COUNT_SLACK: f64 = 1e-9;

/// How the dyno is controlled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DynoMode {
    /// Speed-controlled (the thesis's default coupling): the speed PI + inertia feed-forward
    /// imposes `shaft_speed_setpoint_radps`; `dyno_torque_setpoint_nm` is ignored.
    #[default]
    Speed,
    /// Torque-controlled: the drive applies `dyno_torque_setpoint_nm` through its limits and
    /// lag; the speed setpoint and its derivative are ignored and the speed PI tracks (see the
    /// module doc, "Bumpless mode switching").
    Torque,
}

/// What the stand is told each plant tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StandCommand {
    /// Shaft speed the dyno should impose, rad/s (virtual wheel speed × gear ratio). Speed
    /// mode only.
    pub shaft_speed_setpoint_radps: f64,
    /// Derivative of the setpoint, rad/s², used for extrapolation inside the tick and for the
    /// inertia feed-forward. Speed mode only.
    pub shaft_accel_setpoint_radps2: f64,
    /// Speed (default) or torque control of the dyno, for this tick.
    pub dyno_mode: DynoMode,
    /// Dyno torque setpoint, N·m, torque mode only. Sign as [`StandMeasurement::dyno_torque_nm`]:
    /// positive acts against forward rotation (absorbs while ω > 0). Clamped to the drive's
    /// torque/power limits, then lagged by `dyno.torque_time_constant_s`; non-finite → the last
    /// finite value.
    pub dyno_torque_setpoint_nm: f64,
    /// Accelerator 0..1 → PU torque via the speed characteristic.
    pub pedal: f64,
    /// Regenerative braking request 0..1 (ignored while `pedal > 0`).
    pub regen: f64,
}

/// Bits in [`StandMeasurement::pu_fault_bits`]: the power unit's (inverter's) latched faults,
/// as its fault word would report them (non-zero = fault). Cleared by
/// [`Stand::reset_pu_faults`].
pub mod pu_fault {
    /// Hardware overcurrent trip: `|i_s|` exceeded
    /// [`crate::induction::InductionControlParams::overcurrent_trip_a`]; the pulses are off, the
    /// current and the torque decay to zero within milliseconds (induction model only).
    pub const OVERCURRENT_TRIP: u64 = 1 << 0;
}

/// What the stand measures (the sensor side), plus bookkeeping. Signs: see
/// [`crate::params`] (positive = forward; dyno torque positive = opposing forward rotation).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StandMeasurement {
    /// Shaft speed from the dyno's encoder, rad/s (the PU-side speed equals it on a rigid shaft;
    /// see [`Stand::pu_speed_radps`] otherwise).
    pub shaft_speed_radps: f64,
    /// Sensor reading between PU and dyno, N·m, positive = PU driving (delayed, noisy,
    /// quantised as configured).
    pub shaft_torque_nm: f64,
    /// PU air-gap torque delivered, N·m.
    pub pu_torque_nm: f64,
    /// PU torque requested by pedal/regen through the speed characteristic, N·m.
    pub pu_torque_request_nm: f64,
    /// Dyno torque, N·m, positive = braking the shaft when it turns forward (absorbing).
    pub dyno_torque_nm: f64,
    /// `∫ max(0, T_dyno·ω) dt`, J: energy the dyno absorbed from the shaft (it regenerates it
    /// to the grid or burns it — count it per unit over long cycles).
    pub dyno_energy_absorbed_j: f64,
    /// `∫ max(0, −T_dyno·ω) dt`, J: energy the dyno delivered to the shaft.
    pub dyno_energy_motoring_j: f64,
    /// `∫ max(0, T_pu·ω) dt`, J: mechanical energy PU → shaft.
    pub pu_energy_motoring_j: f64,
    /// `∫ max(0, −T_pu·ω) dt`, J: mechanical energy shaft → PU.
    pub pu_energy_generating_j: f64,
    /// The power unit's latched [`pu_fault`] bits, 0 = no fault. While any is set the inverter
    /// does not switch: the unit's torque decays to zero within milliseconds and stays there,
    /// whatever the pedal asks.
    pub pu_fault_bits: u64,
}

/// The simulated stand. Create with [`Stand::new`], advance with [`Stand::step`].
#[derive(Clone, Debug)]
pub struct Stand {
    params: StandParams,

    // Mechanical state. On a rigid shaft both speeds are equal and the twist is 0.
    pu_speed_radps: f64,
    dyno_speed_radps: f64,
    twist_rad: f64,

    // Actuators. The power unit (torque, request, induction drive, its energy books) is the
    // code a virtual unit runs too.
    pu: PowerUnitCore,
    /// Symmetric cap on the PU torque request, N·m (+∞ = none): see
    /// [`Stand::set_pu_torque_limit_nm`].
    pu_torque_limit_nm: f64,
    dyno_torque_nm: f64,

    // Speed controller: integral term in N·m (= ki·∫e with anti-windup corrections) and the
    // rate-limited setpoint.
    integral_nm: f64,
    setpoint_radps: f64,
    // Torque mode: the last finite torque setpoint, N·m (dyno sign convention).
    torque_setpoint_nm: f64,
    // Encoder acceleration over the last sub-step, rad/s² (for the integrator's tracking).
    dyno_accel_radps2: f64,

    // Sensor.
    sensor: TorqueSensor,
    shaft_torque_true_nm: f64,
    shaft_torque_measured_nm: f64,

    // Bookkeeping.
    time_s: f64,
    dyno_energy_absorbed_j: f64,
    dyno_energy_motoring_j: f64,
    friction_energy_j: f64,
    damping_energy_j: f64,
}

impl Stand {
    /// A stand at `initial_speed_radps` (rad/s) in equilibrium with zero PU torque: the speed
    /// integrator and the dyno torque are preloaded with the friction at that speed, the shaft
    /// twist (if compliant) carries the PU-side friction, and the sensor's delay line holds the
    /// resulting torque. Fails if the parameters do not validate or the speed is not finite.
    pub fn new(params: StandParams, initial_speed_radps: f64) -> Result<Stand, StandError> {
        params.validate()?;
        if !initial_speed_radps.is_finite() {
            return Err(StandError::invalid(
                "initial_speed_radps",
                initial_speed_radps,
                "rad/s",
                "must be finite",
            ));
        }
        let friction_total_nm =
            params.shaft.friction_nm * (initial_speed_radps / FRICTION_SMOOTH_SPEED_RADPS).tanh();
        let friction_pu_nm = PU_FRICTION_SHARE * friction_total_nm;
        // Equilibrium: 0 = T_pu − T_dy − T_f with T_pu = 0 → T_dy = −T_f (the dyno motors to
        // hold speed); controller output u = −T_dy = T_f, all of it in the integrator.
        let dyno_limit_nm = params.dyno.torque_limit_nm(initial_speed_radps);
        let dyno_torque_nm = (-friction_total_nm).clamp(-dyno_limit_nm, dyno_limit_nm);
        // PU side: 0 = T_pu − T_f,pu − T_s → T_s = −T_f,pu.
        let shaft_torque_nm = -friction_pu_nm;
        let twist_rad = if params.is_rigid() {
            0.0
        } else {
            shaft_torque_nm / params.shaft.stiffness_nm_per_rad
        };
        let sensor = TorqueSensor::new(&params.sensor, shaft_torque_nm);
        // The observer's estimate is clamped to twice the unit's maximum speed: far outside
        // any real operating point, but it keeps a diverging estimate finite.
        let pu = PowerUnitCore::new(&params.power_unit, params.induction(), initial_speed_radps);
        Ok(Stand {
            pu,
            pu_torque_limit_nm: f64::INFINITY,
            pu_speed_radps: initial_speed_radps,
            dyno_speed_radps: initial_speed_radps,
            twist_rad,
            dyno_torque_nm,
            integral_nm: -dyno_torque_nm,
            setpoint_radps: initial_speed_radps,
            torque_setpoint_nm: dyno_torque_nm,
            dyno_accel_radps2: 0.0,
            sensor,
            shaft_torque_true_nm: shaft_torque_nm,
            shaft_torque_measured_nm: crate::sensor::quantise(
                shaft_torque_nm,
                params.sensor.quantum_nm,
            ),
            time_s: 0.0,
            dyno_energy_absorbed_j: 0.0,
            dyno_energy_motoring_j: 0.0,
            friction_energy_j: 0.0,
            damping_energy_j: 0.0,
            params,
        })
    }

    /// Advance `dt_s` seconds holding `cmd`, return the measurement at the end.
    ///
    /// Runs `ceil(dt_s/sub_step_s)` equal sub-steps. In speed mode the setpoint is
    /// extrapolated linearly inside the tick with `shaft_accel_setpoint_radps2` (so a ramp is
    /// followed without a staircase), then rate-limited; in torque mode the torque setpoint is
    /// held over the tick. `dt_s ≤ 0` or NaN leaves the state unchanged. Non-finite speed
    /// setpoints hold the current (limited) setpoint; a non-finite derivative counts as 0; a
    /// non-finite torque setpoint holds the last finite one.
    /// Cost is linear in `dt_s`: the caller bounds it (a plant tick is ≤ a few ms). No allocation.
    pub fn step(&mut self, dt_s: f64, cmd: &StandCommand) -> StandMeasurement {
        let substeps = substep_count(dt_s, self.params.sub_step_s);
        if substeps == 0 {
            return self.measurement();
        }
        let h = dt_s / substeps as f64;

        let (setpoint_start_radps, accel_radps2) = if cmd.shaft_speed_setpoint_radps.is_finite() {
            let accel = if cmd.shaft_accel_setpoint_radps2.is_finite() {
                cmd.shaft_accel_setpoint_radps2
                    .clamp(-ACCEL_SANITY_LIMIT_RADPS2, ACCEL_SANITY_LIMIT_RADPS2)
            } else {
                0.0
            };
            (
                cmd.shaft_speed_setpoint_radps
                    .clamp(-SETPOINT_SANITY_LIMIT_RADPS, SETPOINT_SANITY_LIMIT_RADPS),
                accel,
            )
        } else {
            (self.setpoint_radps, 0.0)
        };
        if cmd.dyno_torque_setpoint_nm.is_finite() {
            self.torque_setpoint_nm = cmd.dyno_torque_setpoint_nm;
        }
        let pedal = clamp_unit(cmd.pedal);
        let regen = clamp_unit(cmd.regen);

        let pu_lag = lag_factor(h, self.params.power_unit.torque_time_constant_s);
        let dyno_lag = lag_factor(h, self.params.dyno.torque_time_constant_s);

        for k in 0..substeps {
            // The controller samples speed and setpoint at the same instant, the start of the
            // sub-step (k·h after the tick started), so that in steady tracking ω(t) = ω*(t) at
            // every sampling instant, the end of the tick included.
            let target_radps = setpoint_start_radps + accel_radps2 * (k as f64 * h);
            self.substep(
                h,
                cmd.dyno_mode,
                target_radps,
                accel_radps2,
                pedal,
                regen,
                pu_lag,
                dyno_lag,
            );
        }
        self.time_s += dt_s;
        self.measurement()
    }

    /// The measurement after the last step (or the initial state), without advancing.
    pub fn measurement(&self) -> StandMeasurement {
        StandMeasurement {
            shaft_speed_radps: self.dyno_speed_radps,
            shaft_torque_nm: self.shaft_torque_measured_nm,
            pu_torque_nm: self.pu.torque_nm(),
            pu_torque_request_nm: self.pu.torque_request_nm(),
            dyno_torque_nm: self.dyno_torque_nm,
            dyno_energy_absorbed_j: self.dyno_energy_absorbed_j,
            dyno_energy_motoring_j: self.dyno_energy_motoring_j,
            pu_energy_motoring_j: self.pu.energy_motoring_j(),
            pu_energy_generating_j: self.pu.energy_generating_j(),
            pu_fault_bits: self.pu.fault_bits(),
        }
    }

    /// Fault reset of the power unit (a real inverter's acknowledge input): clears the latched
    /// [`pu_fault`] bits and lets the inverter switch again from the next electrical step. Reset
    /// a trip only once its cause is gone (the current has decayed, the request is sane): an
    /// overcurrent that persists trips again within one step. After a trip at speed, also wait
    /// until the rotor flux has died away (≈ 3·τr, 2 s for the thesis machine): the controller
    /// resumes from the flux estimate it coasted with, which is only as good as it was before
    /// the trip. No effect without faults or on the envelope model.
    pub fn reset_pu_faults(&mut self) {
        self.pu.reset_faults();
    }

    /// Cap the power unit's torque at `±limit` N·m from the next step on, until changed (the
    /// DC link's power-flow controller limits a unit its source cannot supply; see
    /// [`crate::power_unit`], "Torque limit"). Symmetric: motoring and braking alike. The
    /// envelope clamps its request and its delivered torque; the induction model its request.
    /// `None` removes the limit; negative or NaN means 0.
    pub fn set_pu_torque_limit_nm(&mut self, limit_nm: Option<f64>) {
        self.pu_torque_limit_nm = sanitise_torque_limit_nm(limit_nm);
    }

    /// The parameters the stand was built with.
    pub fn params(&self) -> &StandParams {
        &self.params
    }

    /// Simulated time since construction, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// PU rotor speed, rad/s (equals the dyno speed on a rigid shaft).
    pub fn pu_speed_radps(&self) -> f64 {
        self.pu_speed_radps
    }

    /// Dyno rotor (encoder) speed, rad/s.
    pub fn dyno_speed_radps(&self) -> f64 {
        self.dyno_speed_radps
    }

    /// The speed setpoint after extrapolation and rate limiting, rad/s: what the PI tracks (in
    /// torque mode: the encoder speed, which the setpoint tracks for a bumpless switch).
    pub fn limited_setpoint_radps(&self) -> f64 {
        self.setpoint_radps
    }

    /// True shaft torque of the last sub-step (before delay, noise and quantisation), N·m.
    pub fn shaft_torque_true_nm(&self) -> f64 {
        self.shaft_torque_true_nm
    }

    /// Shaft twist (PU angle − dyno angle), rad; 0 on a rigid shaft.
    pub fn shaft_twist_rad(&self) -> f64 {
        self.twist_rad
    }

    /// Kinetic energy of both rotors, J.
    pub fn kinetic_energy_j(&self) -> f64 {
        0.5 * self.params.power_unit.inertia_kgm2 * self.pu_speed_radps * self.pu_speed_radps
            + 0.5 * self.params.dyno.inertia_kgm2 * self.dyno_speed_radps * self.dyno_speed_radps
    }

    /// Potential energy in the shaft spring, J (0 on a rigid shaft).
    pub fn spring_energy_j(&self) -> f64 {
        0.5 * self.params.shaft.stiffness_nm_per_rad * self.twist_rad * self.twist_rad
    }

    /// Energy lost to bearing/windage friction since construction, J.
    pub fn friction_energy_j(&self) -> f64 {
        self.friction_energy_j
    }

    /// Energy lost in the shaft damper since construction, J (0 on a rigid shaft).
    pub fn damping_energy_j(&self) -> f64 {
        self.damping_energy_j
    }

    /// Electrical energy the PU drew while motoring, J: envelope model `∫ max(0, P_mech)/η dt`;
    /// induction model `∫ max(0, 1.5·Re(us·conj(is))) dt` from the machine equations.
    pub fn pu_electrical_energy_drawn_j(&self) -> f64 {
        self.pu.electrical_drawn_j()
    }

    /// Electrical energy the PU returned while generating, J: envelope model
    /// `∫ max(0, −P_mech)·η dt`; induction model `∫ max(0, −1.5·Re(us·conj(is))) dt`.
    pub fn pu_electrical_energy_returned_j(&self) -> f64 {
        self.pu.electrical_returned_j()
    }

    /// Internals of the induction unit (currents, fluxes, voltages, speed estimate, energy
    /// books); `None` for the envelope model.
    pub fn induction_diagnostics(&self) -> Option<InductionDiagnostics> {
        self.pu.induction_diagnostics()
    }

    /// Air-gap torque of the power unit right now, N·m: for the induction model the value at
    /// the end of the last electrical step (the measurement reports the sub-step's mean).
    pub fn pu_torque_now_nm(&self) -> f64 {
        self.pu.torque_now_nm()
    }

    /// One sub-step of length `h`; see the module documentation for the order of operations.
    #[allow(clippy::too_many_arguments)]
    fn substep(
        &mut self,
        h: f64,
        mode: DynoMode,
        target_radps: f64,
        accel_cmd_radps2: f64,
        pedal: f64,
        regen: f64,
        pu_lag: f64,
        dyno_lag: f64,
    ) {
        let pu = &self.params.power_unit;
        let dyno = &self.params.dyno;
        let shaft = &self.params.shaft;

        let speed_meas_radps = self.dyno_speed_radps;
        let dyno_limit_nm = dyno.torque_limit_nm(speed_meas_radps);
        let dyno_cmd_nm = match mode {
            DynoMode::Speed => {
                // 1. Rate-limited setpoint. While the limiter is inactive the feed-forward uses
                //    the plant's derivative (clamped to the limit); while it slews, the slew rate.
                let rate_limit_radps2 = dyno.setpoint_rate_limit_radps2;
                let max_delta_radps = rate_limit_radps2 * h;
                let delta_radps = target_radps - self.setpoint_radps;
                let accel_ff_radps2 = if delta_radps.abs() <= max_delta_radps {
                    self.setpoint_radps = target_radps;
                    accel_cmd_radps2.clamp(-rate_limit_radps2, rate_limit_radps2)
                } else {
                    self.setpoint_radps += max_delta_radps.copysign(delta_radps);
                    rate_limit_radps2.copysign(delta_radps)
                };

                // 2. Speed PI + inertia feed-forward. u is the torque the dyno should apply in
                //    the forward direction; the dyno torque (positive = braking) is −u.
                let error_radps = self.setpoint_radps - speed_meas_radps;
                let kp = dyno.speed_kp_nm_per_radps;
                let ki = dyno.speed_ki_nm_per_rad;
                let u_nm = kp * error_radps
                    + self.integral_nm
                    + dyno.feedforward_inertia_kgm2 * accel_ff_radps2;
                let dyno_cmd_nm = (-u_nm).clamp(-dyno_limit_nm, dyno_limit_nm);
                let u_sat_nm = -dyno_cmd_nm;
                // Back-calculation anti-windup: dI/dt = ki·e + (u_sat − u)/T_t with T_t = kp/ki
                // (the integral time); discretised, the correction factor h/T_t is capped at 1
                // (reset the integrator exactly onto the limit), which is also the rule for a
                // pure I controller.
                if ki > 0.0 {
                    let tracking_factor = if kp > 0.0 {
                        (h * ki / kp).min(1.0)
                    } else {
                        1.0
                    };
                    self.integral_nm += h * ki * error_radps + tracking_factor * (u_sat_nm - u_nm);
                }
                dyno_cmd_nm
            }
            DynoMode::Torque => {
                // 2'. The plant's torque through the same limits. The speed loop tracks the
                //     drive so that switching back to speed mode is bumpless (module doc): with
                //     ω* = ω and α* = α the PI would command exactly this torque.
                let dyno_cmd_nm = self.torque_setpoint_nm.clamp(-dyno_limit_nm, dyno_limit_nm);
                self.setpoint_radps = speed_meas_radps;
                self.integral_nm =
                    -dyno_cmd_nm - dyno.feedforward_inertia_kgm2 * self.dyno_accel_radps2;
                dyno_cmd_nm
            }
        };

        // 3. Dyno torque loop lag, clamped to the drive limits at the current speed.
        self.dyno_torque_nm += dyno_lag * (dyno_cmd_nm - self.dyno_torque_nm);
        self.dyno_torque_nm = self.dyno_torque_nm.clamp(-dyno_limit_nm, dyno_limit_nm);

        // 4. Power unit, at the sub-step's starting speed (the only one known yet).
        let t_pu = self.pu.step_torque(
            pu,
            h,
            pedal,
            regen,
            self.pu_torque_limit_nm,
            self.pu_speed_radps,
            pu_lag,
        );

        // 5. Mechanics with held torques.
        let t_dy = self.dyno_torque_nm;
        let j_pu = pu.inertia_kgm2;
        let j_dy = dyno.inertia_kgm2;
        let w_pu0 = self.pu_speed_radps;
        let w_dy0 = self.dyno_speed_radps;
        let f_pu =
            PU_FRICTION_SHARE * shaft.friction_nm * (w_pu0 / FRICTION_SMOOTH_SPEED_RADPS).tanh();
        let f_dy = (1.0 - PU_FRICTION_SHARE)
            * shaft.friction_nm
            * (w_dy0 / FRICTION_SMOOTH_SPEED_RADPS).tanh();

        let (w_pu1, w_dy1, shaft_torque_nm, damping_power_w) = if self.params.is_rigid() {
            // (J_pu + J_dy)·α = T_pu − T_dy − T_f. The sensor sits between the PU (with its
            // friction share) and the dyno: J_pu·α = T_pu − T_f,pu − T_s, hence
            // T_s = T_pu − T_f,pu − J_pu·α (docs/physics.md, "Mechanics").
            let alpha_radps2 = (t_pu - t_dy - f_pu - f_dy) / (j_pu + j_dy);
            let w1 = w_pu0 + h * alpha_radps2;
            (w1, w1, t_pu - f_pu - j_pu * alpha_radps2, 0.0)
        } else {
            // J_pu·ω̇_pu = A_pu − T_s,  J_dy·ω̇_dy = A_dy + T_s,  θ̇ = ω_pu − ω_dy = r,
            // T_s = k·θ + c·r, with A_pu = T_pu − T_f,pu and A_dy = −T_dy − T_f,dy held.
            // Implicit midpoint: r̄ = (r₀ + r₁)/2, θ̄ = θ₀ + h·r̄/2, T̄ = k·θ̄ + c·r̄,
            // r₁ = r₀ + h·(A_pu/J_pu − A_dy/J_dy) − h·(1/J_pu + 1/J_dy)·T̄. Substituting
            // r₁ = 2·r̄ − r₀ and solving for r̄:
            // r̄·(2 + h·g·(k·h/2 + c)) = 2·r₀ + h·a_rel − h·g·k·θ₀,  g = 1/J_pu + 1/J_dy.
            let k = shaft.stiffness_nm_per_rad;
            let c = shaft.damping_nm_s_per_rad;
            let a_pu = t_pu - f_pu;
            let a_dy = -t_dy - f_dy;
            let g = 1.0 / j_pu + 1.0 / j_dy;
            let r0 = w_pu0 - w_dy0;
            let a_rel = a_pu / j_pu - a_dy / j_dy;
            let r_mid = (2.0 * r0 + h * a_rel - h * g * k * self.twist_rad)
                / (2.0 + h * g * (0.5 * k * h + c));
            let twist_mid_rad = self.twist_rad + 0.5 * h * r_mid;
            let t_shaft = k * twist_mid_rad + c * r_mid;
            self.twist_rad += h * r_mid;
            (
                w_pu0 + h * (a_pu - t_shaft) / j_pu,
                w_dy0 + h * (a_dy + t_shaft) / j_dy,
                t_shaft,
                c * r_mid * r_mid,
            )
        };

        // 6. Energy books. With held torques the work T·ω_mid·h equals the kinetic-energy change
        //    J·ω_mid·Δω it causes, so the sums balance to round-off.
        let w_pu_mid = 0.5 * (w_pu0 + w_pu1);
        let w_dy_mid = 0.5 * (w_dy0 + w_dy1);
        let dyno_power_w = t_dy * w_dy_mid;
        self.pu.book(pu, h, t_pu, w_pu_mid);
        self.dyno_energy_absorbed_j += dyno_power_w.max(0.0) * h;
        self.dyno_energy_motoring_j += (-dyno_power_w).max(0.0) * h;
        self.friction_energy_j += (f_pu * w_pu_mid + f_dy * w_dy_mid) * h;
        self.damping_energy_j += damping_power_w * h;

        self.pu_speed_radps = w_pu1;
        self.dyno_speed_radps = w_dy1;
        self.dyno_accel_radps2 = (w_dy1 - w_dy0) / h;

        // 7. Sensor.
        self.shaft_torque_true_nm = shaft_torque_nm;
        self.shaft_torque_measured_nm = self.sensor.sample(shaft_torque_nm);
    }
}

/// Number of equal sub-steps for a tick of `dt_s` with at most `sub_step_s` each; 0 for
/// `dt_s ≤ 0` or NaN.
pub(crate) fn substep_count(dt_s: f64, sub_step_s: f64) -> u64 {
    if dt_s > 0.0 {
        let ratio = dt_s / sub_step_s;
        ((ratio * (1.0 - SUBSTEP_COUNT_SLACK)).ceil() as u64).max(1)
    } else {
        0
    }
}

/// Exact discretisation of a first-order lag `τ·ẏ + y = x` with x held over `h`:
/// `y₁ = y₀ + (1 − e^(−h/τ))·(x − y₀)`. τ = 0 means no lag (factor 1).
pub(crate) fn lag_factor(h: f64, time_constant_s: f64) -> f64 {
    if time_constant_s > 0.0 {
        -(-h / time_constant_s).exp_m1()
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substep_count_tolerates_rounding() {
        assert_eq!(substep_count(1e-3, 1e-4), 10);
        assert_eq!(substep_count(3e-3, 1e-4), 30);
        assert_eq!(substep_count(1.05e-4, 1e-4), 2);
        assert_eq!(substep_count(1e-5, 1e-4), 1);
        assert_eq!(substep_count(0.0, 1e-4), 0);
        assert_eq!(substep_count(-1.0, 1e-4), 0);
        assert_eq!(substep_count(f64::NAN, 1e-4), 0);
    }

    #[test]
    fn lag_factor_is_exact_first_order() {
        let a = lag_factor(1e-4, 1e-3);
        assert!((a - (1.0 - (-0.1f64).exp())).abs() < 1e-15);
        assert_eq!(lag_factor(1e-4, 0.0), 1.0);
    }

    #[test]
    fn new_stand_is_in_equilibrium() {
        let mut p = StandParams::car_default();
        p.sensor.noise_std_nm = 0.0;
        let mut stand = Stand::new(p, 200.0).unwrap();
        let cmd = StandCommand {
            shaft_speed_setpoint_radps: 200.0,
            ..Default::default()
        };
        for _ in 0..100 {
            stand.step(1e-3, &cmd);
        }
        assert!((stand.dyno_speed_radps() - 200.0).abs() < 1e-9);
    }
}
