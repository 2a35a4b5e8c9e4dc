//! The rig file as written: serde structs that mirror the TOML one to one.
//!
//! Unknown keys are rejected everywhere (`deny_unknown_fields`): a misspelt key must not silently
//! fall back to a default on a rig that moves real machines. Every field's doc says its unit and
//! default; `README.md` carries the same reference.

use serde::Deserialize;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRig {
    /// `[rig]`: name, pacing and the plant's host.
    pub rig: RawRigSection,
    /// `[vehicle]`: mass, centre of gravity and road load.
    pub vehicle: RawVehicle,
    /// `[[axle]]`: the axles, front to rear or in any order (`x_m` places them).
    #[serde(default)]
    pub axle: Vec<RawAxle>,
    /// `[[unit]]`: the power units, each on its stand or virtual.
    #[serde(default)]
    pub unit: Vec<RawUnit>,
    /// `[[bogie]]`: load-equalising tandem bogies.
    #[serde(default)]
    pub bogie: Vec<RawBogie>,
    /// `[road]`: grade profile and friction zones along the route.
    #[serde(default)]
    pub road: RawRoad,
    /// `[driver]`: the driver model, its cycle or open-loop pedals.
    #[serde(default)]
    pub driver: RawDriver,
    /// `[run]`: when a run ends.
    #[serde(default)]
    pub run: RawRun,
    /// `[timing]`: overrun policy and real-time scheduling of the plant.
    #[serde(default)]
    pub timing: RawTiming,
    /// `[safety]`: how the plant stops the rig.
    #[serde(default)]
    pub safety: RawSafety,
    /// `[[limit]]`: warn and shutdown levels on recorded channels.
    #[serde(default)]
    pub limit: Vec<RawLimit>,
    /// `[[host]]`: the computers of a rig whose stands are not all on the plant's machine.
    #[serde(default)]
    pub host: Vec<RawHost>,
    /// `[energy]`: the energy equipment the units draw from (genset, DC link, storage, brake
    /// resistor, power-flow controller).
    pub energy: Option<RawEnergy>,
}

/// `[energy]`: the rig's energy equipment. Every unit draws from and returns to its DC link.
///
/// Either a `preset` whose values the sub-tables override key by key, or (without a preset)
/// at least `[energy.genset]` and `[energy.dc_link]` with every key. Values are in the unit
/// their key names (kW, V, mF, …); `crate::energy` turns them into the model's SI
/// [`hilrig_model::energy::EnergyParams`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEnergy {
    /// Start from a preset: `"truck_6x6"`, `"truck_6x6_hybrid"` or `"mining_dump_truck"`.
    pub preset: Option<String>,
    /// `"power_flow"` (default: the power-flow controller holds the link voltage, shares power
    /// between genset and storage, limits the units) or `"open_loop"` (no controller, for
    /// comparison: genset commanded the units' demand, storage idle, units never limited).
    pub dispatch: Option<String>,
    /// `[energy.genset]`: the diesel-generator set (required without a preset).
    pub genset: Option<RawGenset>,
    /// `[energy.dc_link]`: the DC link's capacitor bank and voltage window (required without
    /// a preset).
    pub dc_link: Option<RawDcLink>,
    /// `[energy.storage]`: a battery or supercapacitor bank on the link (optional).
    pub storage: Option<RawStorage>,
    /// `[energy.brake_resistor]`: the brake chopper and its resistor (optional).
    pub brake_resistor: Option<RawBrakeResistor>,
    /// `[energy.power_flow]`: the controller's tuning (default: the model's default tuning).
    pub power_flow: Option<RawPowerFlow>,
}

/// `[energy.genset]`: the diesel-generator set as the DC link sees it.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawGenset {
    /// Largest electrical power delivered to the DC link (engine rating × generator
    /// efficiency), kW (> 0).
    pub max_power_kw: Option<f64>,
    /// First-order lag of the delivered power behind its command, s (0..=1000; 0 = none).
    pub time_constant_s: Option<f64>,
    /// Brake-specific fuel consumption of the engine, taken as constant, g/kWh (100..=1000).
    pub bsfc_g_per_kwh: Option<f64>,
    /// Generator + rectifier efficiency, engine shaft → DC link (0 < η ≤ 1).
    pub generator_efficiency: Option<f64>,
}

