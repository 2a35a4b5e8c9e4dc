//! `[[unit]]`: each unit's backend (through the stand and CAN resolvers), how its dyno process
//! runs, its link to the plant, and the plausibility limits of its answers.

use crate::defaults;
use crate::raw::{RawDyno, RawUnit};
use crate::resolve::can::resolve_can;
use crate::resolve::check::{Check, radps_of_rpm, rpm_of_radps};
use crate::resolve::plausible;
use crate::resolve::stand::{resolve_stand, resolve_stand_with_dyno};
use crate::rig::{Backend, Mode, Realtime, Unit, UnitWake};
use hilrig_stand::{DynoMode, PowerUnitParams, VirtualUnitParams};
use std::path::Path;

/// What a unit's resolution needs from the rest of the file.
pub(crate) struct UnitContext<'a> {
    /// `[timing] lock_memory`.
    pub(crate) lock_memory: bool,
    /// `[rig] mode` (a CAN unit on a real interface refuses lockstep).
    pub(crate) mode: Mode,
    /// Tick period, s.
    pub(crate) period_s: f64,
    /// The config file's folder, for relative DBC paths.
    pub(crate) dir: Option<&'a Path>,
    /// `[rig] stale_feedback_ticks`, each unit's default.
    pub(crate) stale_feedback_ticks: u64,
}

/// `[[unit]]`, in config order: `Some` for each unit without errors that drives an axle
/// (`axle_of[i]`, the axle unit `i` drives; [`report_idle_units`] reports those that drive
/// none).
pub(crate) fn resolve_units(
    c: &mut Check,
    raw: &[RawUnit],
    axle_of: &[Option<usize>],
    context: &UnitContext,
) -> Vec<Option<Unit>> {
    let mut units = Vec::with_capacity(raw.len());
    for (i, u) in raw.iter().enumerate() {
        let key = format!("unit[{i}]");
        c.id(&format!("{key}.id"), &u.id);
        if raw[..i].iter().any(|o| o.id == u.id) {
            c.fail(
                &format!("{key}.id"),
                format!("unit id '{}' is used twice", u.id),
            );
        }
        let axle = axle_of.get(i).copied().flatten();
        units.push(resolve_unit(c, &key, u, context, axle));
    }
    units
}

/// Every unit must drive an axle: `axle_of[i]` is the axle unit `i` drives.
pub(crate) fn report_idle_units(c: &mut Check, raw: &[RawUnit], axle_of: &[Option<usize>]) {
    for (ui, u) in raw.iter().enumerate() {
        if axle_of.get(ui).copied().flatten().is_none() {
            c.fail(
                &format!("unit[{ui}].id"),
                format!(
                    "unit '{}' drives no axle: name it in an [[axle]]'s `unit` key, or remove it",
                    u.id
                ),
            );
        }
    }
}

/// How a unit's process runs (meaningless for a virtual unit, which holds the defaults).
struct Process {
    watchdog_s: f64,
    safe_ramp_radps2: f64,
    dyno_drive_efficiency: f64,
    wake: UnitWake,
    realtime: Realtime,
}

/// One `[[unit]]`; `None` when it has errors or drives no axle (`axle`).
fn resolve_unit(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    context: &UnitContext,
    axle: Option<usize>,
) -> Option<Unit> {
    let backend = resolve_backend(c, key, u, context)?;
    // A virtual unit has no process, dyno or link: those keys were refused, and its values are
    // the defaults (unused), so a refused key is not reported twice.
    let is_virtual = matches!(backend, Backend::Virtual(_));
    let own = (!is_virtual).then_some(u);
    let dyno_mode = resolve_dyno_mode(c, key, own.and_then(|u| u.dyno.mode.as_deref()));
    let (torque_limit_nm, speed_limit_radps) = answer_limits(c, key, u, backend.power_unit());
    let (stale_feedback_ticks, latency_budget_ticks) = resolve_link(c, key, own, context);
    let process = resolve_process(c, key, own, context);
    Some(Unit {
        torque_limit_nm,
        speed_limit_radps,
        host: own.and_then(|u| u.host.clone()),
        latency_budget_ticks,
        stale_feedback_ticks,
        id: u.id.clone(),
        axle: axle?,
        backend,
        dyno_mode,
        watchdog_s: process.watchdog_s,
        safe_ramp_radps2: process.safe_ramp_radps2,
        dyno_drive_efficiency: process.dyno_drive_efficiency,
        wake: process.wake,
        realtime: process.realtime,
    })
}

