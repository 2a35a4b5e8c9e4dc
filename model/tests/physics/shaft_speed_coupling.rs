//! ShaftSpeed coupling (the dyno in torque mode) against the ideal vehicle.
//!
//! The ideal is the same car in ShaftTorque coupling with the unit's rotor in its inertia
//! (`unit_inertia_kgm2`) and driven directly by the unit torque T_u: what a perfect rig
//! reproduces. The rigs simulated here run the plant's loop with the stand first: over tick k
//! the stand applies the command computed from the model state at t_k and the unit torque
//! T_u(t_k); the model then steps over the same tick with what the stand measured at its end.
//!
//! Stands: [`RigidStand`] is the ideal stand of the derivation in the `vehicle` module doc
//! (`(J_u + J_d)·α = T_u − T_d`, torques held over the tick, integrated exactly); the real
//! [`hilrig_stand::Stand`] adds the drive's 1 ms torque lag, its limits and its sensor (its
//! bearing friction is set to 0 here: in torque mode it would act as extra road load, a known
//! bias that is not the coupling's error).
//!
//! Measured numbers are printed (`cargo test -p hilrig-model --test shaft_speed_coupling --
//! --nocapture`) and summarised in the assertions' comments.

use crate::common;

use hilrig_model::{AxleCoupling, AxleInput, GRAVITY_MPS2, Road, RoadLoad, Vehicle, VehicleParams};
use hilrig_stand::{DynoMode, Stand, StandCommand, StandParams};

const DT_S: f64 = 1e-3;
/// Rotor of the car's unit (config `[[unit]] inertia_kgm2`), kg·m².
const UNIT_INERTIA_KGM2: f64 = 0.05;
/// The car dyno's rotor (`DynoParams::sized_for`), kg·m².
const DYNO_INERTIA_KGM2: f64 = 0.2;

/// The example car with the unit's rotor on every axle, gear efficiency `eta` and `tyre`.
fn car(eta: f64, tyre: &str) -> VehicleParams {
    let mut p = common::car_with_tyre(tyre);
    for a in &mut p.axles {
        a.unit_inertia_kgm2 = UNIT_INERTIA_KGM2;
        a.gear_efficiency_drive = eta;
        a.gear_efficiency_overrun = eta;
    }
    p
}

fn shaft_speed_vehicle(p: VehicleParams, initial_speed_mps: f64) -> Vehicle {
    let n = p.axles.len();
    let mut v = Vehicle::new(p, initial_speed_mps).unwrap();
    for i in 0..n {
        v.set_coupling(
            i,
            AxleCoupling::ShaftSpeed {
                dyno_inertia_kgm2: DYNO_INERTIA_KGM2,
            },
        )
        .unwrap();
    }
    v
}

/// The loop ratio ρ = −(J/G² − J_d)/(J_u + J_d) of the module doc for axle 0 (lossless gear).
fn loop_ratio(p: &VehicleParams) -> f64 {
    let a = &p.axles[0];
    -(a.inertia_kgm2 / (a.gear_ratio * a.gear_ratio) - DYNO_INERTIA_KGM2)
        / (UNIT_INERTIA_KGM2 + DYNO_INERTIA_KGM2)
}

/// The ideal rigid stand: `(J_u + J_d)·dω/dt = T_u − T_d` with both torques held over the tick
/// (exact), and its energy books with the tick's mean speed (exact for held torques).
#[derive(Default)]
struct RigidStand {
    speed_radps: f64,
    unit_work_j: f64,
    /// work the dyno did on the shaft, J (−∫T_d·ω dt)
    dyno_work_j: f64,
}

impl RigidStand {
    fn inertia_kgm2() -> f64 {
        UNIT_INERTIA_KGM2 + DYNO_INERTIA_KGM2
    }
    fn step(&mut self, dt_s: f64, unit_torque_nm: f64, dyno_torque_nm: f64) {
        let w0 = self.speed_radps;
        self.speed_radps += dt_s * (unit_torque_nm - dyno_torque_nm) / Self::inertia_kgm2();
        let w_mean = 0.5 * (w0 + self.speed_radps);
        self.unit_work_j += unit_torque_nm * w_mean * dt_s;
        self.dyno_work_j -= dyno_torque_nm * w_mean * dt_s;
    }
    fn kinetic_energy_j(&self) -> f64 {
        0.5 * Self::inertia_kgm2() * self.speed_radps * self.speed_radps
    }
}