/// `[energy.dc_link]`: the capacitor bank every converter hangs on, and the inverters' trip
/// voltages.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawDcLink {
    /// Capacitance, mF (a link bank is millifarads; > 0, ≤ 10⁶ mF).
    pub capacitance_mf: Option<f64>,
    /// Nominal voltage, what the power-flow controller holds, V (> min_voltage_v).
    pub nominal_voltage_v: Option<f64>,
    /// Undervoltage trip of the inverters, V (> 0).
    pub min_voltage_v: Option<f64>,
    /// Overvoltage trip of the inverters, V (> nominal_voltage_v, ≤ 100 kV).
    pub max_voltage_v: Option<f64>,
}

/// `[energy.storage]`: `kind` and that kind's keys. One flat table rather than a tagged enum, so
/// a preset's storage can be adjusted without repeating its kind, unknown keys keep their
/// position and "did you mean" in the error, and the other kind's keys get a reason of their
/// own.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawStorage {
    /// `"battery"`, `"supercap"`, or `"none"` (removes a preset's storage). Default: the
    /// preset's kind; required when there is no preset storage.
    pub kind: Option<String>,
    /// Battery: capacity, A·h (> 0).
    pub capacity_ah: Option<f64>,
    /// Battery: open-circuit voltage at SOC 0, V (> 0).
    pub ocv_empty_v: Option<f64>,
    /// Battery: open-circuit voltage at SOC 1, V (≥ ocv_empty_v).
    pub ocv_full_v: Option<f64>,
    /// Battery: internal resistance, Ω (> 0).
    pub internal_resistance_ohm: Option<f64>,
    /// Battery: lowest allowed state of charge (0 ≤ soc_min < soc_max).
    pub soc_min: Option<f64>,
    /// Battery: highest allowed state of charge (≤ 1).
    pub soc_max: Option<f64>,
    /// Battery: state of charge at the start of a run (within the window; default target_soc).
    pub initial_soc: Option<f64>,
    /// Battery: state of charge the controller steers back to (within the window).
    pub target_soc: Option<f64>,
    /// Battery: discharge power limit at the terminals, kW (> 0).
    pub max_discharge_power_kw: Option<f64>,
    /// Battery: charge power limit at the terminals, kW (> 0).
    pub max_charge_power_kw: Option<f64>,
    /// Supercapacitor: capacitance, F (> 0; a bank is farads, unlike the link's mF).
    pub capacitance_f: Option<f64>,
    /// Supercapacitor: equivalent series resistance, Ω (> 0).
    pub esr_ohm: Option<f64>,
    /// Supercapacitor: lowest allowed voltage, V (> 0).
    pub min_voltage_v: Option<f64>,
    /// Supercapacitor: rated (highest allowed) voltage, V (> min_voltage_v).
    pub max_voltage_v: Option<f64>,
    /// Supercapacitor: voltage at the start of a run, V (within the window; default
    /// target_voltage_v).
    pub initial_voltage_v: Option<f64>,
    /// Supercapacitor: voltage the controller steers back to, V (within the window).
    pub target_voltage_v: Option<f64>,
    /// Supercapacitor: power limit at the terminals, both directions, kW (> 0).
    pub max_power_kw: Option<f64>,
    /// Either kind: current limit, both directions, A (> 0).
    pub max_current_a: Option<f64>,
}

/// `[energy.brake_resistor]`: the chopper that burns what would take the link above its
/// threshold.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawBrakeResistor {
    /// `"resistor"` (default) or `"none"` (removes a preset's resistor).
    pub kind: Option<String>,
    /// Resistance, Ω (> 0).
    pub resistance_ohm: Option<f64>,
    /// Power rating (continuous, for a descent), kW (> 0).
    pub max_power_kw: Option<f64>,
    /// Link voltage above which the chopper conducts, V (between the link's nominal and
    /// maximum voltage).
    pub threshold_voltage_v: Option<f64>,
}

/// `[energy.power_flow]`: the power-flow controller's tuning.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawPowerFlow {
    /// Time constant of the link voltage's return to nominal, s (0 < τ ≤ 10; default 0.02).
    pub voltage_time_constant_s: Option<f64>,
    /// Time constant of the storage's return to its target charge, s (> 0; default 30).
    pub storage_recharge_time_constant_s: Option<f64>,
}

