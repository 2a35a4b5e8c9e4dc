//! Every value a rig file may leave out, in one place, each with its unit and why it is what it
//! is. The resolvers (`resolve/`) use these and nothing else; other crates that need a default
//! (a report that reads a result file lacking a unit's value) import it from here instead of
//! repeating the number.
//!
//! Defaults that belong to another crate's types stay there and are named where they are used:
//! the power units' characteristics ([`hilrig_stand::PowerUnitParams::car_default`],
//! [`hilrig_stand::PowerUnitParams::thesis_170kw`]), the stand's dynamometer sizing
//! ([`hilrig_stand::StandParams::for_power_unit`]), the energy presets
//! ([`crate::ENERGY_PRESETS`]) and the power-flow controller's tuning
//! ([`hilrig_model::energy::PowerFlowParams::default_tuning`]).

/// The rig `hilrig run` uses without a config: the 2-axle AWD car on the default cycle.
pub const RIG: &str = "builtin:awd-car";

// [rig]

/// `[rig] rate_hz`, Hz: the rate the built-in rigs run at; the vehicle model sub-steps inside
/// a tick, so the rate sets how often the stands are commanded, not the model's accuracy.
pub const RATE_HZ: f64 = 1000.0;

/// `[rig] stale_feedback_ticks` is this much time of ticks, s: a budget that means the same time
/// at 1 kHz and at 10 kHz.
pub const STALE_FEEDBACK_S: f64 = 0.05;

/// The least default `[rig] stale_feedback_ticks`, ticks: at low rates 50 ms are few ticks, and
/// a budget of a handful of ticks would fault a rig on one scheduling hiccup.
pub const MIN_STALE_FEEDBACK_TICKS: u64 = 50;

/// `[rig] lockstep_timeout_s`, s: a lockstep hand-off takes microseconds, so an answer still
/// missing after two seconds comes from a process that hangs or died.
pub const LOCKSTEP_TIMEOUT_S: f64 = 2.0;

// [vehicle]

/// `[vehicle] cg_height_m`, m: a passenger car's centre of gravity.
pub const CG_HEIGHT_M: f64 = 0.55;

/// `[vehicle] cd_a_m2`, m²: a passenger car's drag area (drag coefficient × frontal area).
pub const CD_A_M2: f64 = 0.65;

/// `[vehicle] air_density_kgpm3`, kg/m³: air at sea level and about 20 °C.
pub const AIR_DENSITY_KGPM3: f64 = 1.2;

/// `[vehicle] rolling_coeff`, dimensionless: a car tyre on dry asphalt.
pub const ROLLING_COEFF: f64 = 0.010;

/// `[vehicle] wind_mps`, m/s (positive: head wind): still air.
pub const WIND_MPS: f64 = 0.0;

/// The vehicle's largest internal integration step, s: the model's own choice (its
/// documentation explains it); no key sets it.
pub const SUB_STEP_MAX_S: f64 = hilrig_model::DEFAULT_SUB_STEP_MAX_S;

// [[axle]]

/// The wheelbase the default axle positions (`[[axle]] x_m`) spread over, m, centred on the
/// centre of gravity: a placeholder for a quick rig, since positions are the vehicle's geometry
/// and real rigs give them. A single axle sits at the centre of gravity.
pub const WHEELBASE_M: f64 = 2.8;

/// `[[axle]] gear_ratio` (shaft speed / wheel speed): a unit on the wheel directly.
pub const GEAR_RATIO: f64 = 1.0;

/// `[[axle]] gear_efficiency`, 0..1: a single-stage gear; also the default of
/// `gear_efficiency_drive` and `gear_efficiency_overrun`.
pub const GEAR_EFFICIENCY: f64 = 0.97;

/// `[[axle]] brake_torque_max_nm`, N·m at the wheel: a car's friction brake on one axle.
pub const BRAKE_TORQUE_MAX_NM: f64 = 2000.0;

/// `[[axle]] tyre`: the tyre preset of a car on a dry road.
pub const TYRE_PRESET: &str = "dry_asphalt";

/// `[[axle]] relaxation_length_m`, m: a car tyre's (0.1–0.5 m).
pub const RELAXATION_LENGTH_M: f64 = 0.3;

/// `[[axle]] stiffness_rel`, dimensionless: every axle's suspension equally stiff.
pub const STIFFNESS_REL: f64 = 1.0;

// [[unit]]

/// `[[unit]] torque_limit_nm` is this many times the power unit's peak torque: the plausibility
/// limit of a measured shaft torque, with room for the overshoot of a real shaft.
pub const TORQUE_LIMIT_PER_PEAK_TORQUE: f64 = 1.5;