/// Per tick: body speed (m/s) and wheel speed of axle 0 (rad/s) at the tick's end.
#[derive(Default)]
struct Trace {
    speed_mps: Vec<f64>,
    wheel_radps: Vec<f64>,
}

impl Trace {
    fn push(&mut self, v: &Vehicle) {
        self.speed_mps.push(v.state().speed_mps);
        self.wheel_radps.push(v.state().axles[0].omega_radps);
    }
    /// (max |Δv| m/s, max |Δω| rad/s) against `other`.
    fn error_against(&self, other: &Trace) -> (f64, f64) {
        assert_eq!(self.speed_mps.len(), other.speed_mps.len());
        let max_diff = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        (
            max_diff(&self.speed_mps, &other.speed_mps),
            max_diff(&self.wheel_radps, &other.wheel_radps),
        )
    }
}

/// Unit torque per axle (N·m) and brake demand (0..1) at time t.
type Program = fn(f64) -> (f64, f64);
/// Pedal (0..1) and brake demand (0..1) at time t, for the real stand's power unit.
type PedalProgram = fn(f64) -> (f64, f64);

fn ticks(duration_s: f64) -> usize {
    (duration_s / DT_S).round() as usize
}

/// The ideal vehicle driven by the unit torque directly.
fn run_ideal(p: VehicleParams, program: Program, duration_s: f64) -> Trace {
    let n = p.axles.len();
    let mut v = Vehicle::new(p, 0.0).unwrap();
    let mut trace = Trace::default();
    for k in 0..ticks(duration_s) {
        let (torque_nm, brake) = program(k as f64 * DT_S);
        let input = AxleInput {
            shaft_torque_nm: torque_nm,
            brake,
            ..Default::default()
        };
        v.step(DT_S, Road::default(), &vec![input; n]);
        trace.push(&v);
    }
    trace
}

/// What a ShaftSpeed run on rigid stands leaves for the energy check.
struct RigidRun {
    trace: Trace,
    vehicle: Vehicle,
    stands: Vec<RigidStand>,
    /// Σ_k |T*_k − T*_(k−1)|·|ω_s,k|·Δt over all axles, J (the energy bound's sum)
    setpoint_change_energy_j: f64,
}

/// ShaftSpeed coupling on ideal rigid stands.
fn run_shaft_speed_rigid(p: VehicleParams, program: Program, duration_s: f64) -> RigidRun {
    let n = p.axles.len();
    let v0_mps = 0.0;
    let mut v = shaft_speed_vehicle(p, v0_mps);
    let mut stands: Vec<RigidStand> = (0..n).map(|_| RigidStand::default()).collect();
    let mut inputs = vec![AxleInput::default(); n];
    let mut previous_setpoint_nm = vec![0.0; n];
    let mut setpoint_change_energy_j = 0.0;
    let mut trace = Trace::default();
    for k in 0..ticks(duration_s) {
        let (torque_nm, brake) = program(k as f64 * DT_S);
        for (i, stand) in stands.iter_mut().enumerate() {
            let setpoint_nm = v.state().axles[i].dyno_torque_setpoint_nm;
            stand.step(DT_S, torque_nm, setpoint_nm);
            setpoint_change_energy_j +=
                (setpoint_nm - previous_setpoint_nm[i]).abs() * stand.speed_radps.abs() * DT_S;
            previous_setpoint_nm[i] = setpoint_nm;
            inputs[i].shaft_speed_radps = stand.speed_radps;
            inputs[i].brake = brake;
        }
        v.step(DT_S, Road::default(), &inputs);
        trace.push(&v);
    }
    RigidRun {
        trace,
        vehicle: v,
        stands,
        setpoint_change_energy_j,
    }
}

/// Launch, part load, regenerative braking (the straight-line comparison).
fn launch_program(t_s: f64) -> (f64, f64) {
    match t_s {
        t if t < 3.0 => (150.0, 0.0),
        t if t < 4.0 => (40.0, 0.0),
        _ => (-80.0, 0.0),
    }
}

/// Launch, friction braking at speed, regen, coast (the energy check).
fn energy_program(t_s: f64) -> (f64, f64) {
    match t_s {
        t if t < 3.0 => (150.0, 0.0),
        t if t < 3.8 => (0.0, 0.2),
        t if t < 4.8 => (-80.0, 0.0),
        _ => (0.0, 0.0),
    }
}