/// `[[host]]`: one computer of the rig and where its bridge listens for the others (Zenoh).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHost {
    /// Host name as `[rig] plant_host`, `[[unit]] host` and `hilrig bridge --host` name it.
    pub name: String,
    /// Zenoh endpoints this host's bridge listens on, e.g. `["quic/10.0.0.2:7447"]` (`tcp/` only
    /// with `[rig] insecure_link = true`); the other hosts' bridges connect to them. Nothing else
    /// is opened.
    pub listen: Vec<String>,
    /// The rig's CA certificate (PEM), which signed every host's certificate: a peer is let in
    /// only with a certificate it signed. Relative to the config file's folder.
    pub ca_certificate: Option<String>,
    /// This host's certificate (PEM), signed by the rig's CA, naming the addresses of `listen`.
    pub certificate: Option<String>,
    /// This host's private key (PEM, PKCS#8), readable by its owner only (mode 0600).
    pub private_key: Option<String>,
}

/// `[safety]`
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawSafety {
    /// Deceleration of the virtual vehicle in a controlled stop, m/s² (default 3; > 0, ≤ 15).
    pub stop_decel_mps2: Option<f64>,
    /// Longest controlled stop before torque-off, s (default 10; 0.1..=600).
    pub stop_timeout_s: Option<f64>,
    /// An implausible unit answer: `"fault"` (default: controlled stop at the first) or
    /// `"reject"` (keep the last valid answer, count it, go on).
    pub invalid_feedback: Option<String>,
    /// A unit whose answers stay missing: `"controlled_stop"` (default) or `"torque_off"`
    /// (`"warn"` is refused: a lost unit cannot be ignored).
    pub on_unit_lost: Option<String>,
}

/// `[[limit]]`: levels on one channel, each optional (at least one), in the channel's unit.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLimit {
    /// The channel, named as in the recording: `plant.speed_mps`, `plant.accel_mps2`,
    /// `axle.<axle id>.{slip, fz_n, omega_radps, shaft_speed_setpoint_radps}` or
    /// `unit.<unit id>.{shaft_torque_nm, shaft_speed_radps, shaft_accel_radps2, dyno_torque_nm,
    /// pu_torque_nm, speed_error_radps}` (required).
    pub channel: String,
    /// Warn below this.
    pub warn_low: Option<f64>,
    /// Warn above this.
    pub warn_high: Option<f64>,
    /// Shut down below this (≤ warn_low).
    pub shutdown_low: Option<f64>,
    /// Shut down above this (≥ warn_high).
    pub shutdown_high: Option<f64>,
    /// How long a shutdown level must stay crossed before the reaction, s (default 0; ≤ 60).
    pub delay_s: Option<f64>,
    /// What a shutdown does: `"warn"`, `"controlled_stop"` (default) or `"torque_off"`.
    pub reaction: Option<String>,
}

/// `[timing]`
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawTiming {
    /// `"count"` (default), `"fault_after_consecutive"` or `"fault_after_budget"`.
    pub overrun_policy: Option<String>,
    /// N for the two fault policies: consecutive ticks with a miss, or total missed periods.
    pub overrun_limit: Option<u64>,
    /// Busy-wait this long before each deadline instead of sleeping to it, µs (default 0).
    pub spin_us: Option<u64>,
    /// Lockstep: how long a waiting process polls, yielding the CPU, before it sleeps on its
    /// event, µs (default 1000; 0: always sleep).
    pub lockstep_yield_us: Option<u64>,
    /// Pin the plant's loop to this CPU.
    pub plant_cpu: Option<usize>,
    /// SCHED_FIFO priority 1..=99 for the plant's loop.
    pub plant_fifo_priority: Option<i32>,
    /// mlockall in the plant and every unit (default false).
    pub lock_memory: Option<bool>,
}

/// `[rig]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRigSection {
    /// Rig name: letters, digits, `-`, `_`; names the iceoryx2 services.
    pub name: String,
    /// `"lockstep"` (default) or `"realtime"`.
    pub mode: Option<String>,
    /// Plant tick rate, Hz (default 1000; 100..=10000).
    pub rate_hz: Option<f64>,
    /// Realtime mode: ticks a unit's answer may be missing before the rig faults (default: 50 ms of ticks, at least 50).
    pub stale_feedback_ticks: Option<u64>,
    /// Lockstep mode: how long the plant waits for a unit's answer before it faults, s (default 2).
    pub lockstep_timeout_s: Option<f64>,
    /// The `[[host]]` the plant runs on (required once any `[[unit]]` names a `host`).
    pub plant_host: Option<String>,
    /// Run the link between hosts without authentication or encryption (plain TCP; default
    /// false). Without it a rig with units on other hosts needs every `[[host]]`'s credentials.
    pub insecure_link: Option<bool>,
}

