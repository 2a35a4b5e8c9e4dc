//! Parameters of the simulated stand, their defaults and their validation.
//!
//! Sign conventions used throughout the crate (one fixed frame, positive = the shaft's forward
//! direction of rotation):
//! - speeds are signed, rad/s;
//! - the power unit's torque is positive when it drives the shaft forward;
//! - the dyno torque is positive when it acts *against* forward rotation, so that for ω > 0 a
//!   positive dyno torque brakes (absorbs). The rigid equation of motion is then
//!   `(J_pu + J_dyno)·dω/dt = T_pu − T_dyno − T_friction` (docs/physics.md, "Mechanics").
//!
//! Why the defaults are what they are is written next to [`PowerUnitParams::car_default`],
//! [`DynoParams::sized_for`] and [`DynoParams::tune_speed_loop`].

use crate::efficiency::EfficiencyMap;
use crate::error::StandError;
use crate::induction::InductionParams;

/// Speed below which regenerative torque fades out, rad/s.
///
/// Regen torque opposes rotation; at standstill it has no direction. A hard `sign(ω)` would
/// chatter around ω = 0, so the request is multiplied by `tanh(ω / REGEN_FADE_SPEED_RADPS)`:
/// 1 − 4·10⁻⁵ at 5·this speed, exactly 1.0 in f64 above ≈ 19·this speed. Real inverters also
/// blend regen out near standstill.
pub const REGEN_FADE_SPEED_RADPS: f64 = 1.0;

/// Speed scale of the smooth sign used for bearing/windage friction, rad/s.
///
/// `T_f = friction_nm · tanh(ω / FRICTION_SMOOTH_SPEED_RADPS)`. Near standstill this acts like a
/// viscous damper of slope `friction_nm / FRICTION_SMOOTH_SPEED_RADPS`; [`StandParams::validate`]
/// checks that the explicit sub-step stays stable for that slope.
pub const FRICTION_SMOOTH_SPEED_RADPS: f64 = 0.5;

/// Share of [`ShaftParams::friction_nm`] that acts on the power-unit side of the torque sensor (-).
///
/// Half the bearings are in the motor, half in the dyno; only the PU share is seen by the sensor,
/// which is why at constant speed the sensor reads `T_pu − PU_FRICTION_SHARE·T_f`.
pub const PU_FRICTION_SHARE: f64 = 0.5;

/// Fraction of the rated maximum speed over which the PU torque fades linearly to zero (-).
pub const PU_SPEED_FADE_FRACTION: f64 = 0.05;

/// Largest supported sensor delay, in internal sub-steps (the delay line is a fixed array).
pub const MAX_SENSOR_DELAY_STEPS: usize = 64;

/// Default closed-loop bandwidth of the dyno speed loop, rad/s (double real pole, see
/// [`DynoParams::tune_speed_loop`]).
pub const DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS: f64 = 50.0;

/// Power unit (traction motor + its controller) as seen from the shaft: torque-speed envelope,
/// first-order torque response, efficiency.
#[derive(Clone, Debug, PartialEq)]
pub struct PowerUnitParams {
    /// Torque of the constant-torque region up to the base speed `ω_b = P_max/T_peak`, N·m (> 0).
    pub peak_torque_nm: f64,
    /// Power of the constant-power region above base speed, W (> 0):
    /// `T_max(ω) = min(T_peak, P_max/|ω|)`.
    pub max_power_w: f64,
    /// Rated maximum speed, rad/s (> 0); torque fades linearly to 0 over the last 5 % up to it
    /// and is 0 beyond.
    pub max_speed_radps: f64,
    /// First-order lag of the delivered (air-gap) torque behind the request, s (≥ 0; 0 = none).
    pub torque_time_constant_s: f64,
    /// Constant electrical↔mechanical efficiency (0 < η ≤ 1). Motoring: `P_el = P_mech/η`;
    /// generating: `P_el = P_mech·η`. Only affects the electrical energy bookkeeping.
    pub efficiency: f64,
    /// Efficiency over torque and speed; when given it replaces `efficiency` everywhere
    /// ([`PowerUnitParams::efficiency_at`]).
    pub efficiency_map: Option<EfficiencyMap>,
    /// Rotor inertia ahead of the shaft sensor, kg·m² (> 0).
    pub inertia_kgm2: f64,
    /// Braking (generating) torque magnitude at `regen = 1`, N·m (≥ 0); also limited by the
    /// power envelope `P_max/|ω|`.
    pub regen_torque_max_nm: f64,
}