/// The time-shift bound for the body speed, m/s.
///
/// The stand falls behind the ideal after every change of acceleration Δα by
/// `Δα·(Δt + τ)·ρ/(1 − ρ)` (module doc: the inertia loop converges with ratio ρ; its acceleration
/// estimate is Δt old plus the drive's lag τ), and the held load torque lags by Δt/2 + τ on
/// average. So the rig's wheel runs at most δ = (Δt + τ)·ρ/(1 − ρ) + Δt/2 + τ behind the ideal
/// one, and a trajectory delayed by δ differs in speed by at most `a_max·δ`, a_max the largest
/// body acceleration. The factor 2 covers the tyre's transient slip between wheel and body (it
/// delays the body by at most as much again).
fn time_shift_bound_mps(trace: &Trace, rho: f64, dt_s: f64, lag_s: f64) -> f64 {
    let a_max = trace
        .speed_mps
        .windows(2)
        .map(|w| (w[1] - w[0]).abs() / DT_S)
        .fold(0.0, f64::max);
    let delay_s = (dt_s + lag_s) * rho / (1.0 - rho) + 0.5 * dt_s + lag_s;
    2.0 * a_max * delay_s
}

#[test]
fn straight_line_on_rigid_stands_matches_the_ideal_vehicle() {
    // Lossless gear: the ideal's rotor-through-gear approximation ((1 − η)·G²·J_u, vehicle
    // module doc) is not a coupling error.
    let p = car(1.0, "dry_asphalt");
    let rho = loop_ratio(&p);
    let ideal = run_ideal(p.clone(), launch_program, 5.0);
    let rig = run_shaft_speed_rigid(p, launch_program, 5.0);
    let (dv, dw) = rig.trace.error_against(&ideal);
    let bound = time_shift_bound_mps(&ideal, rho, DT_S, 0.0);
    let v_max = ideal.speed_mps.iter().cloned().fold(0.0, f64::max);
    println!(
        "rigid stands, ρ = {rho:.3}: max |Δv| {dv:.2e} m/s (bound {bound:.2e}), max |Δω_wheel| \
         {dw:.2e} rad/s; v_max {v_max:.2} m/s"
    );
    assert!(v_max > 12.0);
    assert!(dv <= bound, "{dv} > {bound}");
}

#[test]
fn energy_of_the_machines_equals_the_vehicle_books() {
    let p = car(0.96, "dry_asphalt");
    let run = run_shaft_speed_rigid(p, energy_program, 6.0);
    let v = &run.vehicle;
    let e = v.state().energy;
    // The model's own ledger: shaft = ΔKE + losses, exact for its scheme.
    let losses_j = e.grade_j + e.aero_roll_j + e.brake_j + e.tyre_slip_j + e.gear_loss_j;
    let ke_model_j = v.kinetic_energy_j(); // starts at 0
    let ledger_residual_j = e.shaft_j - (ke_model_j + losses_j);
    // The stands' books: unit + dyno work = ΔKE of the rotors (exact).
    let unit_work_j: f64 = run.stands.iter().map(|s| s.unit_work_j).sum();
    let dyno_work_j: f64 = run.stands.iter().map(|s| s.dyno_work_j).sum();
    let ke_stands_j: f64 = run.stands.iter().map(|s| s.kinetic_energy_j()).sum();
    let stand_residual_j = unit_work_j + dyno_work_j - ke_stands_j;
    // The rig: the units' work = ΔKE of the vehicle with the rotors + all losses, up to the
    // emulation error E = ∫(T_load − J_d·α − T_d)·ω dt (T_load: what the virtual driveline
    // takes from the shaft, `shaft_j` = ∫T_load·ω dt): W_u = ΔKE_u + shaft_j − E.
    let ke_rotors_j: f64 = run
        .stands
        .iter()
        .map(|s| 0.5 * UNIT_INERTIA_KGM2 * s.speed_radps * s.speed_radps)
        .sum();
    let rig_residual_j = unit_work_j - (ke_model_j + ke_rotors_j + losses_j);
    // Bound: over each tick the dyno holds T*_k while the ideal load moves on by about the next
    // change of the setpoint, and α̂ is another tick old: |E| ≤ 2·Σ|ΔT*|·|ω_s|·Δt.
    let bound_j = 2.0 * run.setpoint_change_energy_j;
    println!(
        "units {:.1} kJ, dyno {:.1} kJ, ΔKE vehicle {:.1} kJ + rotors {:.2} kJ, losses {:.1} kJ \
         (road {:.1}, tyre {:.2}, brake {:.1}, gear {:.2}); residuals: model ledger \
         {ledger_residual_j:.1e} J, stands {stand_residual_j:.1e} J, rig {rig_residual_j:.1} J \
         ({:.3} % of the units' work, bound {bound_j:.1} J)",
        unit_work_j / 1e3,
        dyno_work_j / 1e3,
        ke_model_j / 1e3,
        ke_rotors_j / 1e3,
        losses_j / 1e3,
        e.aero_roll_j / 1e3,
        e.tyre_slip_j / 1e3,
        e.brake_j / 1e3,
        e.gear_loss_j / 1e3,
        100.0 * rig_residual_j / unit_work_j
    );
    assert!(ledger_residual_j.abs() < 1e-9 * e.shaft_j.abs().max(1.0));
    assert!(stand_residual_j.abs() < 1e-9 * unit_work_j.abs());
    assert!(
        rig_residual_j.abs() <= bound_j,
        "{rig_residual_j} > {bound_j}"
    );
    // The bound sums |ΔT*| and so counts every tick-to-tick ripple of the setpoint; the signed
    // error largely cancels. Measured: 0.44 % of the units' work; required: < 1 %.
    assert!(rig_residual_j.abs() < 0.01 * unit_work_j.abs());
    assert!(e.brake_j > 1e3 && e.gear_loss_j > 0.0);
}