/// `road_load = { a_n, b_n_per_mps, c_n_per_mps2 }`
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct RawRoadLoad {
    /// Constant term A, N.
    pub a_n: f64,
    /// Linear term B, N/(m/s).
    pub b_n_per_mps: f64,
    /// Quadratic term C, N/(m/s)².
    pub c_n_per_mps2: f64,
}

/// `road_load_epa = { a_lbf, b_lbf_per_mph, c_lbf_per_mph2 }`: EPA target coefficients,
/// F = A + B·v + C·v², F in lbf and v in mph.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct RawRoadLoadEpa {
    /// Constant term A, lbf.
    pub a_lbf: f64,
    /// Linear term B, lbf/mph.
    pub b_lbf_per_mph: f64,
    /// Quadratic term C, lbf/mph².
    pub c_lbf_per_mph2: f64,
}

/// `road_load_wltp = { f0_n, f1_n_per_kmh, f2_n_per_kmh2 }`: WLTP road-load coefficients,
/// F = f0 + f1·v + f2·v², F in N and v in km/h.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct RawRoadLoadWltp {
    /// Constant term f0, N.
    pub f0_n: f64,
    /// Linear term f1, N/(km/h).
    pub f1_n_per_kmh: f64,
    /// Quadratic term f2, N/(km/h)².
    pub f2_n_per_kmh2: f64,
}

/// `[[bogie]]`: `axles = ["middle", "rear"]`, two neighbouring axle ids.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBogie {
    /// The ids of the two axles the bogie joins.
    pub axles: Vec<String>,
}

/// `[road]`
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawRoad {
    /// `[[distance_m, grade], ...]` (grade as rise/run) or a CSV path (relative to the config
    /// file) with a distance and a grade column. Replaces the cycle's grade.
    pub grade_profile: Option<toml::Value>,
    /// `[[road.friction]]` zones.
    #[serde(default)]
    pub friction: Vec<RawFrictionZone>,
}

/// `[[road.friction]]`: `from_m`, `to_m` and either `scale` or `surface`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFrictionZone {
    /// Route distance where the zone starts, m.
    pub from_m: f64,
    /// Route distance where the zone ends, m (> from_m).
    pub to_m: f64,
    /// Multiplies every tyre's μ inside the zone, 0..=2.
    pub scale: Option<f64>,
    /// A tyre preset name standing for the surface: each tyre's μ is scaled so its peak is the
    /// preset's peak.
    pub surface: Option<String>,
}

/// `[vehicle]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVehicle {
    /// Vehicle mass, kg.
    pub mass_kg: f64,
    /// Centre-of-gravity height, m (default 0.55).
    pub cg_height_m: Option<f64>,
    /// Drag area Cd·A, m² (default 0.65).
    pub cd_a_m2: Option<f64>,
    /// Air density, kg/m³ (default 1.2).
    pub air_density_kgpm3: Option<f64>,
    /// Rolling resistance coefficient (default 0.010).
    pub rolling_coeff: Option<f64>,
    /// Head wind, m/s (default 0).
    pub wind_mps: Option<f64>,
    /// Coastdown coefficients; when given they replace the aero and rolling terms.
    pub road_load: Option<RawRoadLoad>,
    /// Coastdown coefficients in EPA units (lbf, lbf/mph, lbf/mph²); as `road_load`.
    pub road_load_epa: Option<RawRoadLoadEpa>,
    /// WLTP road-load coefficients (N, N/(km/h), N/(km/h)²); as `road_load`.
    pub road_load_wltp: Option<RawRoadLoadWltp>,
}

/// `tyre = "preset"` or `tyre = { mu_max, slip_at_peak }` or a Magic Formula / Burckhardt table.
#[derive(Debug, Deserialize, Clone)]
#[serde(untagged)]
pub enum RawTyre {
    /// A tyre preset by name (`"dry_asphalt"`, `"ice"`, …).
    Preset(String),
    /// A curve given by its numbers.
    Table(RawTyreTable),
}

