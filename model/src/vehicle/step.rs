//! Stepping the vehicle: the public step functions (plain road, per-axle friction, a route),
//! the sub-step loop and the dyno setpoints it leaves for the stands. The equations are the
//! module's (docs/physics.md); this file is their integration in time.

use super::*;

impl Vehicle {
    /// Advances the vehicle by `dt_s` (s) on `road` with one input per axle. Panic-free and
    /// allocation-free: extra inputs are ignored, missing ones are zero torque and no brake;
    /// non-finite inputs count as zero (a non-finite friction scale as 1); a non-positive or
    /// non-finite `dt_s` does nothing. Uses ceil(dt/h_max) equal sub-steps (at most 100 000).
    pub fn step(&mut self, dt_s: f64, road: Road, inputs: &[AxleInput]) {
        let friction_scale = [sane_friction(road.friction_scale); MAX_AXLES];
        self.step_from(
            dt_s,
            RoadSource::Fixed {
                grade: sane_grade(road.grade),
                friction_scale,
            },
            inputs,
        );
    }

    /// As [`Vehicle::step`], with a friction scale per axle (`friction_scale[i]` multiplies axle
    /// i's μ; missing entries are 1, non-finite ones 1, negative ones 0) and one `grade`
    /// (rise/run) for the body — for a plant that works out the road under each axle itself.
    pub fn step_with_axle_friction(
        &mut self,
        dt_s: f64,
        grade: f64,
        friction_scale: &[f64],
        inputs: &[AxleInput],
    ) {
        let mut scales = [1.0; MAX_AXLES];
        for (s, f) in scales.iter_mut().zip(friction_scale) {
            *s = sane_friction(*f);
        }
        self.step_from(
            dt_s,
            RoadSource::Fixed {
                grade: sane_grade(grade),
                friction_scale: scales,
            },
            inputs,
        );
    }

    /// As [`Vehicle::step`], on a [`Route`]: every sub-step takes the grade at the CG's route
    /// distance ([`VehicleState::distance_m`]; the route's profile if it has one, else
    /// `cycle_grade`, rise/run) and each axle's friction scale at the axle's own position
    /// `distance_m + x_m`, for that axle's tyre (so the front axle enters an ice patch first).
    /// Allocation-free: the route lookups are binary searches.
    pub fn step_on_route(
        &mut self,
        dt_s: f64,
        route: &Route,
        cycle_grade: f64,
        inputs: &[AxleInput],
    ) {
        self.step_from(
            dt_s,
            RoadSource::Route {
                route,
                cycle_grade: sane_grade(cycle_grade),
            },
            inputs,
        );
    }

    /// Route position of axle `index` (m): the CG's distance plus the axle's `x_m`; `None` for
    /// an index beyond the axle count.
    pub fn axle_position_m(&self, index: usize) -> Option<f64> {
        (index < self.state.axle_count).then(|| self.state.distance_m + self.consts[index].x_m)
    }

    fn step_from(&mut self, dt_s: f64, road: RoadSource, inputs: &[AxleInput]) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let n = self.state.axle_count;
        // (1 − 1e-12) so dt = k·h_max gives k sub-steps despite rounding.
        let sub_steps = ((dt_s / self.sub_step_s) * (1.0 - 1e-12))
            .ceil()
            .clamp(1.0, MAX_SUB_STEPS);
        let h_s = dt_s / sub_steps;
        let sub_steps = sub_steps as usize;