// ---------------------------------------------------------------------------------------------
// Real stands (hilrig_stand::Stand), both couplings.

fn real_stand_params() -> StandParams {
    let mut p = StandParams::car_default();
    p.shaft.friction_nm = 0.0;
    p.power_unit.inertia_kgm2 = UNIT_INERTIA_KGM2;
    assert_eq!(p.dyno.inertia_kgm2, DYNO_INERTIA_KGM2);
    p
}

/// The envelope unit's torque below base speed for a pedal held over [t, t + Δt]: the request
/// p·T_peak through the first-order lag; returns the tick's mean (what the ideal's held input
/// must be) and advances `lagged_nm` to the tick's end.
fn unit_torque_mean_nm(p: &StandParams, pedal: f64, lagged_nm: &mut f64) -> f64 {
    let tau_s = p.power_unit.torque_time_constant_s;
    let target_nm = pedal * p.power_unit.peak_torque_nm;
    let y0_nm = *lagged_nm;
    let decay = (-DT_S / tau_s).exp();
    *lagged_nm = target_nm + (y0_nm - target_nm) * decay;
    target_nm + (y0_nm - target_nm) * tau_s / DT_S * (1.0 - decay)
}

/// The ideal vehicle driven by the real stand's unit model (below base speed, where its torque
/// does not depend on speed: asserted through the shaft speeds in the runs).
fn run_ideal_pedal(p: VehicleParams, program: PedalProgram, duration_s: f64) -> Trace {
    let n = p.axles.len();
    let sp = real_stand_params();
    let mut v = Vehicle::new(p, 0.0).unwrap();
    let mut trace = Trace::default();
    let mut lagged_nm = 0.0;
    for k in 0..ticks(duration_s) {
        let (pedal, brake) = program(k as f64 * DT_S);
        let input = AxleInput {
            shaft_torque_nm: unit_torque_mean_nm(&sp, pedal, &mut lagged_nm),
            brake,
            ..Default::default()
        };
        v.step(DT_S, Road::default(), &vec![input; n]);
        trace.push(&v);
    }
    trace
}

struct RealRun {
    /// sampled every 1 ms whatever the plant rate
    trace: Trace,
    max_dyno_torque_nm: f64,
    max_shaft_speed_radps: f64,
}

