//! The virtual vehicle: body, wheels, transient tyre slip, brakes, normal loads, energy ledger.
//!
//! # Why it looks like this
//!
//! The plant steps this model at 1–10 kHz against real power units. Every axle's stand tracks
//! the shaft speed computed here and sends back the torque it measures at its shaft sensor (or,
//! in torque mode, applies the load torque computed here and sends back its speed: see
//! "Coupling to the stands"), so
//! the model must be stable for *any* torque sequence a real machine can produce, at standstill
//! as well as at 90 km/h, on ice as well as with the wheel locked, and it must never allocate or
//! block. The pieces below are each the simplest physically faithful choice that meets that.
//!
//! ## Equations (per sub-step, per axle i; whole axle lumped)
//!
//! * Body: `m·dv/dt = ΣFx_i − F_road(v) − m·g·sin θ`, θ = atan(grade).
//! * Wheel: `J_eff·dω/dt = T_wheel − Fx·r − T_brake` with `T_wheel = G·η·T_shaft'` where η is
//!   `gear_efficiency_drive` when the shaft drives the wheel (shaft power ≥ 0) and
//!   `1/gear_efficiency_overrun` in overrun: there the wheel drives the shaft and the *shaft*
//!   receives η_o of the wheel's power, so the wheel must supply T_shaft·G/η_o (a factor η_o
//!   would create energy). With J_u = 0, T_shaft' = T_shaft and this is thesis eq. 2.1.
//! * Tyre (transient slip, relaxation length σ): `σ·dκ'/dt + |v|·κ' = ω·r − v`,
//!   `Fx = Fz·μ(κ')·λ_i` (+ low-speed damping, below), λ_i the road friction scale under axle
//!   i: one value for all axles ([`Vehicle::step`]), one per axle
//!   ([`Vehicle::step_with_axle_friction`]), or looked up every sub-step on a [`Route`] at the
//!   axle's own position `distance_m + x_m` ([`Vehicle::step_on_route`], which also takes the
//!   grade from the route's profile at the CG).
//! * Normal loads with load transfer (docs/physics.md, "Normal loads and load transfer"; 3+
//!   axles by stiffness, tandem bogies as one support split 50/50, see
//!   [`Vehicle::normal_loads`]), using the acceleration of the
//!   *previous* sub-step: Fz depends on dv/dt, which depends on Fx, which depends on Fz — an algebraic loop.
//!   Lagging it one sub-step (≤ 0.25 ms) breaks the loop; the loop gain is
//!   (h/L)·|μ_f − μ_r| < 1, so the lag is a contraction and cannot oscillate.
//!
//! ## Inertia compensation of the stands' power units (`unit_inertia_kgm2`, J_u)
//!
//! The shaft sensor sits between the power unit and the dyno, so it reads
//! `T_s = T_u − J_u·α_shaft`: the unit's rotor inertia is *not* in the measured torque, it is
//! on the physical side. If the model simply used T_s with only the virtual J, the vehicle would
//! lack the rotor inertia; and because T_s arrives one sample late, adding the rotor would have
//! to come from the measurement itself, which is unstable: with perfect speed tracking
//! `J·ω̇_k = G·(T_u − J_u·G·ω̇_(k−1)) − …`, i.e. `ω̇_k = −(G²·J_u/J)·ω̇_(k−1) + …`, a
//! recursion that diverges (alternating sign) as soon as G²·J_u > J — typical for a slip test
//! where the virtual inertia is small and the unit is a big motor.
//!
//! Instead the model puts the rotor inertia in its own state, `J_eff = J + G²·J_u`, and adds
//! back what the sensor could not see using the shaft acceleration *the stand measured* over
//! the same sample: `T_shaft' = T_s + J_u·α_measured = T_u`, the unit's own (air-gap) torque,
//! whatever the stand's tracking. The model is then the vehicle with the rotor included,
//! `(J + G²·J_u)·ω̇ = G·η·T_u − …`, and its input does not depend on how the stand moved:
//! the delayed inertia loop above does not arise. (The acceleration the model *commanded* would
//! not do: it equals T_u only while the stand tracks perfectly, and when a dyno falls
//! behind — wheel spin beyond its torque — the difference J_u·(α* − α) would feed back
//! positively and run the virtual wheel away.) (The only approximation: a real gear would see
//! the rotor's inertia torque through η, giving J + η·G²·J_u; the difference is
//! (1 − η)·G²·J_u.)
//!
//! ## Coupling to the stands: [`AxleCoupling`]
//!
//! Each axle is coupled to its stand one of two ways, chosen per axle with
//! [`Vehicle::set_coupling`] (the thesis compares both and prefers the first):
//!
//! * [`AxleCoupling::ShaftTorque`] (default; the dyno in *speed mode*): the stand imposes the
//!   shaft speed `G·ω` computed here and the measured shaft torque (with the rotor compensation
//!   above) drives the virtual wheel.
//! * [`AxleCoupling::ShaftSpeed`] (the dyno in *torque mode*): the dyno applies the load torque
//!   computed here, [`AxleState::dyno_torque_setpoint_nm`]; the shaft speed results from the
//!   stand's own mechanics, and the model imposes the measured speed on the wheel,
//!   `ω = ω_s/G` ([`AxleInput::shaft_speed_radps`], interpolated linearly over the step from
//!   the previous measurement), computes slip and tyre force from it and integrates the body.
//!   The measured torque is not used.
//!
//! ### Load torque for torque mode
//!
//! Rigid stand: unit rotor J_u ahead of the sensor, dyno rotor J_d after it, dyno torque T_d
//! positive against forward rotation (the stand's convention), shaft acceleration α_s:
//! `(J_u + J_d)·α_s = T_u − T_d`. The vehicle the stand must move like is the wheel driven by the
//! unit through the gear, rotor included; at the shaft (ω_s = G·ω, lossless gear):
//! `(J_u + J/G²)·α_s = T_u − (Fx·r + T_b)/G`. Equal α_s for every unit torque T_u — subtract
//! the two:
//!
//! `T_d = (Fx·r + T_b)/G + (J/G² − J_d)·α_s`.
//!
//! J_u cancels: the rotor is physically on the stand and the real unit accelerates it, as it
//! would in the vehicle; the dyno only has to remove its own inertia and add the virtual
//! driveline's. With the gear's losses: the sensor must see what the virtual driveline takes
//! from the shaft, `T_load = (J·α_s/G + Fx·r + T_b)/(G·η)` (η = η_drive when the wheel takes
//! power, T_wheel·ω ≥ 0; 1/η_overrun otherwise), and the dyno side of the sensor,
//! `J_d·α_s = T_s − T_d`, gives `T_d = T_load − J_d·α_s`. (Here the rotor's inertia torque does
//! not pass through η — the rotor is physically ahead of the gear — so the `(1 − η)·G²·J_u`
//! approximation of ShaftTorque coupling is absent.)
//!
//! What the model sends, computed at the end of each step from the state at that instant:
//!
//! `T_d* = (J·α̂/G + Fx·r + T_b)/(G·η) − J_d·α̂`, where
//! * Fx is the tyre force from the slip state at the end of the step, T_b the brake torque
//!   (below) at the measured speed;
//! * α̂ = `shaft_accel_radps2` = `(ω_s,k − ω_s,k−1)/Δt`, the backward difference of the last two
//!   measured shaft speeds: the stand's mean acceleration over its last tick. The stand applies
//!   T_d* during the *next* tick, so α̂ is one tick (Δt) old centre to centre, plus the drive's
//!   torque lag τ_d (1 ms on the default car dyno): ≈ Δt + τ_d in all. Encoder noise σ_ω enters
//!   α̂ as √2·σ_ω/Δt. A missing or invalid measurement holds the wheel speed (α̂ = 0 for that step,
//!   then twice the change over the next).
//!
//! ### Why torque mode is the weaker coupling
//!
//! *Inertia loop.* The dyno emulates the inertia difference `K = J/(G²·η) − J_d` from a delayed
//! acceleration (K < 0 — the dyno rotor is heavier than the virtual driveline at the shaft — for
//! every example rig: −0.17 kg·m² for the car at G = 9). Holding T_d* over a tick, the load L
//! otherwise constant: `J_s·α_k = T_u − L − K·α_(k−1)`, `J_s = J_u + J_d`, i.e.
//! `α_k = ρ·α_(k−1) + (T_u − L)/J_s` with `ρ = −K/J_s`. It converges to the right
//! `(T_u − L)/(J_s + K) = (T_u − L)/(J_u + J/G²)` only geometrically: after a change Δα the shaft
//! speed falls behind the ideal by `Δα·Δt·ρ/(1 − ρ)` (the car's ρ = 0.68: ≈ 2 ticks of Δα), and
//! for |ρ| ≥ 1 (J/G² ≥ J_u + 2·J_d, a heavy virtual driveline on a light stand) it diverges — the
//! mirror image of the uncompensated speed-mode loop above. For |ρ| < 1 this loop alone is
//! stable with any further lag or delay (small gain: |loop gain| ≤ |ρ| at every frequency);
//! [`Vehicle::set_coupling`] refuses |ρ| ≥ 1. The dyno must also deliver −K·α within its torque
//! limit (a wheel spinning up at 2000 rad/s² of shaft acceleration needs 0.17·2000 = 340 N·m of
//! motoring from the car dyno on top of the road load).
//!
//! *Wheel–tyre mode.* In speed mode the tyre acts on the virtual wheel inside the model, without
//! delay; only the unit's torque (independent of the wheel's motion) passes the rig. In torque
//! mode the tyre's force — a stiff spring on the wheel, `k_s = Fz·Cκ·r²/(σ·G²)` at the shaft
//! (Cκ the local slope of μ) — closes through the rig: held over the tick and lagged by the
//! drive, `δ_F ≈ Δt/2 + τ_d` late, and the emulated inertia `δ_α ≈ Δt + τ_d` late. A force
//! `−k·x(t − δ)` is `−k·x + k·δ·ẋ`: negative damping. Linearised about a mode at
//! `Ω² = k_s/J_e`, `J_e = J_u + J/G²`, both delays together give
//! `c_neg ≈ Ω²·(J_e·δ_F + |K|·δ_α)` against the tyre's relaxation damping `c_v ≈ J_e·|v|/σ`, so
//! the mode is undamped below roughly `v_crit ≈ Ω²·σ·(δ_F + (|K|/J_e)·δ_α)` (above the low-speed
//! damper's 4 m/s). For the car on dry asphalt (Ω ≈ 80–140 rad/s) on the real car stand at 1 kHz
//! (δ_F ≈ 1.5 ms, δ_α ≈ 2 ms) that is ≈ 10–30 m/s: measured, a load step at 12 m/s leaves a
//! ±2.5 rad/s wheel oscillation that does not decay, and braking at 0.3 from 12 m/s drives the
//! dyno into its torque limit; at 10 kHz (τ_d = 1 ms remains) the oscillation decays, slowly; in
//! speed mode the same runs follow the ideal within 0.005 rad/s
//! (`tests/shaft_speed_coupling.rs`). Smaller Δt and τ_d, or a dyno whose inertia is close to
//! J/G² (K → 0), shrink `v_crit`; none of this exists in speed mode, which is why the thesis
//! prefers it. The stand's bearing friction is not compensated in torque mode either (it acts as
//! extra road load); in speed mode the sensor sees its unit-side half.
//!
//! ### Brakes in torque mode
//!
//! The friction brake is part of the load torque, so it cannot hold the wheel: the stand's speed
//! is whatever its torques make it, and the stick phase below does not exist. Its Coulomb sign is
//! smoothed, `T_b = T_cap·tanh(ω/ω_b)`, which near standstill is a viscous slope T_cap/ω_b at the
//! wheel, `c = T_cap/(G²·ω_b)` at the shaft, acting through the same one-tick delay. With the
//! inertia loop above, `ω_(k+1) = (1 − β + ρ)·ω_k − ρ·ω_(k−1)`, `β = c·Δt/J_s`, which is stable
//! for `0 < β < 2·(1 + ρ)` (Jury); the model takes a quarter of that bound,
//! `β = (1 + ρ)/2`, i.e. `ω_b = T_cap·Δt/(G²·J_s·β)` (at least 1e-3 rad/s), recomputed every step
//! for the brake demand and Δt (car at full brake, 1 kHz: ω_b ≈ 0.18 rad/s at the wheel,
//! ≈ 0.06 m/s). A vehicle braked on a grade therefore creeps at `ω ≈ ω_b·T_hold/T_cap`
//! (≈ 1 cm/s for the car on 18 % at full brake) instead of standing; a rig that must hold still uses speed
//! mode there.
//!
//! ## Integration: semi-implicit sub-steps
//!
//! `step(dt)` uses n = ceil(dt/h_max) equal sub-steps. Each sub-step evaluates tyre forces from
//! the slip state, advances ω and v (symplectic Euler: the tyre spring is "position", the slip
//! velocity ω·r − v is "velocity"), then advances the slip with the *new* speeds, implicit in
//! the |v|·κ' term: `κ'_{n+1} = (κ'_n + (h/σ)(ω_{n+1}·r − v_{n+1})) / (1 + h·|v_{n+1}|/σ)`.
//! The |v|/σ rate (250 s⁻¹ at 25 m/s with σ = 0.1 m) is thus unconditionally stable, and the
//! wheel–tyre oscillator, ω_n = r·√(Fz·Cκ/(J_eff·σ)), needs only ω_n·h < 2; the constructor
//! shortens h so that ω_n·h ≤ 0.5 even at twice the full vehicle weight on one axle.
//!
//! ## Low-speed damping
//!
//! Linearising at speed v, with u = σ·κ' the tyre deflection and M = J_eff/r² the wheel's inertia
//! at the road: `M·ü + M·(|v|/σ)·u̇ + k·u = 0`, k = Fz·Cκ·λ/σ. Its damping ratio is ζ_v =
//! |v|/(2σω_n): 0 at standstill (the undamped ≈ 30 Hz mode of docs/physics.md, "Transient slip").
//! As MF-Tyre's VXLOW and TMeasy's carcass damping do, we add a Kelvin–Voigt damper on the
//! deflection rate, `F_damp = c·u̇`, `u̇ = σ·dκ'/dt = (ω·r − v) − |v|·κ'`, with `c =
//! 2·ζ_low·√(k·M)`, ζ_low = [`LOW_SPEED_DAMPING_RATIO`] = 0.7, faded out with a cosine between 1
//! and 4 m/s. M is the mass the tyre spring moves: with the wheel free, the contact point's
//! velocity v − ω·r couples the wheel (J_eff/r²) and the body's share of the mass (m·Fz/ΣFz) in
//! series, so M is their reduced mass (≈ J_eff/r²); with the wheel held by its brake, the wheel
//! moves with the body and M is the body's share — without this a braked car would rock on its
//! tyres for seconds after stopping (ζ ≈ 0.1). u̇ = 0 in any steady state, so the damper changes no
//! steady slip or force — only transients at low speed. A braked vehicle on a grade stands on the
//! tyre spring (deflection F/k ≈ 1–2 mm) instead of creeping, which is what a pure "slip-rate" fix
//! (σ·dκ'/dt + (|v| + v_low)·κ' = …) would do.
//!
//! ## Slip limit
//!
//! κ' doubles as the tyre deflection u/σ. Left free, a wheel locked at speed ends at κ' = −1,
//! i.e. a deflection of σ (25 cm!) that would spring the stopped car backwards. So |κ'| is
//! clamped to κ_lim(v), which is 1 above 3 m/s (a locked wheel, same bound as
//! κ = (ωr − v)/max(|v|, |ωr|) for same-sign speeds) and blends smoothly down to the
//! *saturation slip* at standstill — the smallest slip where μ reaches 99 % of its peak: a
//! sliding tyre's deflection saturates where its force does. (The arg-max of μ fails for
//! curves that flatten out: Burckhardt ice peaks at κ = 1, and a car stopped on ice would keep a
//! 3 cm deflection that pushes it backwards at 1 cm/s for seconds.) The force is
//! further limited to λ·Fz·μ_peak (the damper must not exceed adhesion).
//!
//! ## Brakes: implicit Coulomb friction with a stick phase
//!
//! Each sub-step computes the torque needed to stop the wheel now,
//! `T_req = J_eff·ω/h + (T_wheel − Fx·r)`. If |T_req| ≤ capacity the wheel is held (ω = 0,
//! applied torque = T_req, `held = true`); else the full capacity acts against the motion that
//! would occur. This never overshoots through zero, never chatters, and holds a car on 18 %.
//!
//! ## Energy ledger
//!
//! Every power is integrated with the sub-step's mean speeds (ω_n + ω_{n+1})/2 and
//! (v_n + v_{n+1})/2. For the scheme above this makes the ledger exact: e.g.
//! `½J(ω²_{n+1} − ω²_n) = h·ω̄·(T_wheel − Fx·r − T_brake)` identically. Hence
//! `shaft = ΔKE + ΔPE + aero_roll + brake + tyre_slip + gear_loss` up to rounding, where KE
//! includes the rotor inertias ([`Vehicle::kinetic_energy_j`]). `tyre_slip_j` = ∫Fx·(ωr − v)
//! includes the (bounded, ≲ 100 J) elastic energy held in the tyre's deflection.

