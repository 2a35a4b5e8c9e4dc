//! Example energy equipment: the 3-axle truck's diesel-electric transmission (with and without a
//! supercapacitor), and the thesis's heavy case, a mining dump truck with an electromechanical
//! transmission.
//!
//! Where a figure comes from a published source it says so; the rest are choices, with the
//! reasoning next to them. Grade figures use `sin(atan 0.18) = 0.1771`, g = 9.80665 m/s².

use crate::energy::{
    BrakeResistorParams, DcLinkParams, EnergyParams, GensetParams, PowerFlowParams, StorageParams,
    SupercapParams,
};

/// Payload of the mining dump truck of [`EnergyParams::mining_dump_truck`], kg (BelAZ-75131:
/// 130 t class).
pub const MINING_TRUCK_PAYLOAD_KG: f64 = 130e3;

/// Empty (operating) mass of that truck, kg. Not from a datasheet: scaled from the BelAZ-75581
/// (90 t payload, 74 t operating, 164 t gross; same maker and transmission type) by the payload,
/// 74 t · 130/90 ≈ 107 t; gross ≈ 237 t.
pub const MINING_TRUCK_EMPTY_MASS_KG: f64 = 107e3;

impl EnergyParams {
    /// The diesel-electric transmission of the 24 t 6×6 truck (`config/rigs/truck-6x6.toml`:
    /// three 170 kW induction motors of the thesis class, one per axle), without storage.
    ///
    /// - **Genset 370 kW** at the DC link: a 12–13 l truck diesel of 390 kW (530 hp) with a 95 %
    ///   generator + rectifier. Below the motors' 3 × 170 = 510 kW on purpose, as in series
    ///   hybrids: 370 kW climbs the 18 % grade with the 24 t at ≈ 28 km/h
    ///   (24 t·g·(0.1771 + 0.006) = 43.1 kN at ≈ 333 kW on the wheels after ≈ 90 % motor and
    ///   gear efficiency), so on that climb the power-flow controller is what limits the units.
    ///   BSFC 200 g/kWh at rated power (the rated-point figures published for large diesels,
    ///   193–204 g/kWh, see [`Self::mining_dump_truck`], hold for heavy-duty truck engines too;
    ///   η_e = 0.4225, fuel → link 0.401). Time constant
    ///   0.8 s: a turbocharged diesel takes up full load in about 2–3 s (≈ 3·τ).
    /// - **DC link 750 V** nominal — the thesis unit's inverter supply
    ///   (`InductionParams::thesis_170kw` in `hilrig-stand`) — with inverter trips at 600 V and
    ///   900 V (±20 %); 6 mF (2 mF per 170 kW inverter, a film-capacitor bank of that class:
    ///   1.7 kJ, ≈ 4.6 ms of full genset power).
    /// - **Brake resistor 510 kW** (the motors' full regeneration, so electric braking alone can
    ///   hold the descent), chopper threshold 820 V, 1.3 Ω (820²/1.3 = 517 kW ≥ the rating).
    /// - Controller: [`PowerFlowParams::default_tuning`].
    pub fn truck_6x6() -> EnergyParams {
        EnergyParams {
            genset: GensetParams {
                max_power_w: 370e3,
                time_constant_s: 0.8,
                bsfc_g_per_kwh: 200.0,
                generator_efficiency: 0.95,
            },
            dc_link: DcLinkParams {
                capacitance_f: 6e-3,
                nominal_voltage_v: 750.0,
                min_voltage_v: 600.0,
                max_voltage_v: 900.0,
            },
            storage: None,
            brake_resistor: Some(BrakeResistorParams {
                resistance_ohm: 1.3,
                max_power_w: 510e3,
                threshold_voltage_v: 820.0,
            }),
            power_flow: PowerFlowParams::default_tuning(),
        }
    }