/// The plant loop against real stands at plant period `dt_s`: ShaftSpeed coupling with the
/// dyno in torque mode (`torque_mode`), or ShaftTorque coupling with it in speed mode.
fn run_real(
    p: VehicleParams,
    program: PedalProgram,
    duration_s: f64,
    torque_mode: bool,
    dt_s: f64,
) -> RealRun {
    let n = p.axles.len();
    let sp = real_stand_params();
    let mut v = if torque_mode {
        shaft_speed_vehicle(p, 0.0)
    } else {
        Vehicle::new(p, 0.0).unwrap()
    };
    let mut stands: Vec<Stand> = (0..n)
        .map(|_| Stand::new(sp.clone(), 0.0).unwrap())
        .collect();
    let mut inputs = vec![AxleInput::default(); n];
    let mut run = RealRun {
        trace: Trace::default(),
        max_dyno_torque_nm: 0.0,
        max_shaft_speed_radps: 0.0,
    };
    let steps = (duration_s / dt_s).round() as usize;
    let per_ms = (DT_S / dt_s).round() as usize;
    for k in 0..steps {
        let (pedal, brake) = program(k as f64 * dt_s);
        for (i, stand) in stands.iter_mut().enumerate() {
            let axle = v.state().axles[i];
            let before_radps = stand.measurement().shaft_speed_radps;
            let cmd = if torque_mode {
                StandCommand {
                    dyno_mode: DynoMode::Torque,
                    dyno_torque_setpoint_nm: axle.dyno_torque_setpoint_nm,
                    pedal,
                    ..Default::default()
                }
            } else {
                StandCommand {
                    shaft_speed_setpoint_radps: axle.shaft_speed_radps,
                    shaft_accel_setpoint_radps2: axle.shaft_accel_radps2,
                    pedal,
                    ..Default::default()
                }
            };
            let m = stand.step(dt_s, &cmd);
            run.max_dyno_torque_nm = run.max_dyno_torque_nm.max(m.dyno_torque_nm.abs());
            run.max_shaft_speed_radps = run.max_shaft_speed_radps.max(m.shaft_speed_radps.abs());
            inputs[i] = AxleInput {
                shaft_torque_nm: m.shaft_torque_nm,
                shaft_accel_radps2: (m.shaft_speed_radps - before_radps) / dt_s,
                shaft_speed_radps: m.shaft_speed_radps,
                brake,
            };
        }
        v.step(dt_s, Road::default(), &inputs);
        if (k + 1) % per_ms == 0 {
            run.trace.push(&v);
        }
    }
    // The ideal's unit torque model holds below the envelope's base speed.
    assert!(
        run.max_shaft_speed_radps < sp.power_unit.base_speed_radps(),
        "shaft reached {} rad/s",
        run.max_shaft_speed_radps
    );
    run
}

fn half_pedal_launch(_t_s: f64) -> (f64, f64) {
    (0.5, 0.0)
}

#[test]
fn real_stand_in_torque_mode_follows_the_ideal_launch() {
    let p = car(1.0, "dry_asphalt");
    let rho = loop_ratio(&p);
    let lag_s = real_stand_params().dyno.torque_time_constant_s;
    let ideal = run_ideal_pedal(p.clone(), half_pedal_launch, 3.0);
    let torque = run_real(p.clone(), half_pedal_launch, 3.0, true, DT_S);
    let speed = run_real(p, half_pedal_launch, 3.0, false, DT_S);
    let (dv, dw) = torque.trace.error_against(&ideal);
    let (dv_speed, dw_speed) = speed.trace.error_against(&ideal);
    let bound = time_shift_bound_mps(&ideal, rho, DT_S, lag_s);
    let v_end = *ideal.speed_mps.last().unwrap();
    println!(
        "real stands, 3 s launch to {v_end:.2} m/s at 1 kHz: torque mode max |Δv| {dv:.2e} m/s \
         (bound {bound:.2e}), max |Δω_wheel| {dw:.2e} rad/s, peak dyno {:.0} N·m; speed mode \
         max |Δv| {dv_speed:.2e} m/s, max |Δω_wheel| {dw_speed:.2e} rad/s",
        torque.max_dyno_torque_nm
    );
    assert!(v_end > 12.0);
    assert!(dv <= bound, "{dv} > {bound}");
    // Speed mode is the better coupling here too.
    assert!(dv_speed < dv && dw_speed < dw);
}

/// Ice, 60 N·m per axle for 0.5 s: about 4× what the tyres transmit (μ = 0.05: 0.05·Fz·r/G
/// ≈ 16 N·m at the shaft), so the wheels spin up at ≈ (60 − 16)/(J_u + J/G²) ≈ 550 rad/s² of
/// shaft acceleration, then spin down when the pedal is released.
fn ice_spin(t_s: f64) -> (f64, f64) {
    (if (0.2..0.7).contains(&t_s) { 0.2 } else { 0.0 }, 0.0)
}