use nalgebra::Matrix2;

mod conditions;
mod step;

pub use conditions::{Conditions, ConditionsError};

use crate::error::check;
use crate::{
    GRAVITY_MPS2, MAX_AXLES, ModelError, Parameter, Road, Route, TyreCurve, VehicleParams,
};

/// Damping ratio of the wheel–tyre mode at standstill given by the added low-speed damper.
pub const LOW_SPEED_DAMPING_RATIO: f64 = 0.7;
/// Below this speed the low-speed damper acts fully, m/s.
const DAMPING_FULL_BELOW_MPS: f64 = 1.0;
/// Above this speed the low-speed damper is gone, m/s.
const DAMPING_NONE_ABOVE_MPS: f64 = 4.0;
/// Speed above which the slip clamp is 1 (locked wheel), m/s.
const SLIP_LIMIT_FULL_ABOVE_MPS: f64 = 3.0;
/// Stability target ω_n·h for the automatic sub-step limit (symplectic Euler is stable < 2).
const OMEGA_H_MAX: f64 = 0.5;
/// Fraction of the peak μ at which the tyre force counts as saturated (standstill slip limit).
const SATURATION_FRACTION: f64 = 0.99;
/// Upper bound on sub-steps per call, so a wild dt cannot hang the plant.
const MAX_SUB_STEPS: f64 = 100_000.0;