impl PowerUnitParams {
    /// A car traction motor in the 120 kW class (one axle of a mid-size EV).
    ///
    /// - 300 N·m peak, 120 kW → base speed 400 rad/s (3820 rpm), a typical 1:3.5 field-weakening
    ///   range up to 1400 rad/s (13 370 rpm, ≈ 180 km/h with a 9:1 reduction and 0.33 m wheels).
    /// - 5 ms torque lag: inverter current loop (≈ 1 ms) plus the torque-request path.
    /// - η = 0.92: a representative mean over a drive cycle for motor + inverter.
    /// - 0.05 kg·m²: rotor of a permanent-magnet machine of this size.
    /// - 250 N·m regen: slightly below the motoring peak, as battery charge limits usually impose.
    pub fn car_default() -> PowerUnitParams {
        PowerUnitParams {
            peak_torque_nm: 300.0,
            max_power_w: 120e3,
            max_speed_radps: 1400.0,
            torque_time_constant_s: 5e-3,
            efficiency: 0.92,
            efficiency_map: None,
            inertia_kgm2: 0.05,
            regen_torque_max_nm: 250.0,
        }
    }

    /// The speed characteristic of the thesis's 170 kW induction unit (used by
    /// [`StandParams::thesis_induction`] to map the pedal to a torque request, and for the
    /// rotor inertia).
    ///
    /// - Base speed = synchronous speed at 43 Hz with 3 pole pairs, 90.06 rad/s (860 rpm);
    ///   peak torque = 170 kW / 90.06 rad/s = 1888 N·m.
    /// - Maximum speed 190 rad/s (1814 rpm): constant power holds to 180.5 rad/s (where the 5 %
    ///   fade starts), i.e. a 1:2 field-weakening range. Beyond ≈ 2.1× base speed the machine's
    ///   breakdown torque under the 433 V limit falls below `P/ω` (steady-state calculation with
    ///   σLs = 1.125 mH), so a wider range would not be honoured by the machine.
    /// - Regeneration up to the full peak torque (the machine is symmetric).
    /// - 3 kg·m² rotor: a 6-pole 170 kW machine of ≈ 1 t.
    /// - `torque_time_constant_s` and `efficiency` are not used by the induction model (its
    ///   response and losses come from the machine equations); they describe an envelope stand
    ///   approximating it (≈ 3 ms response, η ≈ 0.94).
    pub fn thesis_170kw() -> PowerUnitParams {
        let base_radps = 2.0 * std::f64::consts::PI * 43.0 / 3.0;
        PowerUnitParams {
            peak_torque_nm: 170e3 / base_radps,
            max_power_w: 170e3,
            max_speed_radps: 190.0,
            torque_time_constant_s: 3e-3,
            efficiency: 0.94,
            efficiency_map: None,
            inertia_kgm2: 3.0,
            regen_torque_max_nm: 170e3 / base_radps,
        }
    }

    /// Base speed `ω_b = P_max / T_peak`, rad/s: end of the constant-torque region.
    pub fn base_speed_radps(&self) -> f64 {
        self.max_power_w / self.peak_torque_nm
    }

    /// Linear fade over the last [`PU_SPEED_FADE_FRACTION`] of the maximum speed (1 below it,
    /// 0 at and beyond `max_speed_radps`).
    fn speed_fade(&self, speed_radps: f64) -> f64 {
        let fade_width_radps = PU_SPEED_FADE_FRACTION * self.max_speed_radps;
        ((self.max_speed_radps - speed_radps.abs()) / fade_width_radps).clamp(0.0, 1.0)
    }