#[test]
fn wheel_spin_on_ice_both_couplings() {
    let p = car(1.0, "ice");
    let ideal = run_ideal_pedal(p.clone(), ice_spin, 1.5);
    let torque = run_real(p.clone(), ice_spin, 1.5, true, DT_S);
    let speed = run_real(p.clone(), ice_spin, 1.5, false, DT_S);
    // The rigid ideal stand in torque mode, for the share of the drive's lag in the error.
    let rigid = {
        let mut lagged_nm = 0.0;
        let sp = real_stand_params();
        // Replays the unit torque of the ideal as the rigid stand's unit torque.
        let torques: Vec<f64> = (0..ticks(1.5))
            .map(|k| unit_torque_mean_nm(&sp, ice_spin(k as f64 * DT_S).0, &mut lagged_nm))
            .collect();
        let n = p.axles.len();
        let mut v = shaft_speed_vehicle(p.clone(), 0.0);
        let mut stands: Vec<RigidStand> = (0..n).map(|_| RigidStand::default()).collect();
        let mut inputs = vec![AxleInput::default(); n];
        let mut trace = Trace::default();
        for t_unit_nm in torques {
            for (i, s) in stands.iter_mut().enumerate() {
                s.step(DT_S, t_unit_nm, v.state().axles[i].dyno_torque_setpoint_nm);
                inputs[i].shaft_speed_radps = s.speed_radps;
            }
            v.step(DT_S, Road::default(), &inputs);
            trace.push(&v);
        }
        trace
    };
    let r_m = p.axles[0].wheel_radius_m;
    let spin_ratio = |t: &Trace| {
        let k = ticks(0.7) - 1;
        t.wheel_radps[k] * r_m / t.speed_mps[k]
    };
    let (dv_t, dw_t) = torque.trace.error_against(&ideal);
    let (dv_s, dw_s) = speed.trace.error_against(&ideal);
    let (dv_r, dw_r) = rigid.error_against(&ideal);
    let w_peak = ideal.wheel_radps.iter().cloned().fold(0.0, f64::max);
    println!(
        "ice spin (ideal wheel peak {w_peak:.1} rad/s, ωr/v at pedal-off {:.1}): \
         speed mode max |Δω| {dw_s:.2e} rad/s |Δv| {dv_s:.2e} m/s; torque mode {dw_t:.2e} rad/s \
         {dv_t:.2e} m/s (peak dyno {:.0} N·m); torque mode on rigid stands {dw_r:.2e} rad/s \
         {dv_r:.2e} m/s",
        spin_ratio(&ideal),
        torque.max_dyno_torque_nm
    );
    // The wheels spin up in every coupling (wheel surface ≫ body speed at pedal-off)…
    for t in [&ideal, &torque.trace, &speed.trace, &rigid] {
        assert!(spin_ratio(t) > 10.0, "{}", spin_ratio(t));
    }
    // …and speed mode follows the ideal spin far more closely: it integrates the unit's own
    // torque whatever the stand did, while torque mode has to emulate the inertia difference
    // from a delayed acceleration through every change of the tyre force.
    assert!(dw_s < 0.01 * w_peak, "{dw_s}");
    assert!(dw_t > 10.0 * dw_s, "{dw_t} vs {dw_s}");
}

/// Launch, then a load step (pedal 0.5 → 0.1) at ≈ 12 m/s (2.8 s).
fn load_step(t_s: f64) -> (f64, f64) {
    (if t_s < 2.8 { 0.5 } else { 0.1 }, 0.0)
}

#[test]
fn torque_mode_wheel_tyre_mode_is_poorly_damped_at_1_khz() {
    // The delayed load torque (tyre force held over the tick, lagged by the drive) and the
    // delayed inertia emulation feed energy into the wheel–tyre mode (module doc). Measured
    // after a load step at ≈ 12 m/s: the oscillation of the wheel speed against the ideal,
    // early (2.8–3.1 s) and late (3.5–3.8 s).
    let p = car(1.0, "dry_asphalt");
    let ideal = run_ideal_pedal(p.clone(), load_step, 3.8);
    let amplitude = |t: &Trace, from_s: f64, to_s: f64| {
        (ticks(from_s)..ticks(to_s))
            .map(|k| (t.wheel_radps[k] - ideal.wheel_radps[k]).abs())
            .fold(0.0, f64::max)
    };
    let slow = run_real(p.clone(), load_step, 3.8, true, DT_S);
    let fast = run_real(p.clone(), load_step, 3.8, true, 1e-4);
    let speed = run_real(p, load_step, 3.8, false, DT_S);
    let (slow_early, slow_late) = (
        amplitude(&slow.trace, 2.8, 3.1),
        amplitude(&slow.trace, 3.5, 3.8),
    );
    let (fast_early, fast_late) = (
        amplitude(&fast.trace, 2.8, 3.1),
        amplitude(&fast.trace, 3.5, 3.8),
    );
    let speed_all = amplitude(&speed.trace, 2.8, 3.8);
    println!(
        "load step at 12 m/s, |Δω_wheel| early/late: torque mode 1 kHz {slow_early:.3}/{slow_late:.3} \
         rad/s, 10 kHz {fast_early:.3}/{fast_late:.3} rad/s; speed mode 1 kHz {speed_all:.2e} rad/s"
    );
    // At 1 kHz the oscillation does not decay within a second; at 10 kHz (the drive's 1 ms lag
    // remains) it decays, slowly; speed mode shows none.
    assert!(
        slow_late > 0.8 * slow_early && slow_late > 1.0,
        "{slow_early} → {slow_late}"
    );
    assert!(fast_late < 0.5 * fast_early, "{fast_early} → {fast_late}");
    assert!(speed_all < 0.02, "{speed_all}");
}