/// A tyre curve by its numbers: `{ mu_max, slip_at_peak }` (a Magic Formula through that
/// peak), Magic Formula `{ b, c, d, e }` or Burckhardt `{ c1, c2, c3 }`; no mix.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawTyreTable {
    /// Peak friction coefficient μ, dimensionless (0..=3).
    pub mu_max: Option<f64>,
    /// Slip at the peak, dimensionless (0.005..=1).
    pub slip_at_peak: Option<f64>,
    /// Magic Formula stiffness factor B.
    pub b: Option<f64>,
    /// Magic Formula shape factor C.
    pub c: Option<f64>,
    /// Magic Formula peak factor D.
    pub d: Option<f64>,
    /// Magic Formula curvature factor E.
    pub e: Option<f64>,
    /// Burckhardt c1 of μ(κ) = c1·(1 − e^(−c2·κ)) − c3·κ.
    pub c1: Option<f64>,
    /// Burckhardt c2 (see `c1`).
    pub c2: Option<f64>,
    /// Burckhardt c3 (see `c1`).
    pub c3: Option<f64>,
}

/// `[[axle]]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAxle {
    /// Axle id (service and channel names use it): letters, digits, `-`, `_`.
    pub id: String,
    /// Id of the `[[unit]]` that drives this axle; absent = undriven.
    pub unit: Option<String>,
    /// Position from the CG, forward positive, m.
    pub x_m: Option<f64>,
    /// Wheel radius, m (0.1..=2).
    pub wheel_radius_m: f64,
    /// The axle's virtual rotating inertia at the wheel (both wheels + driveline after the
    /// shaft sensor), kg·m².
    pub inertia_kgm2: f64,
    /// Shaft speed / wheel speed (default 1).
    pub gear_ratio: Option<f64>,
    /// Gear efficiency in both directions (default 0.97); the two keys below override it.
    pub gear_efficiency: Option<f64>,
    /// Gear efficiency when the unit drives the wheel (default `gear_efficiency`).
    pub gear_efficiency_drive: Option<f64>,
    /// Gear efficiency when the wheel drives the unit (default `gear_efficiency`).
    pub gear_efficiency_overrun: Option<f64>,
    /// Friction brake torque at full brake, whole axle, N·m.
    pub brake_torque_max_nm: Option<f64>,
    /// Tyre curve: a preset name or a table (default `"dry_asphalt"`).
    pub tyre: Option<RawTyre>,
    /// Tyre relaxation length, m (default 0.3).
    pub relaxation_length_m: Option<f64>,
    /// Relative suspension stiffness for 3+ axles (default 1).
    pub stiffness_rel: Option<f64>,
}

/// `[unit.dyno]`: overrides of the simulated dynamometer (defaults sized from the unit).
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawDyno {
    /// How the dyno is run: `"speed"` (default: it tracks the virtual shaft speed, the
    /// measured torque drives the virtual wheel — the thesis's method) or `"torque"` (it applies
    /// the road's load torque computed by the plant, the measured speed drives the wheel).
    pub mode: Option<String>,
    /// Dyno inertia, kg·m² (default: sized from the unit).
    pub inertia_kgm2: Option<f64>,
    /// Dyno torque limit, N·m (default: sized from the unit; above its peak torque).
    pub torque_max_nm: Option<f64>,
    /// Dyno power limit, kW (default: sized from the unit).
    pub power_max_kw: Option<f64>,
    /// Dyno torque lag, first-order time constant, s (default: the stand's).
    pub torque_time_constant_s: Option<f64>,
    /// Closed-loop bandwidth of the speed controller, rad/s (default 50).
    pub speed_bandwidth_radps: Option<f64>,
    /// Efficiency of the dyno's drive between shaft and supply, 0..1 (default 0.95): how much
    /// of what the dyno absorbs goes back to the supply in the mutual-load scheme. Used for
    /// the energy accounting only.
    pub drive_efficiency: Option<f64>,
}