/// Largest plausible wheel surface speed |ω·r| from a measured shaft speed, m/s; a measurement
/// beyond it (or not finite) is rejected in [`AxleCoupling::ShaftSpeed`] coupling and the last
/// valid speed kept (a sensor fault must not put an absurd speed into the state).
pub const MEASURED_SURFACE_SPEED_LIMIT_MPS: f64 = 1000.0;
/// Smallest smoothing speed of the brake's sign in ShaftSpeed coupling, rad/s at the wheel
/// (keeps `tanh(ω/ω_b)` finite for a zero brake; see the module doc, "Brakes in torque mode").
const BRAKE_SMOOTH_MIN_RADPS: f64 = 1e-3;

/// How an axle's virtual wheel is coupled to its stand (see the module doc, "Coupling to the
/// stands"). Chosen per axle with [`Vehicle::set_coupling`]; the thesis prefers
/// [`AxleCoupling::ShaftTorque`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum AxleCoupling {
    /// The dyno is speed-controlled: the stand imposes [`AxleState::shaft_speed_radps`] and the
    /// measured shaft torque [`AxleInput::shaft_torque_nm`] (+ rotor compensation with
    /// [`AxleInput::shaft_accel_radps2`]) drives the virtual wheel. Also the choice for an
    /// undriven axle (zero torque).
    #[default]
    ShaftTorque,
    /// The dyno is torque-controlled: the model computes the load torque
    /// [`AxleState::dyno_torque_setpoint_nm`] for it and imposes the measured shaft speed
    /// [`AxleInput::shaft_speed_radps`] on the wheel (ω = ω_s/G).
    ShaftSpeed {
        /// Inertia of the dyno rotor *after* the shaft sensor, kg·m² (≥ 0): the stand inertia
        /// the load torque must cancel. The power unit's rotor (`unit_inertia_kgm2`, ahead of
        /// the sensor) is not needed for the load torque — it cancels — but it enters the
        /// stability check and the brake smoothing as part of the stand inertia
        /// `J_pu + J_dyno`.
        dyno_inertia_kgm2: f64,
    },
}