/// Launch to ≈ 12 m/s, then the friction brakes at 0.3.
fn launch_and_brake(t_s: f64) -> (f64, f64) {
    if t_s < 2.8 { (0.5, 0.0) } else { (0.0, 0.3) }
}

#[test]
fn braking_in_torque_mode_at_1_khz_drives_the_dyno_into_its_limit() {
    // The wheel–tyre mode undamped (module doc) under the brake's load: the oscillation grows
    // until the dyno's 600 N·m limit stops it; speed mode brakes smoothly.
    let p = car(1.0, "dry_asphalt");
    let ideal = run_ideal_pedal(p.clone(), launch_and_brake, 5.0);
    let torque = run_real(p.clone(), launch_and_brake, 5.0, true, DT_S);
    let speed = run_real(p, launch_and_brake, 5.0, false, DT_S);
    let (dv_t, dw_t) = torque.trace.error_against(&ideal);
    let (dv_s, dw_s) = speed.trace.error_against(&ideal);
    let limit_nm = real_stand_params().dyno.torque_max_nm;
    println!(
        "braking at 0.3 from 12 m/s: torque mode peak dyno {:.0} N·m (limit {limit_nm:.0}), max \
         |Δω_wheel| {dw_t:.2} rad/s, |Δv| {dv_t:.3} m/s; speed mode peak dyno {:.0} N·m, \
         {dw_s:.2e} rad/s, {dv_s:.2e} m/s",
        torque.max_dyno_torque_nm, speed.max_dyno_torque_nm
    );
    assert!(torque.max_dyno_torque_nm >= 0.999 * limit_nm);
    assert!(speed.max_dyno_torque_nm < 0.8 * limit_nm && dw_s < 0.02);
}

#[test]
fn brakes_cannot_hold_in_torque_mode_the_car_creeps_at_the_derived_speed() {
    // 18 % grade, full brake, no road load, ideal rigid stands, unit torque 0. Steady creep:
    // α = 0, so the load torque vanishes, T_b = −Fx·r per axle with Fx = m·g·sin θ/2, and
    // T_b = T_cap·tanh(ω/ω_b) gives ω = −ω_b·atanh(m·g·sin θ·r/(2·T_cap)), with
    // ω_b = T_cap·Δt/(G²·J_s·β), β = (1 + ρ_min)/2 (vehicle module doc).
    let mut p = car(0.96, "dry_asphalt");
    p.road_load = RoadLoad::Coastdown {
        a_n: 0.0,
        b_n_per_mps: 0.0,
        c_n_per_mps2: 0.0,
    };
    let grade: f64 = 0.18;
    let a = p.axles[0].clone();
    let cap_nm = a.brake_torque_max_nm;
    let g2 = a.gear_ratio * a.gear_ratio;
    let stand_kgm2 = UNIT_INERTIA_KGM2 + DYNO_INERTIA_KGM2;
    let rho_drive =
        -(a.inertia_kgm2 / (g2 * a.gear_efficiency_drive) - DYNO_INERTIA_KGM2) / stand_kgm2;
    let rho_overrun =
        -(a.inertia_kgm2 * a.gear_efficiency_overrun / g2 - DYNO_INERTIA_KGM2) / stand_kgm2;
    let beta = 0.5 * (1.0 + rho_drive.min(rho_overrun));
    let omega_b = cap_nm * DT_S / (g2 * stand_kgm2 * beta);
    let sin = grade / (1.0 + grade * grade).sqrt();
    let fx_n = 0.5 * p.mass_kg * GRAVITY_MPS2 * sin;
    let creep_mps = -a.wheel_radius_m * omega_b * (fx_n * a.wheel_radius_m / cap_nm).atanh();

    let n = p.axles.len();
    let mut v = shaft_speed_vehicle(p, 0.0);
    let mut stands: Vec<RigidStand> = (0..n).map(|_| RigidStand::default()).collect();
    let mut inputs = vec![AxleInput::default(); n];
    for _ in 0..ticks(10.0) {
        for (i, s) in stands.iter_mut().enumerate() {
            s.step(DT_S, 0.0, v.state().axles[i].dyno_torque_setpoint_nm);
            inputs[i].shaft_speed_radps = s.speed_radps;
            inputs[i].brake = 1.0;
        }
        v.step(DT_S, Road::with_grade(grade), &inputs);
    }
    let s = v.state();
    println!(
        "braked on 18 %: creep {:.4} m/s (derived {creep_mps:.4} m/s, ω_b {omega_b:.3} rad/s), \
         distance after 10 s {:.3} m",
        s.speed_mps, s.distance_m
    );
    assert!(!s.axles[0].held);
    assert!(
        (s.speed_mps - creep_mps).abs() < 0.02 * creep_mps.abs(),
        "{} vs {creep_mps}",
        s.speed_mps
    );
}