    /// The motor's speed characteristic: largest motoring torque magnitude at `speed_radps`, N·m.
    ///
    /// `T_max(ω) = min(T_peak, P_max/|ω|) · fade(|ω|)` (thesis: pedal → torque through the speed
    /// characteristic). Symmetric in ω; ≥ 0; finite at ω = 0 (= `T_peak`).
    pub fn torque_limit_nm(&self, speed_radps: f64) -> f64 {
        let speed_abs_radps = speed_radps.abs();
        // P/|ω| ≥ T_peak below base speed, so min() gives the constant-torque region there;
        // at ω = 0 the division yields +inf and min() picks T_peak.
        let envelope_nm = self.peak_torque_nm.min(self.max_power_w / speed_abs_radps);
        envelope_nm * self.speed_fade(speed_radps)
    }

    /// Largest regenerative torque magnitude at `speed_radps`, N·m:
    /// `min(regen_torque_max, P_max/|ω|)` (no fade: braking is allowed up to and above the
    /// maximum speed). The standstill fade is applied in [`Self::torque_request_nm`].
    pub fn regen_limit_nm(&self, speed_radps: f64) -> f64 {
        self.regen_torque_max_nm
            .min(self.max_power_w / speed_radps.abs())
    }

    /// Torque request from pedal and regen, N·m (positive drives the shaft forward).
    ///
    /// - `pedal` ∈ [0, 1] → `p·T_max(ω)` (forward, whatever the direction of rotation).
    /// - `regen` ∈ [0, 1] → `−regen·min(regen_torque_max, P_max/|ω|)·tanh(ω/ω_f)`: opposing
    ///   rotation, faded out below [`REGEN_FADE_SPEED_RADPS`].
    /// - If both are > 0 the pedal wins (regen is ignored). Inputs are clamped to [0, 1];
    ///   NaN counts as 0.
    pub fn torque_request_nm(&self, pedal: f64, regen: f64, speed_radps: f64) -> f64 {
        let pedal = clamp_unit(pedal);
        let regen = clamp_unit(regen);
        if pedal > 0.0 {
            pedal * self.torque_limit_nm(speed_radps)
        } else if regen > 0.0 {
            -regen
                * self.regen_limit_nm(speed_radps)
                * (speed_radps / REGEN_FADE_SPEED_RADPS).tanh()
        } else {
            0.0
        }
    }

    /// The efficiency at `torque_nm` and `speed_radps` (0 < η ≤ 1): the map's if there is one,
    /// else the constant `efficiency`. No allocation.
    pub fn efficiency_at(&self, torque_nm: f64, speed_radps: f64) -> f64 {
        match &self.efficiency_map {
            Some(map) => map.at(torque_nm, speed_radps),
            None => self.efficiency,
        }
    }

    /// Electrical power at the unit's DC terminals for a torque at a speed, by the envelope's
    /// efficiency there ([`Self::efficiency_at`]), W (positive = drawn from the DC link):
    /// `P_m = T·ω`; motoring (`P_m ≥ 0`) `P_el = P_m/η`, generating `P_el = P_m·η` (less
    /// returned than converted). The plant uses it for the electrical demand of a unit it only
    /// knows by its torque and speed (a physical stand, or a request before it is delivered).
    pub fn electrical_power_w(&self, torque_nm: f64, speed_radps: f64) -> f64 {
        let mechanical_w = torque_nm * speed_radps;
        let eta = self.efficiency_at(torque_nm, speed_radps);
        if mechanical_w >= 0.0 {
            mechanical_w / eta
        } else {
            mechanical_w * eta
        }
    }