/// What a stand sends for its axle each step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxleInput {
    /// torque measured at the stand's shaft sensor, N·m, positive = driving the wheel forward
    /// (used in [`AxleCoupling::ShaftTorque`] coupling only)
    pub shaft_torque_nm: f64,
    /// shaft acceleration the stand measured over the same sample, rad/s² (0 for a torque
    /// source without a rotor ahead of a sensor); see "Inertia compensation" in the module doc
    /// (ShaftTorque coupling only)
    pub shaft_accel_radps2: f64,
    /// shaft speed the stand measured at the end of its last tick, rad/s, positive = forward
    /// (used in [`AxleCoupling::ShaftSpeed`] coupling only: the wheel speed becomes
    /// `shaft_speed_radps / gear_ratio` at the end of the step). Not finite or beyond
    /// [`MEASURED_SURFACE_SPEED_LIMIT_MPS`] → the wheel keeps its last valid speed.
    pub shaft_speed_radps: f64,
    /// friction brake demand 0..1 (of `brake_torque_max_nm`)
    pub brake: f64,
}

/// Per-axle outputs after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxleState {
    /// wheel angular speed, rad/s, positive = rolling forward
    pub omega_radps: f64,
    /// gear_ratio·omega, rad/s: the speed setpoint for the stand
    pub shaft_speed_radps: f64,
    /// time derivative of the shaft speed over the last step, rad/s² (for the dyno's inertia
    /// feed-forward)
    pub shaft_accel_radps2: f64,
    /// the transient slip state κ' used for Fx, dimensionless
    pub slip: f64,
    /// longitudinal tyre force on the body, whole axle, N, positive = forward
    pub fx_n: f64,
    /// normal load, whole axle, N (≥ 0)
    pub fz_n: f64,
    /// applied friction brake torque, N·m (≥ 0 magnitude)
    pub brake_torque_nm: f64,
    /// brake in stick phase (wheel held at ω = 0)
    pub held: bool,
    /// road friction scale under this axle in the last sub-step (1 = the tyre's own μ)
    pub friction_scale: f64,
    /// In [`AxleCoupling::ShaftSpeed`] coupling: the torque the dyno should apply for the next
    /// tick, N·m, in the stand's dyno convention (positive acts against forward rotation, i.e.
    /// absorbs while the shaft turns forward): the load the road, the brake and the virtual
    /// driveline put on the shaft minus the dyno rotor's own inertia torque (module doc, "Load
    /// torque for torque mode"). 0 in ShaftTorque coupling.
    pub dyno_torque_setpoint_nm: f64,
}

/// Energy ledger, all in J, accumulated since construction.
///
/// Balance: `shaft_j = ΔKE + grade_j + aero_roll_j + brake_j + tyre_slip_j + gear_loss_j`, with
/// KE from [`Vehicle::kinetic_energy_j`]; `wheel_drive_j = shaft_j − gear_loss_j`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// ∫ T_shaft'·ω_shaft dt: energy delivered into the virtual driveline at the shaft (with
    /// inertia compensation, T_shaft' = T_s + J_u·α; negative = recovered by the units)
    pub shaft_j: f64,
    /// ∫ T_wheel·ω dt: energy delivered to the wheels by the driveline
    pub wheel_drive_j: f64,
    /// ∫ F_road·v dt: aerodynamic drag + rolling resistance (or coastdown) losses
    pub aero_roll_j: f64,
    /// ∫ m·g·sin θ·v dt: potential energy gained climbing (negative descending)
    pub grade_j: f64,
    /// ∫ T_brake·|ω| dt: dissipated by the friction brakes
    pub brake_j: f64,
    /// ∫ Fx·(ω·r − v) dt: tyre slip losses (plus the small elastic energy in the deflection)
    pub tyre_slip_j: f64,
    /// shaft_j − wheel_drive_j: gear losses (≥ 0)
    pub gear_loss_j: f64,
}