/// `[unit.can]`: how a `backend = "can"` unit reaches its stand, and which DBC signals carry
/// what. The signal keys are those of [`hilrig_can::CanMapping`] (same names and meaning);
/// they are listed here rather than flattened so unknown keys stay errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCan {
    /// SocketCAN interface (`"can0"`, `"vcan0"`, …), or `"sim"`: an in-process simulated stand
    /// that speaks the same frames through an in-memory loopback.
    pub interface: String,
    /// Readings (torque, speed, mapped fault words) older than this fault the unit, s
    /// (default 0.02).
    pub reading_timeout_s: Option<f64>,
    /// `interface = "sim"` only: the simulated stand sends a malformed frame (wrong DLC,
    /// unknown id, out-of-range signal, in turn) every N of its steps, to show that bad frames
    /// are counted and never trusted.
    pub inject_bad_frames_every: Option<u64>,
    /// DBC file (relative to the config file's folder) or `"builtin:hilrig-stand"`.
    pub dbc: String,
    /// Sent: dyno speed setpoint (rad/s or rpm), forward positive.
    pub dyno_speed_setpoint: hilrig_can::SignalName,
    /// Sent: the setpoint's derivative (rad/s² or rpm/s), optional.
    pub dyno_accel_setpoint: Option<hilrig_can::SignalName>,
    /// Sent: the dyno drive's mode selector, with the three values below (DBC units).
    pub dyno_mode: hilrig_can::SignalName,
    /// Mode value for speed control, in the signal's DBC unit.
    pub dyno_mode_speed_value: f64,
    /// Mode value for torque control, in the signal's DBC unit.
    pub dyno_mode_torque_value: f64,
    /// Sent after the safe-state ramp, when given.
    pub dyno_mode_standby_value: Option<f64>,
    /// Sent: dyno torque setpoint for torque mode (N·m), optional (hilrig uses speed mode).
    pub dyno_torque_setpoint: Option<hilrig_can::SignalName>,
    /// Sent: power-unit torque request (N·m), positive = motoring.
    pub pu_torque_request: hilrig_can::SignalName,
    /// Sent: alive counters, advanced once per tick.
    #[serde(default)]
    pub alive_counters: Vec<hilrig_can::SignalName>,
    /// Sent: signals with a fixed value (enable bits), in their DBC unit.
    #[serde(default)]
    pub command_constants: Vec<hilrig_can::SignalConstant>,
    /// Received: shaft torque sensor (N·m), positive = the power unit drives.
    pub torque_sensor: hilrig_can::SignalName,
    /// Received: shaft speed (rad/s or rpm), forward positive.
    pub shaft_speed: hilrig_can::SignalName,
    /// Received: dyno torque as the drive reports it (N·m), positive = the dyno drives forward.
    pub dyno_torque: Option<hilrig_can::SignalName>,
    /// Received: dyno drive status bits (raw).
    pub dyno_status: Option<hilrig_can::SignalName>,
    /// Received: dyno drive fault bits (raw; non-zero = fault → unit fault).
    pub dyno_fault: Option<hilrig_can::SignalName>,
    /// Received: inverter fault bits (raw; non-zero = fault → unit fault).
    pub pu_fault: Option<hilrig_can::SignalName>,
}