#[test]
fn invalid_measured_speeds_never_enter_the_state() {
    let p = car(0.96, "dry_asphalt");
    let mut v = shaft_speed_vehicle(p, 10.0);
    let g = v.params().axles[0].gear_ratio;
    let r = v.params().axles[0].wheel_radius_m;
    let rolling_radps = 10.0 / r * g;
    let good = AxleInput {
        shaft_speed_radps: rolling_radps,
        ..Default::default()
    };
    v.step(DT_S, Road::default(), &[good; 2]);
    let before = v.state().axles[0].omega_radps;
    let limit_radps = hilrig_model::MEASURED_SURFACE_SPEED_LIMIT_MPS / r * g;
    for bad in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1.01 * limit_radps,
        -1e300,
    ] {
        let input = AxleInput {
            shaft_speed_radps: bad,
            ..Default::default()
        };
        v.step(DT_S, Road::default(), &[input; 2]);
        let s = v.state();
        // The wheel holds its last valid speed; everything stays finite.
        assert_eq!(s.axles[0].omega_radps, before, "{bad}");
        assert!(s.axles[0].dyno_torque_setpoint_nm.is_finite() && s.energy.shaft_j.is_finite());
    }
    // A missing input holds too (not "speed 0").
    v.step(DT_S, Road::default(), &[]);
    assert_eq!(v.state().axles[0].omega_radps, before);
    // Back to a valid measurement.
    v.step(DT_S, Road::default(), &[good; 2]);
    assert!((v.state().axles[0].shaft_speed_radps - rolling_radps).abs() < 1e-9);
}

#[test]
fn set_coupling_validates() {
    let p = car(0.96, "dry_asphalt");
    let mut v = Vehicle::new(p, 0.0).unwrap();
    assert_eq!(v.coupling(0), Some(AxleCoupling::ShaftTorque));
    assert_eq!(v.coupling(2), None);
    let ok = AxleCoupling::ShaftSpeed {
        dyno_inertia_kgm2: DYNO_INERTIA_KGM2,
    };
    assert!(v.set_coupling(1, ok).is_ok());
    assert_eq!(v.coupling(1), Some(ok));
    assert!(v.set_coupling(2, ok).is_err());
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        let e = v
            .set_coupling(
                0,
                AxleCoupling::ShaftSpeed {
                    dyno_inertia_kgm2: bad,
                },
            )
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("axles[0].coupling.dyno_inertia_kgm2"),
            "{e}"
        );
    }
    // A heavy virtual driveline on a light stand: J/G² = 2.4 kg·m² ≫ J_u + 2·J_d → |ρ| ≈ 8.
    let mut p = car(1.0, "dry_asphalt");
    p.axles[0].gear_ratio = 1.0;
    let mut heavy = Vehicle::new(p, 0.0).unwrap();
    let e = heavy.set_coupling(0, ok).unwrap_err();
    assert!(e.to_string().contains("unstable"), "{e}");
    // Back to ShaftTorque: the setpoint is 0 again.
    v.set_coupling(1, AxleCoupling::ShaftTorque).unwrap();
    v.step(DT_S, Road::default(), &[AxleInput::default(); 2]);
    assert_eq!(v.state().axles[1].dyno_torque_setpoint_nm, 0.0);
}