        // Per-axle inputs for the whole step. ShaftTorque coupling: the compensated shaft
        // torque T_s + J_u·α is the unit's own torque (α measured by the stand over the same
        // sample). ShaftSpeed coupling: the wheel speed at the end of the step is the measured
        // shaft speed / G (the last valid one if the measurement is missing or implausible);
        // over the step it is interpolated linearly from the current one.
        let mut shaft_torque_nm = [0.0; MAX_AXLES];
        let mut brake_capacity_nm = [0.0; MAX_AXLES];
        let mut omega_start_radps = [0.0; MAX_AXLES];
        let mut omega_end_radps: [Option<f64>; MAX_AXLES] = [None; MAX_AXLES];
        let mut brake_smooth_radps = [BRAKE_SMOOTH_MIN_RADPS; MAX_AXLES];
        for i in 0..n {
            let c = &self.consts[i];
            let given = inputs.get(i).copied();
            let input = given.unwrap_or_default();
            let t_s = if input.shaft_torque_nm.is_finite() {
                input.shaft_torque_nm
            } else {
                0.0
            };
            let brake = if input.brake.is_finite() {
                input.brake.clamp(0.0, 1.0)
            } else {
                0.0
            };
            let accel_radps2 = if input.shaft_accel_radps2.is_finite() {
                input.shaft_accel_radps2
            } else {
                0.0
            };
            shaft_torque_nm[i] = t_s + c.unit_inertia_kgm2 * accel_radps2;
            brake_capacity_nm[i] = brake * c.brake_max_nm;
            omega_start_radps[i] = self.state.axles[i].omega_radps;
            if let AxleCoupling::ShaftSpeed { .. } = self.couplings[i].coupling {
                let measured_radps =
                    given
                        .map(|x| x.shaft_speed_radps / c.gear_ratio)
                        .filter(|w| {
                            w.is_finite()
                                && (w * c.radius_m).abs() <= MEASURED_SURFACE_SPEED_LIMIT_MPS
                        });
                omega_end_radps[i] = Some(measured_radps.unwrap_or(omega_start_radps[i]));
                brake_smooth_radps[i] =
                    self.couplings[i].brake_smooth_radps(brake_capacity_nm[i], dt_s);
            }
        }
        let speed_start_mps = self.state.speed_mps;

        for k in 0..sub_steps {
            // ShaftSpeed axles: the imposed wheel speed at the end of this sub-step (exactly the
            // measured one at the end of the step).
            let mut imposed_radps: [Option<f64>; MAX_AXLES] = [None; MAX_AXLES];
            for (imposed, (end, start)) in imposed_radps
                .iter_mut()
                .zip(omega_end_radps.iter().zip(omega_start_radps.iter()))
                .take(n)
            {
                *imposed = end.map(|end| {
                    if k + 1 == sub_steps {
                        end
                    } else {
                        start + (end - start) * ((k + 1) as f64 / sub_steps as f64)
                    }
                });
            }
            let (grade, friction_scale) = match road {
                RoadSource::Fixed {
                    grade,
                    friction_scale,
                } => {
                    let global = self.conditions.friction_scale;
                    (grade, friction_scale.map(|f| f * global))
                }
                RoadSource::Route { route, cycle_grade } => {
                    let x_m = self.state.distance_m;
                    let grade = sane_grade(route.grade_at(x_m).unwrap_or(cycle_grade));
                    let mut scales = [1.0; MAX_AXLES];
                    let global = self.conditions.friction_scale;
                    for (s, c) in scales.iter_mut().zip(self.consts.iter()).take(n) {
                        *s =
                            sane_friction(route.friction_scale_at(x_m + c.x_m, c.peak_mu) * global);
                    }
                    (grade, scales)
                }
            };
            self.sub_step(
                h_s,
                grade,
                &friction_scale,
                &shaft_torque_nm,
                &brake_capacity_nm,
                &imposed_radps,
                &brake_smooth_radps,
            );
        }