/// `[[unit]]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawUnit {
    /// Unit id (`hilrig dyno --unit ID`, service names): letters, digits, `-`, `_`.
    pub id: String,
    /// `"sim"`: a simulated stand (power unit envelope + shaft + speed-controlled dyno);
    /// `"can"`: a stand reached over CAN (`[unit.can]`); `"virtual"`: no stand and no process,
    /// the plant steps the power unit inside its own tick (the `sim` power-unit keys apply;
    /// the dyno, CAN, process and link keys are refused).
    pub backend: String,
    /// Simulated power unit: `"envelope"` (default: torque-speed envelope, first-order lag) or
    /// `"induction"` (the thesis's 170 kW dq induction machine under rotor-flux-oriented
    /// control, stepping at 20 kHz inside the unit).
    pub model: Option<String>,
    /// Induction model: replace the speed sensor by the MRAS speed observer (default false).
    pub sensorless: Option<bool>,
    /// Induction model: magnetising inductance, H (default 0.015).
    pub magnetising_inductance_h: Option<f64>,
    /// How the unit waits for commands: `"event"` (default) or `"busy_poll"` (isolated cores).
    pub wake: Option<String>,
    /// Pin the unit's loop to this CPU.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority 1..=99 for the unit's loop.
    pub fifo_priority: Option<i32>,
    /// Peak shaft torque of the power unit, N·m (default: the model's).
    pub peak_torque_nm: Option<f64>,
    /// Maximum power, kW (default: the model's).
    pub max_power_kw: Option<f64>,
    /// Maximum shaft speed, rpm (default: the model's).
    pub max_speed_rpm: Option<f64>,
    /// Torque lag, first-order time constant, s (default: the model's; 0..=1).
    pub torque_time_constant_s: Option<f64>,
    /// Constant efficiency between shaft and supply, (0, 1] (default: the model's).
    pub efficiency: Option<f64>,
    /// Efficiency over speed and torque instead of the constant `efficiency`:
    /// `{ speeds_rpm = [...], torques_nm = [...], efficiency = [[...], ...] }`, one row per
    /// speed. Also for `backend = "can"`: the plant's estimate of a stand's DC power.
    pub efficiency_map: Option<RawEfficiencyMap>,
    /// Power-unit rotor inertia ahead of the shaft sensor, kg·m² (`backend = "sim"` and
    /// `"virtual"`).
    pub inertia_kgm2: Option<f64>,
    /// The same for `backend = "can"`, kg·m² (required there: the plant's inertia
    /// compensation uses it, and a real stand's rotor has no safe default).
    pub rotor_inertia_kgm2: Option<f64>,
    /// Largest regenerative torque, N·m (default: the model's; 0: no regeneration).
    pub regen_torque_max_nm: Option<f64>,
    /// No fresh command for this long → the unit holds its stand safe by itself, s (default 0.1).
    pub watchdog_s: Option<f64>,
    /// Deceleration of the dyno speed setpoint in the safe state, rad/s² (default 200).
    pub safe_ramp_radps2: Option<f64>,
    /// Largest plausible |measured shaft torque|: an answer beyond it is implausible
    /// (`[safety] invalid_feedback`), N·m (default 1.5 × `peak_torque_nm`; > 0). Every backend.
    pub torque_limit_nm: Option<f64>,
    /// Largest plausible |measured shaft speed|, rpm (default 1.2 × `max_speed_rpm`; > 0).
    /// Every backend.
    pub speed_limit_rpm: Option<f64>,
    /// The `[[host]]` this unit's process runs on (default: the plant's); a unit on another
    /// host reaches the plant through the two hosts' bridges.
    pub host: Option<String>,
    /// Realtime: an answer up to this many ticks older than the newest command it could answer
    /// still counts as on time (default 0; a remote unit's round trip may need 1–2).
    pub latency_budget_ticks: Option<u64>,
    /// Realtime: this unit's staleness budget, ticks (default `[rig] stale_feedback_ticks`).
    pub stale_feedback_ticks: Option<u64>,
    /// `[unit.dyno]`: the simulated dynamometer's overrides and how the dyno is run.
    #[serde(default)]
    pub dyno: RawDyno,
    /// `[unit.can]`, for `backend = "can"`.
    pub can: Option<RawCan>,
}

/// `[[unit]] efficiency_map`: η on a grid of shaft speeds (rows) and torques (columns),
/// bilinear between the points, read at |T| and |ω|.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEfficiencyMap {
    /// Shaft speeds, rpm (≥ 0, strictly increasing, at least 2).
    pub speeds_rpm: Vec<f64>,
    /// Shaft torques, N·m (≥ 0, strictly increasing, at least 2).
    pub torques_nm: Vec<f64>,
    /// One row per speed, one efficiency (0..1] per torque.
    pub efficiency: Vec<Vec<f64>>,
}

/// `[driver]`
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawDriver {
    /// `"builtin:NAME"`, a CSV path (relative to the config file), or `"coast"`.
    pub cycle: Option<String>,
    /// Open-loop pedals instead of a cycle: a CSV path (time_s, pedal, brake) or an inline
    /// table `[[time_s, pedal, brake], ...]`.
    pub pedal_profile: Option<toml::Value>,
    /// Vehicle and wheels start rolling at this speed, km/h (default 0).
    pub initial_speed_kmh: Option<f64>,
    /// Proportional gain on the speed error, pedal per m/s (default 0.5).
    pub kp_per_mps: Option<f64>,
    /// Integral gain on the speed error, pedal per m (default 0.05).
    pub ki_per_m: Option<f64>,
    /// Share of the brake pedal sent to the units as regeneration, 0..1 (default 0).
    pub regen_share: Option<f64>,
}

/// `[run]`
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    /// Stop after this much simulated time, s (default: the cycle's length).
    pub duration_s: Option<f64>,
    /// After the cycle (or, coasting, at any time) the run ends once the speed is below this, km/h.
    pub stop_below_kmh: Option<f64>,
}
