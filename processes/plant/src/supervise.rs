//! Supervision: the checks every unit answer passes before it may enter the model, and the
//! warn/shutdown levels of every configured channel.
//!
//! Both run inside the tick, so neither allocates: verdicts are small enums, reasons are written
//! into fixed-capacity strings ([`Reason`]) and limit state lives in a `Vec` built before the
//! first tick.
//!
//! An answer is *rejected* — never integrated, counted per kind — when a value the model would
//! use (shaft torque, speed, acceleration) is not finite or lies beyond the unit's plausibility
//! limits (`torque_limit_nm`, `speed_limit_rpm`), or when its tick echo goes backwards (an
//! answer older than one already accepted: a replayed or corrupt write) or forwards (a tick not
//! yet commanded). A *late* answer — a valid one for an older tick than the newest command — is
//! not rejected: realtime counts it and uses it, as any sampled rig would.

use core::fmt::Write;
use hilrig_config::{Limit, Reaction, Unit};
use hilrig_ipc_schema::{AxleFeedback, FixedStr, REASON_LEN, reaction};
use hilrig_results::Rejected;

/// A reason for people, formatted without allocation.
pub(crate) type Reason = FixedStr<REASON_LEN>;

/// Why an answer was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Rejection {
    /// A field the model integrates is NaN or ±∞.
    NonFinite { field: &'static str, value: f64 },
    /// |shaft torque| beyond the unit's `torque_limit_nm`.
    TorqueBeyondLimit { torque_nm: f64, limit_nm: f64 },
    /// |shaft speed| beyond the unit's `speed_limit_rpm`.
    SpeedBeyondLimit { speed_radps: f64, limit_radps: f64 },
    /// The echo is not newer than an answer already accepted.
    EchoFromPast { echo: u64, accepted: u64 },
    /// The echo names a tick not yet commanded.
    EchoFromFuture { echo: u64, newest: u64 },
}

/// Counting rejections into the report's per-kind tally ([`Rejected`]).
pub(crate) trait CountRejection {
    /// Counts one rejection under its kind.
    fn count(&mut self, r: &Rejection);
}

impl CountRejection for Rejected {
    fn count(&mut self, r: &Rejection) {
        match r {
            Rejection::NonFinite { .. } => self.non_finite += 1,
            Rejection::TorqueBeyondLimit { .. } | Rejection::SpeedBeyondLimit { .. } => {
                self.beyond_limit += 1
            }
            Rejection::EchoFromPast { .. } | Rejection::EchoFromFuture { .. } => self.echo += 1,
        }
    }
}

impl Rejection {
    /// The offending value (for the event record).
    pub(crate) fn value(&self) -> f64 {
        match *self {
            Rejection::NonFinite { value, .. } => value,
            Rejection::TorqueBeyondLimit { torque_nm, .. } => torque_nm,
            Rejection::SpeedBeyondLimit { speed_radps, .. } => speed_radps,
            Rejection::EchoFromPast { echo, .. } | Rejection::EchoFromFuture { echo, .. } => {
                echo as f64
            }
        }
    }

    /// "unit 'front' answer rejected: …", without allocation.
    pub(crate) fn describe(&self, unit_id: &str) -> Reason {
        let mut r = Reason::empty();
        let _ = write!(r, "unit '{unit_id}' answer rejected: ");
        let _ = match *self {
            Rejection::NonFinite { field, value } => write!(r, "{field} is {value}"),
            Rejection::TorqueBeyondLimit {
                torque_nm,
                limit_nm,
            } => write!(
                r,
                "shaft torque {torque_nm:.1} N·m beyond its limit ±{limit_nm:.1} N·m"
            ),
            Rejection::SpeedBeyondLimit {
                speed_radps,
                limit_radps,
            } => write!(
                r,
                "shaft speed {speed_radps:.1} rad/s beyond its limit ±{limit_radps:.1} rad/s"
            ),
            Rejection::EchoFromPast { echo, accepted } => write!(
                r,
                "tick echo {echo} from the past (tick {accepted} already answered)"
            ),
            Rejection::EchoFromFuture { echo, newest } => write!(
                r,
                "tick echo {echo} from the future (newest command {newest})"
            ),
        };
        r
    }
}