/// `backend` and what it needs: the simulated stand, the CAN link, or the virtual unit's model.
fn resolve_backend(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    context: &UnitContext,
) -> Option<Backend> {
    let k = |f: &str| format!("{key}.{f}");
    Some(match u.backend.as_str() {
        "sim" => {
            if u.can.is_some() {
                c.fail(
                    &k("can"),
                    "[unit.can] belongs to backend = \"can\"; a sim unit has no CAN interface",
                );
            }
            if u.rotor_inertia_kgm2.is_some() {
                c.fail(
                    &k("rotor_inertia_kgm2"),
                    "a sim unit's rotor inertia is `inertia_kgm2` (`rotor_inertia_kgm2` is for \
                     backend = \"can\")",
                );
            }
            Backend::Sim(resolve_stand(c, key, u, "inertia_kgm2", u.inertia_kgm2)?)
        }
        "can" => Backend::Can(resolve_can(c, key, u, context)?),
        "virtual" => {
            refuse_virtual_keys(c, key, u);
            // The stand's dyno is dropped: it is sized from the unit, never from `[unit.dyno]`
            // (refused above), so no dyno rule can fail for it.
            let stand = resolve_stand_with_dyno(
                c,
                key,
                u,
                "inertia_kgm2",
                u.inertia_kgm2,
                &RawDyno::default(),
            )?;
            Backend::Virtual(VirtualUnitParams::from_stand(&stand))
        }
        other => {
            c.fail(
                &k("backend"),
                format!("'{other}' is not a backend: use \"sim\", \"can\" or \"virtual\""),
            );
            return None;
        }
    })
}

/// `[unit.dyno] mode` (`None` for a virtual unit).
fn resolve_dyno_mode(c: &mut Check, key: &str, mode: Option<&str>) -> DynoMode {
    match mode {
        None | Some("speed") => DynoMode::Speed,
        Some("torque") => DynoMode::Torque,
        Some(other) => {
            c.fail(
                &format!("{key}.dyno.mode"),
                format!("'{other}' is not a dyno mode: use \"speed\" or \"torque\""),
            );
            DynoMode::Speed
        }
    }
}

/// The plausibility limits of the unit's answers, for every backend: `(torque_limit_nm,
/// speed_limit_radps)`, by default a margin over the power unit's `pu` peak torque and
/// maximum speed.
fn answer_limits(c: &mut Check, key: &str, u: &RawUnit, pu: &PowerUnitParams) -> (f64, f64) {
    let k = |f: &str| format!("{key}.{f}");
    let torque_limit_nm = c.within(
        &k("torque_limit_nm"),
        u.torque_limit_nm,
        defaults::TORQUE_LIMIT_PER_PEAK_TORQUE * pu.peak_torque_nm,
        &plausible::TORQUE_LIMIT_NM,
    );
    let default_radps = defaults::SPEED_LIMIT_PER_MAX_SPEED * pu.max_speed_radps;
    let speed_limit_radps = match u.speed_limit_rpm {
        None => default_radps,
        Some(rpm) => radps_of_rpm(c.within(
            &k("speed_limit_rpm"),
            Some(rpm),
            rpm_of_radps(default_radps),
            &plausible::SHAFT_SPEED_RPM,
        )),
    };
    (torque_limit_nm, speed_limit_radps)
}

/// The unit's link to the plant: `(stale_feedback_ticks, latency_budget_ticks)`; `u` is `None`
/// for a virtual unit (never late, never stale: the defaults).
fn resolve_link(
    c: &mut Check,
    key: &str,
    u: Option<&RawUnit>,
    context: &UnitContext,
) -> (u64, u64) {
    let stale_feedback_ticks = u
        .and_then(|u| u.stale_feedback_ticks)
        .unwrap_or(context.stale_feedback_ticks);
    if stale_feedback_ticks == 0 {
        c.fail(
            &format!("{key}.stale_feedback_ticks"),
            "must be at least 1 tick, got 0",
        );
    }
    let latency_budget_ticks = u
        .and_then(|u| u.latency_budget_ticks)
        .unwrap_or(defaults::LATENCY_BUDGET_TICKS);
    if latency_budget_ticks >= stale_feedback_ticks {
        c.fail(
            &format!("{key}.latency_budget_ticks"),
            format!(
                "must be below the unit's staleness budget ({stale_feedback_ticks} ticks), got \
                 {latency_budget_ticks}"
            ),
        );
    }
    (stale_feedback_ticks, latency_budget_ticks)
}