/// The whole vehicle after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleState {
    /// simulated time since construction, s
    pub time_s: f64,
    /// body speed over ground, m/s, positive = forward
    pub speed_mps: f64,
    /// travelled distance (signed: reversing reduces it), m
    pub distance_m: f64,
    /// mean body acceleration over the last step, m/s²
    pub accel_mps2: f64,
    /// number of valid entries in `axles`
    pub axle_count: usize,
    /// per-axle state; entries ≥ `axle_count` are zero
    pub axles: [AxleState; MAX_AXLES],
    /// energy ledger
    pub energy: Energy,
}

/// Per-axle constants derived once in the constructor so `step` does no set-up work.
#[derive(Clone, Copy, Debug)]
struct AxleConst {
    x_m: f64,
    radius_m: f64,
    inertia_eff_kgm2: f64,
    /// J_eff/r², kg: the wheel's inertia seen at the road
    wheel_mass_kg: f64,
    /// the virtual inertia J alone (without the rotor), kg·m²
    wheel_inertia_kgm2: f64,
    gear_ratio: f64,
    eta_drive: f64,
    inv_eta_overrun: f64,
    brake_max_nm: f64,
    unit_inertia_kgm2: f64,
    curve: TyreCurve,
    sigma_m: f64,
    slip_stiffness: f64,
    /// |κ'| bound at standstill: where μ first reaches 99 % of its peak (see the module doc)
    standstill_slip: f64,
    peak_mu: f64,
}

impl AxleConst {
    fn new(a: &crate::AxleParams) -> AxleConst {
        let inertia_eff_kgm2 = a.effective_inertia_kgm2();
        let (peak_slip, peak_mu) = a.tyre.curve.peak();
        // For a curve with a sharp peak this is just below κ*; for one that flattens out
        // (Burckhardt ice: max at κ = 1) it is where the force has saturated (κ ≈ 0.015), so
        // a stopped sliding tyre is not left with a σ-sized deflection to spring back from.
        let standstill_slip = a
            .tyre
            .curve
            .slip_for_mu(SATURATION_FRACTION * peak_mu)
            .unwrap_or(peak_slip)
            .min(peak_slip);
        AxleConst {
            x_m: a.x_m,
            radius_m: a.wheel_radius_m,
            inertia_eff_kgm2,
            wheel_mass_kg: inertia_eff_kgm2 / (a.wheel_radius_m * a.wheel_radius_m),
            wheel_inertia_kgm2: a.inertia_kgm2,
            gear_ratio: a.gear_ratio,
            eta_drive: a.gear_efficiency_drive,
            inv_eta_overrun: 1.0 / a.gear_efficiency_overrun,
            brake_max_nm: a.brake_torque_max_nm,
            unit_inertia_kgm2: a.unit_inertia_kgm2,
            curve: a.tyre.curve,
            sigma_m: a.tyre.relaxation_length_m,
            slip_stiffness: a.tyre.curve.slip_stiffness(),
            standstill_slip,
            peak_mu,
        }
    }

    /// |κ'| bound at speed |v|: the saturation slip at standstill, 1 above 3 m/s, smoothstep
    /// between.
    fn slip_limit(&self, speed_abs_mps: f64) -> f64 {
        let x = (speed_abs_mps / SLIP_LIMIT_FULL_ABOVE_MPS).min(1.0);
        let smooth = x * x * (3.0 - 2.0 * x);
        let full = self.standstill_slip.max(1.0);
        self.standstill_slip + (full - self.standstill_slip) * smooth
    }
}

/// Weight 1 → 0 of the low-speed damper: 1 below 1 m/s, cosine fade, 0 above 4 m/s.
fn damping_weight(speed_abs_mps: f64) -> f64 {
    if speed_abs_mps <= DAMPING_FULL_BELOW_MPS {
        1.0
    } else if speed_abs_mps >= DAMPING_NONE_ABOVE_MPS {
        0.0
    } else {
        let x = (speed_abs_mps - DAMPING_FULL_BELOW_MPS)
            / (DAMPING_NONE_ABOVE_MPS - DAMPING_FULL_BELOW_MPS);
        0.5 * (1.0 + (std::f64::consts::PI * x).cos())
    }
}

/// The virtual vehicle. Construct with [`Vehicle::new`], advance with [`Vehicle::step`].
#[derive(Clone, Debug)]
pub struct Vehicle {
    params: VehicleParams,
    state: VehicleState,
    consts: [AxleConst; MAX_AXLES],
    /// the sub-step limit actually used (≤ params.sub_step_max_s)
    sub_step_s: f64,
    /// acceleration of the last sub-step, used for the next sub-step's load transfer
    accel_for_load_mps2: f64,
    /// for 2 axles: (index of the front axle, index of the rear axle)
    front_rear: (usize, usize),
    /// for 3+ axles: Fz_i = load_coeff[i].0·m·g·cos θ + load_coeff[i].1·M_pitch, precomputed
    /// from the stiffness solve (see [`Vehicle::normal_loads`])
    load_coeff: [(f64, f64); MAX_AXLES],
    /// per-axle coupling to the stand ([`Vehicle::set_coupling`])
    couplings: [CouplingConst; MAX_AXLES],
    /// what may change while the vehicle runs ([`Vehicle::set_conditions`])
    conditions: Conditions,
}

/// An axle's coupling and the constants derived from it in [`Vehicle::set_coupling`].
#[derive(Clone, Copy, Debug, Default)]
struct CouplingConst {
    coupling: AxleCoupling,
    /// J_dyno, kg·m² (0 in ShaftTorque coupling)
    dyno_inertia_kgm2: f64,
    /// 1/(G²·J_s·β), 1/(kg·m²): the brake's smoothing speed is ω_b = T_cap·Δt·this (module doc,
    /// "Brakes in torque mode")
    brake_smoothing_per_kgm2: f64,
}

impl CouplingConst {
    /// Smoothing speed of the brake's sign for a step of `dt_s` with `capacity_nm`, rad/s at the
    /// wheel.
    fn brake_smooth_radps(&self, capacity_nm: f64, dt_s: f64) -> f64 {
        (capacity_nm * dt_s * self.brake_smoothing_per_kgm2).max(BRAKE_SMOOTH_MIN_RADPS)
    }
}

