//! The physically plausible range of every open-ended physical key: a value outside it is a
//! typo or a unit slip (grams for kilograms, watts for kilowatts), and it would not only give
//! nonsense but can make the tick slow beyond its period (a 1e-300 kg vehicle needs sub-steps
//! so short that one tick takes 25 ms). `hilrig check` and every command that loads a rig refuse
//! such a value, naming the key and the range.
//!
//! Each range spans from well below the smallest to well above the largest machine a stand
//! could hold (a scale model to the heaviest haul truck), so every rig in this repository
//! passes with a wide margin; the README's table "Plausible ranges" lists them. Keys with a
//! closed range of their own (rates, time constants, radii, ratios, efficiencies) keep it in
//! their resolver.

/// An inclusive range a physical value must lie in, in the unit its key is written in.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plausible {
    /// Smallest plausible value.
    pub(crate) min: f64,
    /// Largest plausible value.
    pub(crate) max: f64,
    /// The key's unit, as errors show it.
    pub(crate) unit: &'static str,
}

impl Plausible {
    /// Whether `v` lies in the range.
    pub(crate) fn holds(&self, v: f64) -> bool {
        (self.min..=self.max).contains(&v)
    }

    /// "between 1 and 1000000 kg (the plausible range)", for an error.
    pub(crate) fn rule(&self) -> String {
        format!(
            "between {} and {} {} (the plausible range)",
            self.min, self.max, self.unit
        )
    }
}

/// `[vehicle] mass_kg`: a 1 kg scale model up to 1 000 t, the model's own limit (the heaviest
/// haul trucks weigh about 600 t loaded; the repo's mining truck is 237 t).
pub(crate) const VEHICLE_MASS_KG: Plausible = Plausible {
    min: 1.0,
    max: 1.0e6,
    unit: "kg",
};

/// `[vehicle] cg_height_m`: on the road up to 10 m, the model's own limit (a haul truck's
/// centre of gravity is below 3 m).
pub(crate) const CG_HEIGHT_M: Plausible = Plausible {
    min: 0.0,
    max: 10.0,
    unit: "m",
};

/// `[vehicle] cd_a_m2`: none up to 100 m² (a haul truck's frontal area is about 50 m², the
/// repo's is 45 m² with Cd).
pub(crate) const CD_A_M2: Plausible = Plausible {
    min: 0.0,
    max: 100.0,
    unit: "m²",
};

/// `[[axle]] inertia_kgm2`: a 10 g ring of the smallest wheel radius, 0.1 m (1e-4 kg·m²), up
/// to 1e5 kg·m², over five times the repo's largest (the mining truck's dual rear wheels,
/// 18 000 kg·m²).
pub(crate) const AXLE_INERTIA_KGM2: Plausible = Plausible {
    min: 1.0e-4,
    max: 1.0e5,
    unit: "kg·m²",
};

/// `[[axle]] brake_torque_max_nm`: none up to 1e6 N·m, above the repo's largest (the mining
/// truck's rear axle, 600 000 N·m).
pub(crate) const BRAKE_TORQUE_NM: Plausible = Plausible {
    min: 0.0,
    max: 1.0e6,
    unit: "N·m",
};

/// `[[axle]] stiffness_rel`: the axle's share in the load split of 3+ axles relative to the
/// others; a hundredfold either way is already a rigid or a missing suspension.
pub(crate) const STIFFNESS_REL: Plausible = Plausible {
    min: 0.01,
    max: 100.0,
    unit: "",
};

/// Power-unit and dyno rotor inertias (`inertia_kgm2`, `rotor_inertia_kgm2`, `[unit.dyno]
/// inertia_kgm2`): a small servo's 1e-4 kg·m² up to 1 000 kg·m², fifty times the repo's
/// largest (the mining truck's wheel motor, 20 kg·m²).
pub(crate) const ROTOR_INERTIA_KGM2: Plausible = Plausible {
    min: 1.0e-4,
    max: 1.0e3,
    unit: "kg·m²",
};

/// `peak_torque_nm`: 0.1 N·m (a small servo) up to 1e5 N·m, over three times the repo's
/// largest (the mining truck's wheel motor, 28 000 N·m).
pub(crate) const UNIT_TORQUE_NM: Plausible = Plausible {
    min: 0.1,
    max: 1.0e5,
    unit: "N·m",
};

/// `regen_torque_max_nm`: as [`UNIT_TORQUE_NM`], and 0 is no regeneration.
pub(crate) const REGEN_TORQUE_NM: Plausible = Plausible {
    min: 0.0,
    max: 1.0e5,
    unit: "N·m",
};

/// `torque_limit_nm`, the plausibility limit of a unit's answers: as [`UNIT_TORQUE_NM`] with
/// room for the default margin over the peak torque.
pub(crate) const TORQUE_LIMIT_NM: Plausible = Plausible {
    min: 0.1,
    max: 1.0e6,
    unit: "N·m",
};

/// A dyno's torque (`[unit.dyno] torque_max_nm`): twice the largest unit torque, since a
/// speed-controlled dyno needs more than the unit it loads (its default is twice the unit's).
pub(crate) const DYNO_TORQUE_NM: Plausible = Plausible {
    min: 0.1,
    max: 2.0e5,
    unit: "N·m",
};

/// `max_power_kw`: 100 W up to 20 MW, over eight times the repo's largest (the mining
/// truck's 2 400 kW).
pub(crate) const POWER_KW: Plausible = Plausible {
    min: 0.1,
    max: 2.0e4,
    unit: "kW",
};

/// `[unit.dyno] power_max_kw`: twice [`POWER_KW`] (its default is 1.5 times the unit's).
pub(crate) const DYNO_POWER_KW: Plausible = Plausible {
    min: 0.1,
    max: 4.0e4,
    unit: "kW",
};

/// Speeds of a shaft (`max_speed_rpm`, `speed_limit_rpm`): 10 rpm (a direct-drive hub motor
/// of a slow machine turns a few hundred) up to 100 000 rpm, a high-speed machine's (the repo's
/// fastest is 13 000 rpm).
pub(crate) const SHAFT_SPEED_RPM: Plausible = Plausible {
    min: 10.0,
    max: 1.0e5,
    unit: "rpm",
};

/// `[[unit]] safe_ramp_radps2`: the ramp to standstill in the safe state, from 0.1 rad/s² (an
/// hour from 13 000 rpm) up to 1e5 rad/s² (a servo stopping in milliseconds).
pub(crate) const SAFE_RAMP_RADPS2: Plausible = Plausible {
    min: 0.1,
    max: 1.0e5,
    unit: "rad/s²",
};