/// How the unit's dyno process runs; `u` is `None` for a virtual unit (the defaults).
fn resolve_process(
    c: &mut Check,
    key: &str,
    u: Option<&RawUnit>,
    context: &UnitContext,
) -> Process {
    let k = |f: &str| format!("{key}.{f}");
    Process {
        watchdog_s: c.num(
            &k("watchdog_s"),
            u.and_then(|u| u.watchdog_s),
            defaults::WATCHDOG_S,
            "s",
            "between 0.005 and 10 s",
            |x| (0.005..=10.0).contains(&x),
        ),
        safe_ramp_radps2: c.within(
            &k("safe_ramp_radps2"),
            u.and_then(|u| u.safe_ramp_radps2),
            defaults::SAFE_RAMP_RADPS2,
            &plausible::SAFE_RAMP_RADPS2,
        ),
        dyno_drive_efficiency: c.num(
            &k("dyno.drive_efficiency"),
            u.and_then(|u| u.dyno.drive_efficiency),
            defaults::DYNO_DRIVE_EFFICIENCY,
            "",
            "in (0, 1]",
            |x| x > 0.0 && x <= 1.0,
        ),
        wake: match u.and_then(|u| u.wake.as_deref()) {
            None => UnitWake::Event,
            Some(word) => UnitWake::parse(word).unwrap_or_else(|| {
                c.fail(
                    &k("wake"),
                    format!("'{word}' is not a wake mode: use \"event\" or \"busy_poll\""),
                );
                UnitWake::Event
            }),
        },
        realtime: Realtime {
            cpu: u.and_then(|u| u.cpu),
            fifo_priority: c.fifo_priority(&k("fifo_priority"), u.and_then(|u| u.fifo_priority)),
            lock_memory: context.lock_memory,
        },
    }
}

/// Refuses, each at its key, what means nothing for a unit the plant steps itself
/// (`backend = "virtual"`): it has no stand (no dyno, no CAN), no process (no host, wake mode,
/// CPU or priority, no watchdog or safe-state ramp) and no link to the plant (never late, never
/// stale).
fn refuse_virtual_keys(c: &mut Check, key: &str, u: &RawUnit) {
    const NO_DYNO: &str = "a virtual unit has no stand and no dynamometer: the plant runs its \
        power unit at the virtual wheel's speed; remove [unit.dyno] (or use \
        backend = \"sim\" for a simulated stand with its dyno)";
    const NO_PROCESS: &str = "a virtual unit has no process of its own: it steps inside the \
        plant's tick, on the plant's thread ([timing] plant_cpu and \
        plant_fifo_priority apply to it); remove this key";
    const NO_LINK: &str = "a virtual unit answers inside the tick that commands it, so it is \
        never late and never stale; remove this key";
    let d = &u.dyno;
    let refused: [(bool, &str, &str); 17] = [
        (d.mode.is_some(), "dyno.mode", NO_DYNO),
        (
            d.drive_efficiency.is_some(),
            "dyno.drive_efficiency",
            NO_DYNO,
        ),
        (d.inertia_kgm2.is_some(), "dyno.inertia_kgm2", NO_DYNO),
        (d.torque_max_nm.is_some(), "dyno.torque_max_nm", NO_DYNO),
        (d.power_max_kw.is_some(), "dyno.power_max_kw", NO_DYNO),
        (
            d.torque_time_constant_s.is_some(),
            "dyno.torque_time_constant_s",
            NO_DYNO,
        ),
        (
            d.speed_bandwidth_radps.is_some(),
            "dyno.speed_bandwidth_radps",
            NO_DYNO,
        ),
        (
            u.can.is_some(),
            "can",
            "a virtual unit has no stand to reach over CAN: [unit.can] belongs to backend = \
             \"can\"; remove it",
        ),
        (
            u.rotor_inertia_kgm2.is_some(),
            "rotor_inertia_kgm2",
            "a virtual unit's rotor inertia is `inertia_kgm2`, as for backend = \"sim\" \
             (`rotor_inertia_kgm2` is for backend = \"can\")",
        ),
        (
            u.host.is_some(),
            "host",
            "a virtual unit runs inside the plant, on the plant's host: there is no process to \
             place on another computer; remove `host` (or use backend = \"sim\" or \"can\" \
             for a unit on a stand there)",
        ),
        (u.wake.is_some(), "wake", NO_PROCESS),
        (u.cpu.is_some(), "cpu", NO_PROCESS),
        (u.fifo_priority.is_some(), "fifo_priority", NO_PROCESS),
        (
            u.watchdog_s.is_some(),
            "watchdog_s",
            "a virtual unit has no process that could lose the plant: it steps inside the \
             plant's tick and stops with it; remove `watchdog_s`",
        ),
        (
            u.safe_ramp_radps2.is_some(),
            "safe_ramp_radps2",
            "a virtual unit has no dyno to ramp down in a safe state: at a torque-off its \
             torque request goes to 0 inside the plant; remove `safe_ramp_radps2`",
        ),
        (
            u.latency_budget_ticks.is_some(),
            "latency_budget_ticks",
            NO_LINK,
        ),
        (
            u.stale_feedback_ticks.is_some(),
            "stale_feedback_ticks",
            NO_LINK,
        ),
    ];
    for (given, field, reason) in refused {
        if given {
            c.fail(&format!("{key}.{field}"), reason);
        }
    }
}