/// Longitudinal tyre force of one axle, N, from its slip state `a.slip` at wheel speed
/// `a.omega_radps` and body speed `v_mps`: `λ·Fz·μ(κ')` plus the low-speed damper, limited to
/// `λ·Fz·μ_peak` (module doc). `body_share_kg` = m·Fz/ΣFz, the body mass the tyre spring moves
/// when the wheel is held.
fn tyre_force_n(
    c: &AxleConst,
    a: &AxleState,
    fz_n: f64,
    friction_scale: f64,
    v_mps: f64,
    body_share_kg: f64,
) -> f64 {
    let v_abs = v_mps.abs();
    let damping_w = damping_weight(v_abs);
    let kappa = a.slip;
    let fz = fz_n;
    let mut fx = fz * friction_scale * c.curve.mu(kappa);
    if damping_w > 0.0 && fz > 0.0 {
        // Kelvin–Voigt damper on the deflection rate u̇ = σ·dκ'/dt (module doc):
        // k = λ·Fz·Cκ/σ, c = 2ζ√(k·M) with M the mass the tyre spring moves.
        let k_npm = friction_scale * fz * c.slip_stiffness / c.sigma_m;
        let mode_mass_kg = if a.held {
            body_share_kg
        } else {
            c.wheel_mass_kg * body_share_kg / (c.wheel_mass_kg + body_share_kg)
        };
        let damping_nspm =
            2.0 * LOW_SPEED_DAMPING_RATIO * damping_w * (k_npm * mode_mass_kg).sqrt();
        let mut deflection_rate_mps = (a.omega_radps * c.radius_m - v_mps) - v_abs * kappa;
        // At the slip clamp the deflection cannot grow further: no damper force then.
        if kappa.abs() >= c.slip_limit(v_abs) && deflection_rate_mps * kappa > 0.0 {
            deflection_rate_mps = 0.0;
        }
        fx += damping_nspm * deflection_rate_mps;
    }
    let fx_max = fz * friction_scale * c.peak_mu;
    // max/min rather than clamp: clamp panics on NaN bounds; step must be panic-free.
    fx.max(-fx_max).min(fx_max)
}

/// Where a step takes its road from.
#[derive(Clone, Copy)]
enum RoadSource<'a> {
    /// one grade, a friction scale per axle, for the whole step
    Fixed {
        grade: f64,
        friction_scale: [f64; MAX_AXLES],
    },
    /// looked up every sub-step at the CG (grade) and at each axle (friction)
    Route { route: &'a Route, cycle_grade: f64 },
}

/// A finite grade, else 0.
fn sane_grade(grade: f64) -> f64 {
    if grade.is_finite() { grade } else { 0.0 }
}

/// A friction scale within 0..=[`crate::MAX_FRICTION_SCALE`]; non-finite counts as 1 (the tyre's
/// own μ).
fn sane_friction(scale: f64) -> f64 {
    // The sub-step is sized for scales up to MAX_FRICTION_SCALE (every route zone is capped
    // there too); a larger one from a direct caller would make the tyre mode unstable.
    if scale.is_finite() {
        scale.clamp(0.0, crate::MAX_FRICTION_SCALE)
    } else {
        1.0
    }
}

impl Vehicle {
    /// A vehicle with body and wheels rolling at `initial_speed_mps` (m/s) with zero slip.
    /// Errors from [`VehicleParams::validate`], or a non-finite initial speed.
    pub fn new(params: VehicleParams, initial_speed_mps: f64) -> Result<Vehicle, ModelError> {
        params.validate()?;
        check(
            &|| Parameter::top("initial_speed_mps"),
            initial_speed_mps,
            "m/s",
            initial_speed_mps.abs() <= 200.0,
            "must be within ±200",
        )?;
        let n = params.axles.len();
        let consts: [AxleConst; MAX_AXLES] =
            std::array::from_fn(|i| AxleConst::new(&params.axles[i.min(n - 1)]));

        // Automatic sub-step limit (see module doc): ω_n·h ≤ 0.5 for the wheel–tyre mode at the
        // worst plausible load (the full weight on this axle, friction_scale up to 2), and
        // h·(road-load slope)/m ≤ 0.5 for the explicit road load.
        let weight_n = params.weight_n();
        let mut sub_step_s = params.sub_step_max_s;
        for c in consts.iter().take(n) {
            let k_max = 2.0 * weight_n * c.slip_stiffness / c.sigma_m;
            let omega_n = (k_max / c.wheel_mass_kg).sqrt();
            sub_step_s = sub_step_s.min(OMEGA_H_MAX / omega_n);
        }
        let road_slope_n_per_mps = match params.road_load {
            crate::RoadLoad::Physical {
                cd_a_m2,
                air_density_kgpm3,
                rolling_coeff,
                ..
            } => {
                rolling_coeff * weight_n / crate::SMOOTH_SIGN_SPEED_MPS
                    + air_density_kgpm3 * cd_a_m2 * 100.0
            }
            crate::RoadLoad::Coastdown {
                a_n,
                b_n_per_mps,
                c_n_per_mps2,
            } => a_n / crate::SMOOTH_SIGN_SPEED_MPS + b_n_per_mps + 2.0 * c_n_per_mps2 * 100.0,
        };
        if road_slope_n_per_mps > 0.0 {
            sub_step_s = sub_step_s.min(0.5 * params.mass_kg / road_slope_n_per_mps);
        }

        let front_rear = if n == 2 {
            if params.axles[0].x_m >= params.axles[1].x_m {
                (0, 1)
            } else {
                (1, 0)
            }
        } else {
            (0, 0)
        };

        let load_coeff = Self::load_coefficients(&params);

        let mut axles = [AxleState::default(); MAX_AXLES];
        for (a, c) in axles.iter_mut().zip(consts.iter()).take(n) {
            a.omega_radps = initial_speed_mps / c.radius_m;
            a.shaft_speed_radps = c.gear_ratio * a.omega_radps;
            a.friction_scale = 1.0;
        }
        let conditions = Conditions::configured(&params.road_load);
        let mut vehicle = Vehicle {
            params,
            state: VehicleState {
                time_s: 0.0,
                speed_mps: initial_speed_mps,
                distance_m: 0.0,
                accel_mps2: 0.0,
                axle_count: n,
                axles,
                energy: Energy::default(),
            },
            consts,
            sub_step_s,
            accel_for_load_mps2: 0.0,
            front_rear,
            load_coeff,
            couplings: [CouplingConst::default(); MAX_AXLES],
            conditions,
        };
        let mut fz = [0.0; MAX_AXLES];
        vehicle.normal_loads_into(0.0, initial_speed_mps, 0.0, &mut fz);
        for (a, f) in vehicle.state.axles.iter_mut().zip(fz.iter()).take(n) {
            a.fz_n = *f;
        }
        Ok(vehicle)
    }