    /// Check every parameter (names are paths inside [`StandParams`], `power_unit.…`).
    pub fn validate(&self) -> Result<(), StandError> {
        positive("power_unit.peak_torque_nm", self.peak_torque_nm, "N·m")?;
        positive("power_unit.max_power_w", self.max_power_w, "W")?;
        positive("power_unit.max_speed_radps", self.max_speed_radps, "rad/s")?;
        non_negative(
            "power_unit.torque_time_constant_s",
            self.torque_time_constant_s,
            "s",
        )?;
        if !(self.efficiency > 0.0 && self.efficiency <= 1.0) {
            return Err(StandError::invalid(
                "power_unit.efficiency",
                self.efficiency,
                "-",
                "must be in (0, 1]: P_el = P_mech/η when motoring",
            ));
        }
        positive("power_unit.inertia_kgm2", self.inertia_kgm2, "kg·m²")?;
        non_negative(
            "power_unit.regen_torque_max_nm",
            self.regen_torque_max_nm,
            "N·m",
        )?;
        Ok(())
    }

    /// Largest delivered torque magnitude the inverter allows at `speed_radps`, N·m: the larger
    /// of the motoring and regenerative envelopes. The lagged torque is clamped to it so that the
    /// delivered torque respects the envelope even while speed moves faster than the lag.
    pub fn delivered_torque_limit_nm(&self, speed_radps: f64) -> f64 {
        self.torque_limit_nm(speed_radps)
            .max(self.regen_limit_nm(speed_radps))
    }
}

/// `x` clamped to [0, 1]; NaN → 0 (a lost pedal signal must not produce torque).
pub(crate) fn clamp_unit(x: f64) -> f64 {
    if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) }
}

/// The dynamometer: inertia, torque/power limits, torque-loop lag and its speed controller.
#[derive(Clone, Debug, PartialEq)]
pub struct DynoParams {
    /// Dyno rotor inertia (after the torque sensor), kg·m² (> 0).
    pub inertia_kgm2: f64,
    /// Torque limit of the drive, N·m (> 0), either direction.
    pub torque_max_nm: f64,
    /// Power limit of the drive, W (> 0): `|T_dyno| ≤ P_max/|ω|`, either direction.
    pub power_max_w: f64,
    /// First-order lag of the drive's torque loop, s (≥ 0; 0 = none).
    pub torque_time_constant_s: f64,
    /// Proportional gain of the speed PI, N·m per rad/s (≥ 0).
    ///
    /// Speed PI: the accelerating torque the dyno applies to the shaft is
    /// `u = kp·e + ki·∫e + J_ff·dω*/dt` with `e = ω* − ω`; the dyno torque command (positive =
    /// braking) is `−u`, clamped. Tune with [`DynoParams::tune_speed_loop`]: a double closed-loop
    /// pole at ω_n on the combined inertia J gives `kp = 2·J·ω_n`, `ki = J·ω_n²`
    /// (defaults: ω_n = 50 rad/s).
    pub speed_kp_nm_per_radps: f64,
    /// Integral gain of the speed PI, N·m per rad of accumulated speed error (≥ 0). Anti-windup
    /// by back-calculation with tracking time `kp/ki`.
    pub speed_ki_nm_per_rad: f64,
    /// Inertia used for the acceleration feed-forward, kg·m² (≥ 0). Normally `J_dyno + J_pu`:
    /// the controller must accelerate the stand's own inertia (thesis §2.1.1: do not add a
    /// flywheel for slip tests).
    pub feedforward_inertia_kgm2: f64,
    /// Rate limit applied to the speed setpoint, rad/s² (> 0). Also limits the feed-forward
    /// acceleration.
    pub setpoint_rate_limit_radps2: f64,
}