/// `[[unit]] speed_limit_rpm` is this many times the power unit's maximum speed: the
/// plausibility limit of a measured shaft speed.
pub const SPEED_LIMIT_PER_MAX_SPEED: f64 = 1.2;

/// `[[unit]] watchdog_s`, s: a unit without a fresh command for this long (100 ticks at 1 kHz)
/// has lost the plant and goes to its safe state.
pub const WATCHDOG_S: f64 = 0.1;

/// `[[unit]] safe_ramp_radps2`, rad/s²: how fast a dyno's speed setpoint comes down in the safe
/// state (a shaft at 1000 rad/s stops in 5 s).
pub const SAFE_RAMP_RADPS2: f64 = 200.0;

/// `[unit.dyno] drive_efficiency`, 0..1: the share of the energy a dynamometer absorbs that its
/// drive (machine and converter) returns to the supply, as the mutual-load accounting of a run
/// credits it; typical of a regenerative drive. Also what a report assumes for a unit whose
/// result lacks it.
pub const DYNO_DRIVE_EFFICIENCY: f64 = 0.95;

/// `[[unit]] latency_budget_ticks`, ticks: a local unit answers the tick that commanded it.
pub const LATENCY_BUDGET_TICKS: u64 = 0;

/// `[unit.can] reading_timeout_s`, s (at least [`READING_TIMEOUT_TICKS`] ticks): 20 readings at
/// 1 kHz, twice a 100 Hz device's period.
pub const READING_TIMEOUT_S: f64 = 0.02;

/// The default `[unit.can] reading_timeout_s` is at least this many ticks: a reading must be
/// allowed to miss one tick.
pub const READING_TIMEOUT_TICKS: f64 = 2.0;

/// The share of a dyno's torque headroom over the unit's peak torque its setpoint rate limit
/// may use (the rest is left for the speed PI): the stand crate's sizing rule, recomputed when
/// `[unit.dyno]` overrides the dyno.
pub const SETPOINT_RATE_HEADROOM_SHARE: f64 = 0.8;

// [driver]

/// `[driver] cycle`: hilrig's own built-in speed cycle.
pub const CYCLE: &str = "builtin:hilrig-default";

/// `[driver] initial_speed_kmh`, km/h: a run starts at standstill.
pub const INITIAL_SPEED_KMH: f64 = 0.0;

/// `[driver] kp_per_mps`, pedal per m/s of speed error: the driver model's proportional gain
/// (its proportional term alone asks full pedal at 2 m/s behind the cycle).
pub const DRIVER_KP_PER_MPS: f64 = 0.5;

/// `[driver] ki_per_m`, pedal per metre of integrated speed error: the driver model's integral
/// gain.
pub const DRIVER_KI_PER_M: f64 = 0.05;

/// `[driver] regen_share`, 0..1: the brake pedal goes to the friction brakes only.
pub const REGEN_SHARE: f64 = 0.0;

// [run]

/// `[run] duration_s` of a run without a cycle or pedal profile (coasting), s: ten minutes.
/// With one, the run lasts as long as it.
pub const COAST_DURATION_S: f64 = 600.0;

/// `[run] stop_below_kmh` after a cycle's or pedal profile's end, km/h: the vehicle has
/// stopped.
pub const STOP_BELOW_KMH_AFTER_CYCLE: f64 = 0.5;

/// `[run] stop_below_kmh` when coasting, km/h: coasting down, the last km/h take long.
pub const STOP_BELOW_KMH_COASTING: f64 = 1.0;

// [timing]

/// `[timing] spin_us`, µs: sleep to each deadline, no busy-wait.
pub const SPIN_US: u64 = 0;

/// `[timing] lockstep_yield_us`, µs: a lockstep hand-off takes 10–40 µs, so a waiter still
/// waiting after a millisecond waits for something slow.
pub const LOCKSTEP_YIELD_US: u64 = 1000;

/// `[timing] lock_memory`: no mlockall (it needs a memory-lock limit or privilege a plain user
/// often lacks, and a refused request is reported at start-up).
pub const LOCK_MEMORY: bool = false;

// [safety], [[limit]]

/// `[safety] stop_decel_mps2`, m/s²: a firm but ordinary braking of the virtual vehicle.
pub const STOP_DECEL_MPS2: f64 = 3.0;

/// `[safety] stop_timeout_s`, s: a controlled stop at [`STOP_DECEL_MPS2`] from 108 km/h
/// (30 m/s) takes this long; a stop still going then ends in torque-off.
pub const STOP_TIMEOUT_S: f64 = 10.0;

/// `[[limit]] delay_s`, s: a shutdown level reacts at the first sample beyond it.
pub const LIMIT_DELAY_S: f64 = 0.0;