        for (i, a) in self.state.axles.iter_mut().enumerate().take(n) {
            let g = self.consts[i].gear_ratio;
            a.shaft_speed_radps = g * a.omega_radps;
            a.shaft_accel_radps2 = g * (a.omega_radps - omega_start_radps[i]) / dt_s;
        }
        self.state.accel_mps2 = (self.state.speed_mps - speed_start_mps) / dt_s;
        self.state.time_s += dt_s;
        self.update_dyno_setpoints(&brake_capacity_nm, &brake_smooth_radps);
    }

    /// The torque-mode load torque for every ShaftSpeed axle from the state at the end of the
    /// step (module doc, "Load torque for torque mode"):
    /// `T_dy* = (J·α̂/G + Fx·r + T_b)/(G·η) − J_dyno·α̂`, α̂ = `shaft_accel_radps2`.
    fn update_dyno_setpoints(
        &mut self,
        brake_capacity_nm: &[f64; MAX_AXLES],
        brake_smooth_radps: &[f64; MAX_AXLES],
    ) {
        let n = self.state.axle_count;
        let m = self.params.mass_kg;
        let v = self.state.speed_mps;
        let normal_sum_n: f64 = self.state.axles.iter().take(n).map(|a| a.fz_n).sum();
        for i in 0..n {
            let cc = &self.couplings[i];
            let a = &self.state.axles[i];
            let setpoint_nm = match cc.coupling {
                AxleCoupling::ShaftTorque => 0.0,
                AxleCoupling::ShaftSpeed { .. } => {
                    let c = &self.consts[i];
                    let body_share_kg = if normal_sum_n > 0.0 {
                        m * a.fz_n / normal_sum_n
                    } else {
                        0.0
                    };
                    let fx = tyre_force_n(c, a, a.fz_n, a.friction_scale, v, body_share_kg);
                    let t_brake_nm =
                        brake_capacity_nm[i] * (a.omega_radps / brake_smooth_radps[i]).tanh();
                    let alpha_shaft_radps2 = a.shaft_accel_radps2;
                    let t_wheel_nm = c.wheel_inertia_kgm2 * alpha_shaft_radps2 / c.gear_ratio
                        + fx * c.radius_m
                        + t_brake_nm;
                    let eta = if t_wheel_nm * a.omega_radps >= 0.0 {
                        c.eta_drive
                    } else {
                        c.inv_eta_overrun
                    };
                    t_wheel_nm / (c.gear_ratio * eta) - cc.dyno_inertia_kgm2 * alpha_shaft_radps2
                }
            };
            self.state.axles[i].dyno_torque_setpoint_nm = setpoint_nm;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn sub_step(
        &mut self,
        h_s: f64,
        grade: f64,
        friction_scale: &[f64; MAX_AXLES],
        shaft_torque_nm: &[f64; MAX_AXLES],
        brake_capacity_nm: &[f64; MAX_AXLES],
        imposed_omega_radps: &[Option<f64>; MAX_AXLES],
        brake_smooth_radps: &[f64; MAX_AXLES],
    ) {
        let n = self.state.axle_count;
        let m = self.params.mass_kg;
        let cos_theta = 1.0 / (1.0 + grade * grade).sqrt();
        let sin_theta = grade * cos_theta;
        let v = self.state.speed_mps;

        let mut fz_n = [0.0; MAX_AXLES];
        self.normal_loads_into(self.accel_for_load_mps2, v, grade, &mut fz_n);
        let normal_sum_n = m * GRAVITY_MPS2 * cos_theta;

        let mut fx_n = [0.0; MAX_AXLES];
        let mut omega_new = [0.0; MAX_AXLES];
        let mut energy = self.state.energy;

        for i in 0..n {
            let c = &self.consts[i];
            let a = &mut self.state.axles[i];
            let omega = a.omega_radps;
            let r = c.radius_m;
            let fz = fz_n[i];
            let friction_scale = friction_scale[i];
            a.friction_scale = friction_scale;

            // Tyre force from the slip state.
            let fx = tyre_force_n(c, a, fz, friction_scale, v, m * fz / normal_sum_n);
            fx_n[i] = fx;

            let capacity = brake_capacity_nm[i];
            let (t_shaft, t_wheel, t_brake_signed) = match imposed_omega_radps[i] {
                None => {
                    // Wheel torque through the gear; efficiency by the direction of shaft power.
                    let t_shaft = shaft_torque_nm[i];
                    let eta = if t_shaft * omega >= 0.0 {
                        c.eta_drive
                    } else {
                        c.inv_eta_overrun
                    };
                    let t_wheel = c.gear_ratio * eta * t_shaft;

                    // Implicit Coulomb brake: ω* is the speed without brake; holding needs
                    // |T_req| = |J·ω*/h| ≤ capacity.
                    let t_other = t_wheel - fx * r;
                    let omega_free = omega + h_s * t_other / c.inertia_eff_kgm2;
                    let t_brake_signed;
                    if capacity > 0.0 && omega_free.abs() * c.inertia_eff_kgm2 <= h_s * capacity {
                        omega_new[i] = 0.0;
                        t_brake_signed = omega_free * c.inertia_eff_kgm2 / h_s;
                        a.held = true;
                    } else {
                        let sign = if omega_free >= 0.0 { 1.0 } else { -1.0 };
                        t_brake_signed = sign * capacity;
                        omega_new[i] = omega_free - h_s * t_brake_signed / c.inertia_eff_kgm2;
                        a.held = false;
                    }
                    (t_shaft, t_wheel, t_brake_signed)
                }
                Some(omega_imposed) => {
                    // The stand's speed, imposed: the driveline must deliver to the wheel what
                    // moves it so, J·ω̇ + Fx·r + T_b, and takes that through the gear from the
                    // shaft (η by the direction of the wheel power). The brake is a smoothed
                    // Coulomb torque (module doc, "Brakes in torque mode"): no stick phase.
                    omega_new[i] = omega_imposed;
                    let omega_mean = 0.5 * (omega + omega_imposed);
                    let t_brake_signed = capacity * (omega_mean / brake_smooth_radps[i]).tanh();
                    let t_wheel = c.wheel_inertia_kgm2 * (omega_imposed - omega) / h_s
                        + fx * r
                        + t_brake_signed;
                    let eta = if t_wheel * omega_mean >= 0.0 {
                        c.eta_drive
                    } else {
                        c.inv_eta_overrun
                    };
                    a.held = false;
                    (t_wheel / (c.gear_ratio * eta), t_wheel, t_brake_signed)
                }
            };
            a.brake_torque_nm = t_brake_signed.abs();
            a.fx_n = fx;
            a.fz_n = fz;

            // Ledger with the sub-step's mean wheel speed (exact for this scheme).
            let omega_mean = 0.5 * (omega + omega_new[i]);
            let p_shaft_j = h_s * t_shaft * c.gear_ratio * omega_mean;
            let p_wheel_j = h_s * t_wheel * omega_mean;
            energy.shaft_j += p_shaft_j;
            energy.wheel_drive_j += p_wheel_j;
            energy.gear_loss_j += p_shaft_j - p_wheel_j;
            energy.brake_j += h_s * t_brake_signed * omega_mean;
        }

        // Body.
        let fx_sum_n: f64 = fx_n.iter().take(n).sum();
        let road_n =
            self.params.road_load.force_n(v, normal_sum_n) * self.conditions.road_load_scale;
        let grade_n = m * GRAVITY_MPS2 * sin_theta;
        let accel_mps2 = (fx_sum_n - road_n - grade_n) / m;
        let v_new = v + h_s * accel_mps2;
        let v_mean = 0.5 * (v + v_new);
        self.state.speed_mps = v_new;
        self.state.distance_m += h_s * v_mean;
        self.accel_for_load_mps2 = accel_mps2;
        energy.aero_roll_j += h_s * road_n * v_mean;
        energy.grade_j += h_s * grade_n * v_mean;

        // Slip states with the new speeds, implicit in |v|·κ'.
        let v_new_abs = v_new.abs();
        for i in 0..n {
            let c = &self.consts[i];
            let a = &mut self.state.axles[i];
            let omega_mean = 0.5 * (a.omega_radps + omega_new[i]);
            energy.tyre_slip_j += h_s * fx_n[i] * (omega_mean * c.radius_m - v_mean);
            a.omega_radps = omega_new[i];
            let slip_velocity_mps = omega_new[i] * c.radius_m - v_new;
            let kappa = (a.slip + h_s / c.sigma_m * slip_velocity_mps)
                / (1.0 + h_s * v_new_abs / c.sigma_m);
            let limit = c.slip_limit(v_new_abs);
            a.slip = kappa.max(-limit).min(limit);
        }
        self.state.energy = energy;
    }
}