    /// The stiffness solve for 3+ axles (docs/physics.md, "Normal loads and load transfer"),
    /// done once: support j (a free axle, or a bogie centre, see [`crate::TandemBogie`]) at x_j
    /// with stiffness k_j carries F_j = k_j·(z − x_j·φ), where
    /// `A·[z; φ] = [W; −M]`, `A = [Σk, −Σk·x; Σk·x, −Σk·x²]`, W = m·g·cos θ, M the pitch moment.
    /// With B = A⁻¹ (nalgebra, once): z = B00·W − B01·M, φ = B10·W − B11·M, so
    /// `F_j = k_j·(B00 − x_j·B10)·W + k_j·(x_j·B11 − B01)·M`: two coefficients per support,
    /// halved for each axle of a bogie. `step` then needs no solve at all.
    fn load_coefficients(params: &VehicleParams) -> [(f64, f64); MAX_AXLES] {
        let mut coeff = [(0.0, 0.0); MAX_AXLES];
        if params.axles.len() < 3 {
            return coeff;
        }
        let supports = params.supports();
        let (mut sk, mut skx, mut skx2) = (0.0, 0.0, 0.0);
        for &(x, k, _, _) in &supports {
            sk += k;
            skx += k * x;
            skx2 += k * x * x;
        }
        let a = Matrix2::new(sk, -skx, skx, -skx2);
        match a.try_inverse() {
            Some(b) => {
                for &(x, k, first, second) in &supports {
                    let share = if second.is_some() { 0.5 } else { 1.0 };
                    let cw = share * k * (b[(0, 0)] - x * b[(1, 0)]);
                    let cm = share * k * (x * b[(1, 1)] - b[(0, 1)]);
                    coeff[first] = (cw, cm);
                    if let Some(j) = second {
                        coeff[j] = (cw, cm);
                    }
                }
            }
            None => {
                // Unreachable after validation (support spread ≥ 0.1 m): equal split.
                let n = params.axles.len();
                coeff
                    .iter_mut()
                    .take(n)
                    .for_each(|c| *c = (1.0 / n as f64, 0.0));
            }
        }
        coeff
    }

    /// The state after the last step.
    pub fn state(&self) -> &VehicleState {
        &self.state
    }

    /// The parameters this vehicle was built with.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The largest sub-step actually used, s: `params.sub_step_max_s`, or shorter when the
    /// vehicle's stiffest mode needs it (see module doc).
    pub fn sub_step_s(&self) -> f64 {
        self.sub_step_s
    }

    /// Kinetic energy, J: ½·m·v² + Σ½·J_i'·ω_i² with J_i' = J_i + G_i²·J_unit_i (rotor inertias
    /// included, as the model carries them) in ShaftTorque coupling and J_i' = J_i in ShaftSpeed
    /// coupling, where the rotor turns on the stand and its energy is in the stand's books.
    pub fn kinetic_energy_j(&self) -> f64 {
        let v = self.state.speed_mps;
        let rot: f64 = self
            .consts
            .iter()
            .zip(self.couplings.iter())
            .zip(self.state.axles.iter())
            .take(self.state.axle_count)
            .map(|((c, cc), a)| {
                let j_kgm2 = match cc.coupling {
                    AxleCoupling::ShaftTorque => c.inertia_eff_kgm2,
                    AxleCoupling::ShaftSpeed { .. } => c.wheel_inertia_kgm2,
                };
                0.5 * j_kgm2 * a.omega_radps * a.omega_radps
            })
            .sum();
        0.5 * self.params.mass_kg * v * v + rot
    }

    /// Couples axle `axle` to its stand as `coupling` from the next step on (see the module doc,
    /// "Coupling to the stands"); switching at any time is allowed (the wheel keeps its speed;
    /// the kinetic energy's rotor term moves between the model's and the stand's books).
    ///
    /// [`AxleCoupling::ShaftSpeed`] is refused when its inertia emulation would be unstable:
    /// the loop ratio `ρ = −(J/(G²·η) − J_dyno)/(J_unit + J_dyno)` must satisfy |ρ| < 1 for both
    /// gear efficiencies (η = η_drive and 1/η_overrun), i.e. roughly `J/G² < J_unit + 2·J_dyno`;
    /// also `J_dyno` must be finite and ≥ 0 and `J_unit + J_dyno > 0`.
    pub fn set_coupling(&mut self, axle: usize, coupling: AxleCoupling) -> Result<(), ModelError> {
        if axle >= self.state.axle_count {
            return Err(ModelError::invalid(
                Parameter::at("axles", axle, "coupling"),
                axle as f64,
                "index",
                "names an axle that does not exist",
            ));
        }
        let c = &self.consts[axle];
        let derived = match coupling {
            AxleCoupling::ShaftTorque => CouplingConst::default(),
            AxleCoupling::ShaftSpeed { dyno_inertia_kgm2 } => {
                let name = || Parameter::at("axles", axle, "coupling.dyno_inertia_kgm2");
                check(
                    &name,
                    dyno_inertia_kgm2,
                    "kg·m²",
                    dyno_inertia_kgm2 >= 0.0,
                    "must be ≥ 0",
                )?;
                let stand_kgm2 = c.unit_inertia_kgm2 + dyno_inertia_kgm2;
                check(
                    &name,
                    dyno_inertia_kgm2,
                    "kg·m²",
                    stand_kgm2 > 0.0,
                    "unit_inertia_kgm2 + dyno_inertia_kgm2 must be > 0: a massless stand cannot \
                     follow a torque setpoint",
                )?;
                let g2 = c.gear_ratio * c.gear_ratio;
                // ρ = −K/J_s for the two gear directions (module doc, "Why torque mode is the
                // weaker coupling").
                let rho_drive =
                    -(c.wheel_inertia_kgm2 / (g2 * c.eta_drive) - dyno_inertia_kgm2) / stand_kgm2;
                let rho_overrun = -(c.wheel_inertia_kgm2 / (g2 * c.inv_eta_overrun)
                    - dyno_inertia_kgm2)
                    / stand_kgm2;
                let rho_abs = rho_drive.abs().max(rho_overrun.abs());
                if rho_abs.is_nan() || rho_abs >= 1.0 {
                    return Err(ModelError::invalid(
                        Parameter::at("axles", axle, "coupling (inertia loop ratio |ρ|)"),
                        rho_abs,
                        "-",
                        "torque-mode inertia emulation would be unstable: need \
                         |J/(G²·η) − J_dyno| < unit_inertia_kgm2 + J_dyno",
                    ));
                }
                let beta = 0.5 * (1.0 + rho_drive.min(rho_overrun));
                CouplingConst {
                    coupling,
                    dyno_inertia_kgm2,
                    brake_smoothing_per_kgm2: 1.0 / (g2 * stand_kgm2 * beta),
                }
            }
        };
        self.couplings[axle] = derived;
        if derived.coupling == AxleCoupling::ShaftTorque {
            self.state.axles[axle].dyno_torque_setpoint_nm = 0.0;
        }
        Ok(())
    }