    /// [`Self::truck_6x6`] as a hybrid: the same set plus a supercapacitor bank on a DC/DC
    /// converter, which covers the diesel's response and recovers braking energy.
    ///
    /// The bank: four 125 V / 63 F / 18 mΩ modules in series (the heavy-transport module class),
    /// 15.75 F, 72 mΩ, used between 250 V and 500 V (75 % of its 1.97 MJ, i.e. 1.48 MJ), held at
    /// 400 V (0.77 MJ above the floor for boosting, 0.71 MJ below the top for braking);
    /// 500 A and 200 kW limits (182 kW at 400 V and 500 A after the 18 kW in the ESR).
    pub fn truck_6x6_hybrid() -> EnergyParams {
        EnergyParams {
            storage: Some(StorageParams::Supercap(SupercapParams {
                capacitance_f: 63.0 / 4.0,
                esr_ohm: 4.0 * 0.018,
                min_voltage_v: 250.0,
                max_voltage_v: 500.0,
                initial_voltage_v: 400.0,
                target_voltage_v: 400.0,
                max_current_a: 500.0,
                max_power_w: 200e3,
            })),
            ..EnergyParams::truck_6x6()
        }
    }

    /// The thesis's heavy case: a mining dump truck with an electromechanical transmission —
    /// diesel-generator, DC link, traction induction motors in the rear wheels, and brake
    /// resistors for electric braking on the descent. A BelAZ-75131-class truck:
    /// [`MINING_TRUCK_PAYLOAD_KG`] 130 t payload, [`MINING_TRUCK_EMPTY_MASS_KG`] ≈ 107 t empty.
    ///
    /// - **Diesel 1193 kW** (1600 hp): the BelAZ-75131's engine as its maker describes the truck
    ///   (BelTA news, September 2020: a 1600 hp four-stroke diesel, electric transmission,
    ///   electrodynamic braking); 95 % generator + rectifier → **1133 kW**
    ///   at the link. BSFC 200 g/kWh: BelAZ's datasheets give 204 g/kWh (BelAZ-75581, Cummins
    ///   QST30, 783 kW) and 193 g/kWh (BelAZ-75311, MTU 16V4000, 1864 kW) at rated power.
    ///   Time constant 1.5 s (a 50 l engine with a larger turbocharger and rotating mass than the
    ///   truck's). Loaded on 18 % (237 t, rolling resistance 2 % on a haul road:
    ///   457 kN) that is ≈ 8 km/h on ≈ 1.0 MW at the wheels.
    /// - **DC link 1500 V** nominal (a traction voltage of that power class; chosen), trips at
    ///   1200 V and 1800 V; 8 mF (9 kJ, ≈ 8 ms of full power; chosen).
    /// - **Brake resistors 2.4 MW**, chopper 1650 V, 1.1 Ω (2.47 MW at the threshold). Descending
    ///   18 % loaded, grade minus rolling is 366 kN: 1.53 MW at the wheels at 15 km/h, 2.54 MW at
    ///   25 km/h — ≈ 2.3 MW into the link after ≈ 92 % motor and gear efficiency, so the grids
    ///   hold the descent up to ≈ 25 km/h on electric braking alone (the motors' regeneration
    ///   rating permitting: the two rear-wheel motors, not part of this equipment, are sized for
    ///   it). Chosen from that calculation; retarding grids of about twice the engine power are
    ///   the usual arrangement on such trucks.
    /// - No storage (as built); add one to study a hybrid.
    pub fn mining_dump_truck() -> EnergyParams {
        EnergyParams {
            genset: GensetParams {
                max_power_w: 1133e3,
                time_constant_s: 1.5,
                bsfc_g_per_kwh: 200.0,
                generator_efficiency: 0.95,
            },
            dc_link: DcLinkParams {
                capacitance_f: 8e-3,
                nominal_voltage_v: 1500.0,
                min_voltage_v: 1200.0,
                max_voltage_v: 1800.0,
            },
            storage: None,
            brake_resistor: Some(BrakeResistorParams {
                resistance_ohm: 1.1,
                max_power_w: 2.4e6,
                threshold_voltage_v: 1650.0,
            }),
            power_flow: PowerFlowParams::default_tuning(),
        }
    }
}