impl DynoParams {
    /// A dyno sized for `pu`, with the speed loop tuned for the combined inertia.
    ///
    /// - Torque limit 2·T_peak: after absorbing the full PU torque the dyno keeps T_peak of
    ///   headroom to accelerate/decelerate the stand.
    /// - Power limit 1.5·P_max: the dyno can overpower the PU at every speed (its `P/|ω|` is
    ///   above the PU's at all speeds), so speed control is never lost to the unit under test.
    /// - 0.2 kg·m², 1 ms torque loop: an asynchronous load machine of a 200 kW e-motor dyno.
    /// - Speed loop: [`Self::tune_speed_loop`] at [`DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS`] for
    ///   `J_dyno + J_pu`.
    /// - Setpoint rate limit `0.8·(T_max − T_peak)/(J_dyno + J_pu)`: the acceleration the dyno
    ///   can still impose against the full PU torque, with 20 % left for the PI correction
    ///   (960 rad/s² for the car default).
    pub fn sized_for(pu: &PowerUnitParams) -> DynoParams {
        let inertia_kgm2 = 0.2;
        let torque_max_nm = 2.0 * pu.peak_torque_nm;
        let total_inertia_kgm2 = inertia_kgm2 + pu.inertia_kgm2;
        let mut dyno = DynoParams {
            inertia_kgm2,
            torque_max_nm,
            power_max_w: 1.5 * pu.max_power_w,
            torque_time_constant_s: 1e-3,
            speed_kp_nm_per_radps: 0.0,
            speed_ki_nm_per_rad: 0.0,
            feedforward_inertia_kgm2: 0.0,
            setpoint_rate_limit_radps2: 0.8 * (torque_max_nm - pu.peak_torque_nm)
                / total_inertia_kgm2,
        };
        dyno.tune_speed_loop(total_inertia_kgm2, DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS);
        dyno
    }

    /// Set the PI gains and the feed-forward inertia for a closed loop with a double real pole
    /// at `bandwidth_radps` on `total_inertia_kgm2` (normally `J_dyno + J_pu`).
    ///
    /// Derivation (rigid stand, torque lag neglected, PU torque as a disturbance):
    /// `J·s·ω = kp·(ω* − ω) + (ki/s)·(ω* − ω) + J_ff·s·ω* + T_dist`, characteristic polynomial
    /// `J·s² + kp·s + ki`. Matching `J·(s + ω_n)²` gives `kp = 2·J·ω_n`, `ki = J·ω_n²`
    /// (ζ = 1, no overshoot from the PI itself). With `J_ff = J` the setpoint-to-speed transfer
    /// is 1 apart from the torque lag, so ramps are tracked without lag error.
    /// Keep ω_n well below `1/torque_time_constant_s` (1000 rad/s for the default drive): at
    /// ω_n = 50 rad/s the crossover is ≈ 2·ω_n = 100 rad/s and the lag costs ≈ 6° of phase.
    /// The peak speed dip after a torque step ΔT is `ΔT/(e·J·ω_n)` (step response of
    /// `s/(J·(s+ω_n)²)`), e.g. 300 N·m on 0.25 kg·m² at 50 rad/s → 8.8 rad/s.
    pub fn tune_speed_loop(&mut self, total_inertia_kgm2: f64, bandwidth_radps: f64) {
        self.speed_kp_nm_per_radps = 2.0 * total_inertia_kgm2 * bandwidth_radps;
        self.speed_ki_nm_per_rad = total_inertia_kgm2 * bandwidth_radps * bandwidth_radps;
        self.feedforward_inertia_kgm2 = total_inertia_kgm2;
    }

    /// Torque magnitude the drive can deliver at `speed_radps`, N·m:
    /// `min(T_max, P_max/|ω|)` (= `T_max` at standstill).
    pub fn torque_limit_nm(&self, speed_radps: f64) -> f64 {
        self.torque_max_nm.min(self.power_max_w / speed_radps.abs())
    }
}

/// Coupling between power unit and dyno, and the bearing/windage losses.
#[derive(Clone, Debug, PartialEq)]
pub struct ShaftParams {
    /// Torsional stiffness, N·m/rad (≥ 0). 0 = rigid coupling (thesis assumption): one speed
    /// for both machines. Otherwise two inertias joined by a spring-damper; the sensor reads the
    /// spring + damper torque.
    pub stiffness_nm_per_rad: f64,
    /// Torsional damping, N·m·s/rad (≥ 0). Ignored when `stiffness_nm_per_rad == 0`.
    pub damping_nm_s_per_rad: f64,
    /// Bearing/windage loss torque magnitude, N·m (≥ 0), applied with a smooth sign
    /// (`tanh(ω/FRICTION_SMOOTH_SPEED_RADPS)`) and split [`PU_FRICTION_SHARE`] : rest between
    /// the PU side and the dyno side of the sensor.
    pub friction_nm: f64,
}