/// The plausibility checks of one fresh answer. `accepted` is the newest echo accepted so far,
/// `newest` the newest tick commanded.
pub(crate) fn check_answer(
    unit: &Unit,
    answer: &AxleFeedback,
    accepted: Option<u64>,
    newest: u64,
) -> Result<(), Rejection> {
    for (field, value) in [
        ("shaft_torque_nm", answer.shaft_torque_nm),
        ("shaft_speed_radps", answer.shaft_speed_radps),
        ("shaft_accel_radps2", answer.shaft_accel_radps2),
    ] {
        if !value.is_finite() {
            return Err(Rejection::NonFinite { field, value });
        }
    }
    if answer.shaft_torque_nm.abs() > unit.torque_limit_nm {
        return Err(Rejection::TorqueBeyondLimit {
            torque_nm: answer.shaft_torque_nm,
            limit_nm: unit.torque_limit_nm,
        });
    }
    if answer.shaft_speed_radps.abs() > unit.speed_limit_radps {
        return Err(Rejection::SpeedBeyondLimit {
            speed_radps: answer.shaft_speed_radps,
            limit_radps: unit.speed_limit_radps,
        });
    }
    if let Some(accepted) = accepted
        && answer.tick_echo <= accepted
    {
        return Err(Rejection::EchoFromPast {
            echo: answer.tick_echo,
            accepted,
        });
    }
    if answer.tick_echo > newest {
        return Err(Rejection::EchoFromFuture {
            echo: answer.tick_echo,
            newest,
        });
    }
    Ok(())
}

/// What a limit saw this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum LimitOutcome {
    /// The value entered a warn band (once per excursion).
    Warn { value: f64, threshold: f64 },
    /// The value stayed beyond a shutdown level for the delay (once per run).
    Shutdown { value: f64, threshold: f64 },
}

/// One `[[limit]]` and its state.
#[derive(Clone, Debug)]
pub(crate) struct LimitWatch {
    pub(crate) limit: Limit,
    /// Ticks the shutdown level must stay crossed: ⌈delay_s / Δ⌉, at least 1.
    delay_ticks: u64,
    /// Consecutive ticks beyond a shutdown level.
    beyond_ticks: u64,
    /// In a warn band now (a new warning needs the value to come back first).
    warning: bool,
    /// The shutdown reaction has run.
    pub(crate) tripped: bool,
    /// Warn-band entries over the run.
    pub(crate) warnings: u64,
    /// A test plan's recovery answered its trip: re-armed once the recovery is over.
    pub(crate) rearm_after_recovery: bool,
    /// Times the shutdown level tripped over the run (more than one only with recoveries).
    pub(crate) trips: u64,
}

impl LimitWatch {
    pub(crate) fn new(limit: &Limit, period_s: f64) -> Self {
        Self {
            delay_ticks: ((limit.delay_s / period_s).ceil() as u64).max(1),
            limit: limit.clone(),
            beyond_ticks: 0,
            warning: false,
            tripped: false,
            warnings: 0,
            rearm_after_recovery: false,
            trips: 0,
        }
    }

    /// Arms the shutdown level again after a test plan recovered from its trip (`on_fault`):
    /// it trips anew once the channel stays beyond it for the delay again.
    pub(crate) fn rearm(&mut self) {
        self.tripped = false;
        self.beyond_ticks = 0;
    }

    /// Feeds this tick's value. A non-finite value counts as beyond every level (the safe
    /// reading).
    pub(crate) fn observe(&mut self, value: f64) -> Option<LimitOutcome> {
        let l = &self.limit;
        let beyond = |low: Option<f64>, high: Option<f64>| -> Option<f64> {
            if let Some(h) = high
                && (value.is_nan() || value > h)
            {
                return Some(h);
            }
            if let Some(lo) = low
                && (value.is_nan() || value < lo)
            {
                return Some(lo);
            }
            None
        };
        let shutdown = beyond(l.shutdown_low, l.shutdown_high);
        let warn = beyond(l.warn_low, l.warn_high);
        if let Some(threshold) = shutdown {
            self.beyond_ticks += 1;
            if !self.tripped && self.beyond_ticks >= self.delay_ticks {
                self.tripped = true;
                self.trips += 1;
                return Some(LimitOutcome::Shutdown { value, threshold });
            }
        } else {
            self.beyond_ticks = 0;
        }
        match (warn.or(shutdown), self.warning) {
            (Some(threshold), false) => {
                self.warning = true;
                self.warnings += 1;
                Some(LimitOutcome::Warn { value, threshold })
            }
            (None, true) => {
                self.warning = false;
                None
            }
            _ => None,
        }
    }
}

