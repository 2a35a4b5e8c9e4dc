//! How each recorded type is recorded: one table per type, next to the others, each field with
//! its unit and meaning (the JSON Schema's `description`).
//!
//! What differs from run to run by design stays out of the tables, so a lockstep run's
//! recording is bit-for-bit repeatable: the unit's own clock (`answered_ns`) and the session id
//! (`session_id`, recorded once in the metadata, [`meta::SESSION_ID`](super::meta::SESSION_ID)).
//!
//! Every table lists its type's fields in declaration order and names the ones that are not
//! recorded (padding, the unit's own clock); both are checked when this crate compiles, so a
//! field added to a wire type cannot go unrecorded by oversight. Each table is also a struct of
//! its fields by name ([`PLANT_STATE`]`.speed_mps`), for readers that take one column.

use super::{Field, Recorded, ToValue};
use crate::{AxleCommand, AxleFeedback, PlantEnergy, PlantState, PlantTiming, RigEvent, RigStatus};

/// One table: the struct of field handles, its constant, the [`Recorded`] impl, and the
/// compile-time checks (every field listed or skipped; listed in declaration order).
macro_rules! recorded {
    (
        $(#[$doc:meta])*
        $table:ident: $fields:ident = $ty:ident as $schema:literal {
            $($field:ident: $description:literal,)*
        }
        not recorded: [$($skipped:ident),*]
    ) => {
        #[doc = concat!("The recorded fields of [`", stringify!($ty), "`], by name.")]
        #[derive(Clone, Copy, Debug)]
        pub struct $fields {
            $(
                #[doc = concat!(
                    "[`", stringify!($ty), "::", stringify!($field), "`] — ", $description
                )]
                pub $field: Field<$ty>,
            )*
        }

        $(#[$doc])*
        pub const $table: $fields = $fields {
            $(
                $field: Field {
                    name: stringify!($field),
                    description: $description,
                    get: |sample: &$ty| ToValue::to_value(&sample.$field),
                },
            )*
        };

        impl Recorded for $ty {
            const SCHEMA_NAME: &'static str = $schema;
            const FIELDS: &'static [Field<Self>] = &[$($table.$field),*];
        }

        const _: () = {
            // Every field of the type is recorded or said not to be: a new field fails here.
            #[allow(dead_code)]
            fn every_field_is_named(sample: $ty) {
                let $ty { $($field: _,)* $($skipped: _,)* } = sample;
            }
            // In declaration order (the order of the messages' fields).
            let offsets = [$(core::mem::offset_of!($ty, $field)),*];
            let mut i = 1;
            while i < offsets.len() {
                assert!(
                    offsets[i - 1] < offsets[i],
                    concat!(stringify!($ty), ": fields listed out of declaration order")
                );
                i += 1;
            }
        };
    };
}

recorded! {
    /// How [`PlantState`] is recorded: on [`topic::PLANT_STATE`](super::topic::PLANT_STATE), every tick.
    PLANT_STATE: PlantStateFields = PlantState as "hilrig.PlantState" {
        tick: "plant tick",
        time_s: "s",
        rig_state: "0 idle, 1 armed, 2 running, 3 stopping, 4 stopped, 5 fault",
        axle_count: "",
        speed_mps: "m/s",
        distance_m: "m",
        accel_mps2: "m/s²",
        grade: "rise/run, positive uphill",
        pedal: "0..1",
        brake: "0..1",
        target_speed_mps: "m/s, from the cycle",
        deadline_misses: "periods",
        late_feedback: "unit answers",
    }
    not recorded: []
}

recorded! {
    /// How [`AxleCommand`] is recorded: on each axle's
    /// [`topic::axle_command`](super::topic::axle_command), every tick.
    AXLE_COMMAND: AxleCommandFields = AxleCommand as "hilrig.AxleCommand" {
        tick: "plant tick",
        time_s: "s",
        rig_state: "0 idle, 1 armed, 2 running, 3 stopping, 4 stopped, 5 fault",
        axle_index: "",
        shaft_speed_setpoint_radps: "rad/s",
        shaft_accel_setpoint_radps2: "rad/s²",
        pedal: "0..1",
        regen: "0..1",
        brake: "0..1",
        omega_radps: "rad/s, wheel",
        slip: "transient longitudinal slip",
        fx_n: "N, tyre force on the body, whole axle",
        fz_n: "N, normal load, whole axle",
        brake_torque_nm: "N·m",
        shaft_torque_used_nm: "N·m, torque the plant integrated",
        dyno_torque_setpoint_nm: "N·m, torque mode: load on the shaft, positive absorbing",
        dyno_mode: "0 speed, 1 torque",
        pu_torque_limit_nm: "N·m, symmetric limit on the unit's torque from the DC link's power flow (motoring and regenerating); null = not limited",
    }
    not recorded: [reserved, session_id]
}