/// The in-line torque sensor between PU and dyno.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorParams {
    /// Standard deviation of additive noise, N·m (≥ 0; 0 = none). Approximately Gaussian
    /// (Irwin–Hall sum of 12 uniforms, bounded at ±6σ) from a seeded xorshift64*.
    pub noise_std_nm: f64,
    /// Quantisation step of the reading, N·m (≥ 0; 0 = none). Applied after the noise, as an
    /// ADC would.
    pub quantum_nm: f64,
    /// Transport/filter delay in internal sub-steps (≤ [`MAX_SENSOR_DELAY_STEPS`]).
    pub delay_steps: usize,
    /// Seed of the noise generator. Same seed + same inputs → bit-identical readings.
    pub seed: u64,
}

/// Which model produces the power unit's torque.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum PowerUnitModel {
    /// Torque-speed envelope with a first-order lag ([`PowerUnitParams`]): fast, and all a
    /// plant-side test needs.
    #[default]
    Envelope,
    /// A dq induction machine under rotor-flux-oriented control, stepped at its own electrical
    /// rate inside each sub-step ([`crate::induction`]). The pedal still maps to a torque
    /// request through [`PowerUnitParams::torque_request_nm`] (at the speed the controller
    /// knows: encoder or MRAS estimate); `power_unit.inertia_kgm2` is the rotor inertia;
    /// `torque_time_constant_s` and `efficiency` are not used (the machine equations give both).
    Induction(Box<InductionParams>),
}

/// Everything that defines one simulated stand.
#[derive(Clone, Debug, PartialEq)]
pub struct StandParams {
    /// The unit under test: its speed characteristic (pedal → torque request), limits and rotor
    /// inertia — for every [`PowerUnitModel`].
    pub power_unit: PowerUnitParams,
    /// How the unit's torque is produced: [`PowerUnitModel::Envelope`] (default) or
    /// [`PowerUnitModel::Induction`].
    pub power_unit_model: PowerUnitModel,
    /// The load machine and its speed controller.
    pub dyno: DynoParams,
    /// Coupling and losses.
    pub shaft: ShaftParams,
    /// The torque sensor between PU and dyno.
    pub sensor: SensorParams,
    /// Internal integration step, s (> 0); `step(dt)` runs `ceil(dt/sub_step_s)` equal
    /// sub-steps. Default 1e-4 (10 kHz): 10× the dyno torque-loop bandwidth, and the
    /// controller's explicit update stays far inside its stability bound.
    pub sub_step_s: f64,
}

impl StandParams {
    /// A plausible car traction stand: [`PowerUnitParams::car_default`] on a dyno from
    /// [`DynoParams::sized_for`], rigid shaft with 1.5 N·m losses, and a sensor with 0.05 N·m
    /// noise, 0.01 N·m resolution and 0.5 ms delay (5 sub-steps; a 500 N·m flange sensor of
    /// 0.05 % class with its filter).
    ///
    /// Resulting speed loop: J = 0.25 kg·m², kp = 25 N·m/(rad/s), ki = 625 N·m/rad,
    /// J_ff = 0.25 kg·m², rate limit 960 rad/s², dyno 600 N·m / 180 kW.
    pub fn car_default() -> StandParams {
        StandParams::for_power_unit(PowerUnitParams::car_default())
    }

    /// A stand for an arbitrary power unit, sized and tuned by the rules of
    /// [`DynoParams::sized_for`]; shaft, sensor and sub-step as in [`Self::car_default`].
    pub fn for_power_unit(power_unit: PowerUnitParams) -> StandParams {
        let dyno = DynoParams::sized_for(&power_unit);
        StandParams {
            power_unit,
            power_unit_model: PowerUnitModel::Envelope,
            dyno,
            shaft: ShaftParams {
                stiffness_nm_per_rad: 0.0,
                damping_nm_s_per_rad: 0.0,
                friction_nm: 1.5,
            },
            sensor: SensorParams {
                noise_std_nm: 0.05,
                quantum_nm: 0.01,
                delay_steps: 5,
                seed: 0x5EED_5EED_5EED_5EED,
            },
            sub_step_s: 1e-4,
        }
    }