/// The wire value of a config reaction.
pub(crate) const fn reaction_wire(r: Reaction) -> u32 {
    match r {
        Reaction::Warn => reaction::WARN,
        Reaction::ControlledStop => reaction::CONTROLLED_STOP,
        Reaction::TorqueOff => reaction::TORQUE_OFF,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilrig_config::{Channel, VehicleChannel};

    fn limit(
        warn: (Option<f64>, Option<f64>),
        shutdown: (Option<f64>, Option<f64>),
        delay_s: f64,
    ) -> Limit {
        Limit {
            name: "plant.speed_mps".into(),
            channel: Channel::Vehicle(VehicleChannel::SpeedMps),
            warn_low: warn.0,
            warn_high: warn.1,
            shutdown_low: shutdown.0,
            shutdown_high: shutdown.1,
            delay_s,
            reaction: Reaction::ControlledStop,
        }
    }

    #[test]
    fn warn_once_per_excursion_and_shutdown_after_the_delay() {
        // 1 kHz, 5 ms delay: the shutdown level must hold for 5 ticks.
        let mut w = LimitWatch::new(&limit((None, Some(10.0)), (None, Some(20.0)), 0.005), 1e-3);
        assert_eq!(w.observe(5.0), None);
        assert!(
            matches!(w.observe(11.0), Some(LimitOutcome::Warn { threshold, .. }) if threshold == 10.0)
        );
        assert_eq!(w.observe(12.0), None, "one warning per excursion");
        assert_eq!(w.observe(9.0), None);
        assert!(matches!(w.observe(15.0), Some(LimitOutcome::Warn { .. })));
        assert_eq!(w.warnings, 2);
        for _ in 0..4 {
            assert_eq!(w.observe(25.0), None, "within the delay");
        }
        assert!(matches!(
            w.observe(25.0),
            Some(LimitOutcome::Shutdown { threshold, .. }) if threshold == 20.0
        ));
        assert_eq!(w.observe(25.0), None, "a shutdown runs once");
    }

    #[test]
    fn a_short_excursion_does_not_shut_down() {
        let mut w = LimitWatch::new(&limit((None, None), (Some(-1.0), None), 0.003), 1e-3);
        for _ in 0..3 {
            // Two ticks below, one back inside: the count restarts.
            let _ = w.observe(-2.0);
            assert!(!matches!(
                w.observe(-2.0),
                Some(LimitOutcome::Shutdown { .. })
            ));
            let _ = w.observe(0.0);
        }
        assert!(!w.tripped);
    }

    #[test]
    fn nan_is_beyond_every_level() {
        let mut w = LimitWatch::new(&limit((None, None), (Some(-1.0), Some(1.0)), 0.0), 1e-3);
        assert!(matches!(
            w.observe(f64::NAN),
            Some(LimitOutcome::Shutdown { .. })
        ));
    }

    #[test]
    fn rejections_say_what_and_why() {
        let rig = hilrig_config::load("builtin:awd-car").unwrap();
        let unit = &rig.units[0];
        let good = AxleFeedback {
            tick_echo: 10,
            shaft_torque_nm: 100.0,
            shaft_speed_radps: 50.0,
            ..AxleFeedback::default()
        };
        assert_eq!(check_answer(unit, &good, Some(9), 10), Ok(()));
        let nan = AxleFeedback {
            shaft_torque_nm: f64::NAN,
            ..good
        };
        assert!(matches!(
            check_answer(unit, &nan, Some(9), 10),
            Err(Rejection::NonFinite {
                field: "shaft_torque_nm",
                ..
            })
        ));
        let inf = AxleFeedback {
            shaft_speed_radps: f64::NEG_INFINITY,
            ..good
        };
        assert!(check_answer(unit, &inf, Some(9), 10).is_err());
        let strong = AxleFeedback {
            shaft_torque_nm: -(unit.torque_limit_nm + 1.0),
            ..good
        };
        let r = check_answer(unit, &strong, Some(9), 10).unwrap_err();
        assert!(r.describe("front").as_str().contains("beyond its limit"));
        let old = AxleFeedback {
            tick_echo: 9,
            ..good
        };
        assert!(matches!(
            check_answer(unit, &old, Some(9), 10),
            Err(Rejection::EchoFromPast { .. })
        ));
        let future = AxleFeedback {
            tick_echo: 11,
            ..good
        };
        assert!(matches!(
            check_answer(unit, &future, Some(9), 10),
            Err(Rejection::EchoFromFuture { .. })
        ));
    }
}