recorded! {
    /// How [`AxleFeedback`] is recorded: on each driven axle's
    /// [`topic::axle_feedback`](super::topic::axle_feedback), the answers the plant consumed.
    AXLE_FEEDBACK: AxleFeedbackFields = AxleFeedback as "hilrig.AxleFeedback" {
        tick_echo: "plant tick answered",
        status: "bits: 1 tracking, 2 watchdog, 4 safe state, 8 fault",
        unit_index: "",
        shaft_speed_radps: "rad/s",
        shaft_torque_nm: "N·m, positive driving",
        shaft_accel_radps2: "rad/s², measured over the tick",
        shaft_speed_setpoint_radps: "rad/s",
        pu_torque_request_nm: "N·m",
        pu_torque_nm: "N·m",
        dyno_torque_nm: "N·m, positive absorbing",
        dyno_energy_absorbed_j: "J",
        dyno_energy_motoring_j: "J",
        pu_electrical_power_w: "W, drawn from the supply over the tick, positive drawn, negative returned; null = the unit does not know it",
        consumed_tick: "plant tick whose step used this answer (> tick_echo + 1: reused late)",
    }
    not recorded: [answered_ns, session_id]
}

recorded! {
    /// How [`PlantTiming`] is recorded: on [`topic::PLANT_TIMING`](super::topic::PLANT_TIMING).
    PLANT_TIMING: PlantTimingFields = PlantTiming as "hilrig.PlantTiming" {
        tick: "plant tick",
        time_s: "s",
        deadline_misses: "periods missed so far",
        late_feedback: "late answers so far, per unit index",
        wake_lateness_max_ns: "ns",
        compute_max_ns: "ns",
        round_trip_max_ns: "ns",
    }
    not recorded: []
}

recorded! {
    /// How [`PlantEnergy`] is recorded: on [`topic::PLANT_ENERGY`](super::topic::PLANT_ENERGY),
    /// every tick of a rig with `[energy]` equipment.
    PLANT_ENERGY: PlantEnergyFields = PlantEnergy as "hilrig.PlantEnergy" {
        tick: "plant tick",
        time_s: "s",
        dc_link_voltage_v: "V, DC link",
        genset_command_w: "W, the genset's power command",
        genset_power_w: "W, electrical power the genset delivered to the link, mean over the tick",
        fuel_power_w: "W, fuel power burnt (lower heating value), mean over the tick",
        storage_power_w: "W, at the storage terminals, positive discharging into the link; 0 without storage",
        storage_soc: "0..1, storage state of charge; null without storage",
        brake_resistor_power_w: "W, dissipated in the brake resistor, mean over the tick",
        units_power_w: "W, net electrical power of all units, positive drawn from the link",
        unit_power_w: "W per unit index, positive drawn from the link",
        motoring_scale: "0..1, share of their demand the motoring units may draw next tick (1 = not limited)",
        generating_scale: "0..1, share of their demand the regenerating units may return next tick (1 = not limited)",
        fuel_j: "J, fuel energy burnt so far",
        delivered_j: "J, energy delivered to the units so far",
        recuperated_j: "J, energy the units returned so far",
        stored_j: "J, change of stored energy (DC link and storage) so far",
        dissipated_j: "J, genset, storage and brake-resistor losses so far",
        unserved_j: "J, energy the units drew from an empty link so far (0 unless it collapsed)",
    }
    not recorded: []
}

recorded! {
    /// How [`RigStatus`] is recorded: on [`topic::RIG_STATUS`](super::topic::RIG_STATUS), at every state change.
    RIG_STATUS: RigStatusFields = RigStatus as "hilrig.RigStatus" {
        state: "0 idle, 1 armed, 2 running, 3 stopping, 4 stopped, 5 fault",
        fault_count: "",
        tick: "plant tick",
        time_s: "s",
        reason: "",
    }
    not recorded: []
}

recorded! {
    /// How [`RigEvent`] is recorded: on [`topic::RIG_EVENTS`](super::topic::RIG_EVENTS).
    RIG_EVENT: RigEventFields = RigEvent as "hilrig.RigEvent" {
        tick: "plant tick",
        time_s: "s",
        kind: "1 limit warn, 2 limit shutdown, 3 answer rejected, 4 unit lost, 5 unit ended, 6 stop request, 7 stop timeout, 8 overrun, 9 parameter set (channel: key, value: new, threshold: old), 10 plan step ended",
        reaction: "0 warn, 1 controlled stop, 2 torque-off",
        unit_index: "unit index, 4294967295 for none",
        value: "the channel's value, in its unit",
        threshold: "the level crossed, in the channel's unit",
        channel: "channel name",
        reason: "",
    }
    not recorded: [reserved]
}