    /// The thesis's stand: the 170 kW induction unit ([`InductionParams::thesis_170kw`], encoder
    /// speed feedback; switch `speed_feedback` to [`crate::induction::SpeedFeedback::Mras`] for
    /// the sensorless drive) on a dyno sized for it.
    ///
    /// - Speed characteristic and 3 kg·m² rotor: [`PowerUnitParams::thesis_170kw`].
    /// - Dyno: 4 kg·m² (a 250 kW load machine), 2·T_peak = 3775 N·m, 1.5·P = 255 kW, 2 ms torque
    ///   loop (larger machine than the car dyno); speed loop at 50 rad/s on 7 kg·m²
    ///   (kp = 700 N·m/(rad/s), ki = 17 500 N·m/rad); rate limit `0.8·T_peak/J` = 216 rad/s².
    /// - Bearings/windage 10 N·m; sensor 5 kN·m class: 0.5 N·m noise, 0.1 N·m resolution,
    ///   0.5 ms delay.
    pub fn thesis_induction() -> StandParams {
        let power_unit = PowerUnitParams::thesis_170kw();
        let mut p = StandParams::for_power_unit(power_unit);
        p.power_unit_model = PowerUnitModel::Induction(Box::new(InductionParams::thesis_170kw()));
        let pu = &p.power_unit;
        p.dyno.inertia_kgm2 = 4.0;
        p.dyno.torque_max_nm = 2.0 * pu.peak_torque_nm;
        p.dyno.power_max_w = 1.5 * pu.max_power_w;
        p.dyno.torque_time_constant_s = 2e-3;
        let total_inertia_kgm2 = p.dyno.inertia_kgm2 + pu.inertia_kgm2;
        p.dyno
            .tune_speed_loop(total_inertia_kgm2, DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS);
        p.dyno.setpoint_rate_limit_radps2 =
            0.8 * (p.dyno.torque_max_nm - pu.peak_torque_nm) / total_inertia_kgm2;
        p.shaft.friction_nm = 10.0;
        p.sensor.noise_std_nm = 0.5;
        p.sensor.quantum_nm = 0.1;
        p
    }

    /// The induction parameters if that model is selected.
    pub fn induction(&self) -> Option<&InductionParams> {
        match &self.power_unit_model {
            PowerUnitModel::Envelope => None,
            PowerUnitModel::Induction(p) => Some(p),
        }
    }

    /// Whether the shaft is modelled as rigid (one speed) or as a spring-damper.
    pub fn is_rigid(&self) -> bool {
        self.shaft.stiffness_nm_per_rad == 0.0
    }