    /// The conditions now (as configured until [`Vehicle::set_conditions`]).
    pub fn conditions(&self) -> Conditions {
        self.conditions
    }

    /// Changes the conditions from the next step on. Refused, with nothing changed, outside
    /// their ranges ([`Conditions`]). No allocation.
    pub fn set_conditions(&mut self, c: Conditions) -> Result<(), ConditionsError> {
        c.check(&self.params.road_load)?;
        if let crate::RoadLoad::Physical { wind_mps, .. } = &mut self.params.road_load {
            *wind_mps = c.wind_mps;
        }
        self.conditions = c;
        Ok(())
    }

    /// The coupling of axle `axle`; `None` beyond the axle count.
    pub fn coupling(&self, axle: usize) -> Option<AxleCoupling> {
        (axle < self.state.axle_count).then(|| self.couplings[axle].coupling)
    }

    /// Normal loads per axle, N, for body acceleration `accel_mps2`, speed `speed_mps` (for the
    /// aero pitch moment) and `grade` (rise/run); writes min(out.len(), axle count) entries.
    ///
    /// 1 axle carries m·g·cos θ. 2 axles: the exact statics (docs/physics.md, "Normal loads and
    /// load transfer"),
    /// `Fz_f = [m·g·cos θ·l_r − m·(a + g·sin θ)·h − F_aero·h]/L`, `Fz_r = m·g·cos θ − Fz_f`.
    /// 3+ axles are statically indeterminate: axle i carries k_i·(z − x_i·φ) (suspension heave z,
    /// pitch φ) and the 2×2 system
    /// `[Σk, −Σk·x; Σk·x, −Σk·x²]·[z; φ] = [m·g·cos θ; −(m(a + g sin θ)·h + F_aero·h)]`
    /// (vertical force and pitch-moment balance about the CG) is solved with nalgebra (its
    /// inverse once, at construction). A tandem bogie is one support at its centre with the
    /// summed stiffness, its load split 50/50 ([`crate::TandemBogie`]). Negative loads (a
    /// lifted axle) are set to 0 and the rest scaled to keep Σ Fz = m·g·cos θ.
    pub fn normal_loads(&self, accel_mps2: f64, speed_mps: f64, grade: f64, out: &mut [f64]) {
        let mut fz = [0.0; MAX_AXLES];
        self.normal_loads_into(accel_mps2, speed_mps, grade, &mut fz);
        for (o, f) in out.iter_mut().zip(fz.iter()).take(self.state.axle_count) {
            *o = *f;
        }
    }

    fn normal_loads_into(
        &self,
        accel_mps2: f64,
        speed_mps: f64,
        grade: f64,
        fz: &mut [f64; MAX_AXLES],
    ) {
        let p = &self.params;
        let n = self.state.axle_count;
        let accel_mps2 = if accel_mps2.is_finite() {
            accel_mps2
        } else {
            0.0
        };
        let speed_mps = if speed_mps.is_finite() {
            speed_mps
        } else {
            0.0
        };
        let grade = if grade.is_finite() { grade } else { 0.0 };
        // θ = atan(grade): cos θ = 1/√(1+g²), sin θ = g/√(1+g²).
        let cos_theta = 1.0 / (1.0 + grade * grade).sqrt();
        let sin_theta = grade * cos_theta;
        let m = p.mass_kg;
        let h = p.cg_height_m;
        let weight_normal_n = m * GRAVITY_MPS2 * cos_theta;
        // Pitch moment about the ground under the CG from inertia, the slope component of
        // gravity and drag (acting at CG height): it unloads the front when positive.
        let pitch_nm = m * (accel_mps2 + GRAVITY_MPS2 * sin_theta) * h
            + p.road_load.aero_force_n(speed_mps) * self.conditions.road_load_scale * h;
        fz.iter_mut().for_each(|f| *f = 0.0);
        match n {
            1 => fz[0] = weight_normal_n,
            2 => {
                let (f, r) = self.front_rear;
                let lf_m = self.consts[f].x_m;
                let lr_m = -self.consts[r].x_m;
                let wheelbase_m = lf_m + lr_m;
                fz[f] = (weight_normal_n * lr_m - pitch_nm) / wheelbase_m;
                fz[r] = weight_normal_n - fz[f];
            }
            _ => {
                for (f, &(cw, cm)) in fz.iter_mut().zip(self.load_coeff.iter()).take(n) {
                    *f = cw * weight_normal_n + cm * pitch_nm;
                }
            }
        }
        // A lifted axle cannot pull the road: clamp at 0 and renormalise the rest.
        let positive_sum_n: f64 = fz.iter().take(n).map(|f| f.max(0.0)).sum();
        if fz.iter().take(n).any(|f| *f < 0.0) {
            if positive_sum_n > 0.0 {
                let scale = weight_normal_n / positive_sum_n;
                fz.iter_mut().take(n).for_each(|f| *f = f.max(0.0) * scale);
            } else {
                fz.iter_mut()
                    .take(n)
                    .for_each(|f| *f = weight_normal_n / n as f64);
            }
        }
    }
}