    /// Check every parameter; the error names the parameter, value, unit and the reason.
    ///
    /// Besides ranges it checks the explicit parts of the sub-step for stability: the friction
    /// smooth-sign slope and the proportional speed gain (`gain·sub_step/J ≤ 0.5`, well inside
    /// the explicit-Euler bound of 2).
    pub fn validate(&self) -> Result<(), StandError> {
        let pu = &self.power_unit;
        let dy = &self.dyno;
        let sh = &self.shaft;
        let se = &self.sensor;

        pu.validate()?;

        positive("dyno.inertia_kgm2", dy.inertia_kgm2, "kg·m²")?;
        positive("dyno.torque_max_nm", dy.torque_max_nm, "N·m")?;
        positive("dyno.power_max_w", dy.power_max_w, "W")?;
        non_negative(
            "dyno.torque_time_constant_s",
            dy.torque_time_constant_s,
            "s",
        )?;
        non_negative(
            "dyno.speed_kp_nm_per_radps",
            dy.speed_kp_nm_per_radps,
            "N·m/(rad/s)",
        )?;
        non_negative(
            "dyno.speed_ki_nm_per_rad",
            dy.speed_ki_nm_per_rad,
            "N·m/rad",
        )?;
        if dy.speed_kp_nm_per_radps == 0.0 && dy.speed_ki_nm_per_rad == 0.0 {
            return Err(StandError::invalid(
                "dyno.speed_kp_nm_per_radps",
                0.0,
                "N·m/(rad/s)",
                "kp and ki are both 0: the dyno would not control speed at all",
            ));
        }
        non_negative(
            "dyno.feedforward_inertia_kgm2",
            dy.feedforward_inertia_kgm2,
            "kg·m²",
        )?;
        positive(
            "dyno.setpoint_rate_limit_radps2",
            dy.setpoint_rate_limit_radps2,
            "rad/s²",
        )?;

        non_negative(
            "shaft.stiffness_nm_per_rad",
            sh.stiffness_nm_per_rad,
            "N·m/rad",
        )?;
        non_negative(
            "shaft.damping_nm_s_per_rad",
            sh.damping_nm_s_per_rad,
            "N·m·s/rad",
        )?;
        non_negative("shaft.friction_nm", sh.friction_nm, "N·m")?;

        non_negative("sensor.noise_std_nm", se.noise_std_nm, "N·m")?;
        non_negative("sensor.quantum_nm", se.quantum_nm, "N·m")?;
        if se.delay_steps > MAX_SENSOR_DELAY_STEPS {
            return Err(StandError::invalid(
                "sensor.delay_steps",
                se.delay_steps as f64,
                "sub-steps",
                format!("must be ≤ {MAX_SENSOR_DELAY_STEPS}: the delay line is a fixed array"),
            ));
        }

        if let Some(ind) = self.induction() {
            ind.validate()?;
        }

        positive("sub_step_s", self.sub_step_s, "s")?;
        if self.sub_step_s > 1e-2 {
            return Err(StandError::invalid(
                "sub_step_s",
                self.sub_step_s,
                "s",
                "must be ≤ 0.01 s: the stand's dynamics (torque lags of ms) need a fine step",
            ));
        }

        // Explicit-update stability checks. The side with the smallest inertia is the one that
        // rings first: in the compliant model each machine sees its own friction share and the
        // dyno alone sees the speed controller at frequencies above the shaft mode.
        let h = self.sub_step_s;
        let (j_friction_kgm2, j_control_kgm2) = if self.is_rigid() {
            let j = pu.inertia_kgm2 + dy.inertia_kgm2;
            (j, j)
        } else {
            (pu.inertia_kgm2.min(dy.inertia_kgm2), dy.inertia_kgm2)
        };
        let friction_slope = sh.friction_nm / FRICTION_SMOOTH_SPEED_RADPS;
        if friction_slope * h / j_friction_kgm2 > 0.5 {
            return Err(StandError::invalid(
                "shaft.friction_nm",
                sh.friction_nm,
                "N·m",
                format!(
                    "friction / {FRICTION_SMOOTH_SPEED_RADPS} rad/s · sub_step_s / J = {:.3} > 0.5: \
                     the smooth-sign friction would make the explicit sub-step unstable near \
                     standstill; reduce sub_step_s",
                    friction_slope * h / j_friction_kgm2
                ),
            ));
        }
        if dy.speed_kp_nm_per_radps * h / j_control_kgm2 > 0.5 {
            return Err(StandError::invalid(
                "dyno.speed_kp_nm_per_radps",
                dy.speed_kp_nm_per_radps,
                "N·m/(rad/s)",
                format!(
                    "kp · sub_step_s / J = {:.3} > 0.5: the discrete speed loop would ring or \
                     diverge; reduce kp or sub_step_s",
                    dy.speed_kp_nm_per_radps * h / j_control_kgm2
                ),
            ));
        }
        Ok(())
    }
}

pub(crate) fn positive(
    parameter: &'static str,
    value: f64,
    unit: &'static str,
) -> Result<(), StandError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(StandError::invalid(
            parameter,
            value,
            unit,
            "must be finite and > 0",
        ))
    }
}

pub(crate) fn non_negative(
    parameter: &'static str,
    value: f64,
    unit: &'static str,
) -> Result<(), StandError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(StandError::invalid(
            parameter,
            value,
            unit,
            "must be finite and ≥ 0",
        ))
    }
}
