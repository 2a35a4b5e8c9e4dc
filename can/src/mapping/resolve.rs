//! Resolving a mapping against its DBC: each mapped signal found, its unit checked against the
//! quantity it carries and converted to SI, counters and mode words validated.

use super::*;

pub(super) const SPEED_UNITS: &str = "rad/s or rpm";
pub(super) const ACCEL_UNITS: &str = "rad/s^2 (rad/s2, rad/s²) or rpm/s";
pub(super) const TORQUE_UNITS: &str = "Nm (N.m, N·m) or kNm";

/// The physical quantity a mapped signal carries, for its unit check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Quantity {
    Speed,
    Accel,
    Torque,
}

pub(super) fn accel_si_per_unit(unit: &str) -> Option<f64> {
    let u = unit.trim();
    if ["rad/s^2", "rad/s2", "rad/s²", "rad/s/s", "rad s-2"]
        .iter()
        .any(|k| u.eq_ignore_ascii_case(k))
    {
        Some(1.0)
    } else if [
        "rpm/s",
        "1/min/s",
        "min-1/s",
        "U/min/s",
        "r/min/s",
        "rev/min/s",
    ]
    .iter()
    .any(|k| u.eq_ignore_ascii_case(k))
    {
        Some(std::f64::consts::PI / 30.0)
    } else {
        None
    }
}

pub(super) fn speed_si_per_unit(unit: &str) -> Option<f64> {
    let u = unit.trim();
    if ["rad/s", "rad/sec", "rad s-1"]
        .iter()
        .any(|k| u.eq_ignore_ascii_case(k))
    {
        Some(1.0)
    } else if [
        "rpm", "1/min", "min-1", "min^-1", "U/min", "r/min", "rev/min",
    ]
    .iter()
    .any(|k| u.eq_ignore_ascii_case(k))
    {
        Some(std::f64::consts::PI / 30.0)
    } else {
        None
    }
}

pub(super) fn torque_si_per_unit(unit: &str) -> Option<f64> {
    let u = unit.trim();
    if ["Nm", "N.m", "N·m", "N*m", "N m", "N-m"].contains(&u) {
        Some(1.0)
    } else if ["kNm", "kN.m", "kN·m", "kN*m", "kN m"].contains(&u) {
        Some(1000.0)
    } else {
        None
    }
}

pub(super) struct Resolver<'a> {
    pub(super) db: &'a Database,
    pub(super) used: Vec<(MessageIndex, usize, &'static str)>,
}

impl Resolver<'_> {
    pub(super) fn dbc(&self) -> PathBuf {
        self.db.path().to_path_buf()
    }

    pub(super) fn resolve(
        &mut self,
        message: &str,
        signal: &str,
        role: &'static str,
    ) -> Result<(MessageIndex, usize), SetupError> {
        let m = self
            .db
            .message_index(message)
            .ok_or_else(|| SetupError::MissingMessage {
                dbc: self.dbc(),
                message: message.to_string(),
                role,
            })?;
        let s = self.db.messages()[m].signal_index(signal).ok_or_else(|| {
            SetupError::MissingSignal {
                dbc: self.dbc(),
                message: message.to_string(),
                signal: signal.to_string(),
                role,
            }
        })?;
        if let Some((_, _, other)) = self.used.iter().find(|(um, us, _)| *um == m && *us == s) {
            return Err(self.bad(m, s, role, format!("already mapped as {other}")));
        }
        if self.signal(m, s).is_multiplexed() {
            return Err(self.bad(m, s, role, "multiplexed signals cannot be mapped".into()));
        }
        self.used.push((m, s, role));
        Ok((m, s))
    }

    pub(super) fn signal(&self, m: MessageIndex, s: usize) -> &SignalCodec {
        &self.db.messages()[m].signals()[s]
    }

    pub(super) fn bad(
        &self,
        m: MessageIndex,
        s: usize,
        role: &'static str,
        reason: String,
    ) -> SetupError {
        let sig = self.signal(m, s);
        SetupError::BadMapping {
            dbc: self.dbc(),
            signal: format!("{}.{}", sig.message_name(), sig.name()),
            role,
            reason,
        }
    }

    /// SI per DBC unit for a speed, acceleration or torque role, sign folded in.
    pub(super) fn scale(
        &self,
        m: MessageIndex,
        s: usize,
        role: &'static str,
        negate: bool,
        quantity: Quantity,
    ) -> Result<f64, SetupError> {
        let sig = self.signal(m, s);
        let (k, expected) = match quantity {
            Quantity::Speed => (speed_si_per_unit(sig.unit()), SPEED_UNITS),
            Quantity::Accel => (accel_si_per_unit(sig.unit()), ACCEL_UNITS),
            Quantity::Torque => (torque_si_per_unit(sig.unit()), TORQUE_UNITS),
        };
        let k = k.ok_or_else(|| SetupError::WrongUnit {
            dbc: self.dbc(),
            signal: format!("{}.{}", sig.message_name(), sig.name()),
            unit: sig.unit().to_string(),
            role,
            expected,
        })?;
        Ok(if negate { -k } else { k })
    }

    /// Checks that a signal holds plain raw bits (unsigned, factor 1, offset 0).
    pub(super) fn raw_bits(
        &self,
        m: MessageIndex,
        s: usize,
        role: &'static str,
        negate: bool,
    ) -> Result<(), SetupError> {
        let sig = self.signal(m, s);
        if negate {
            return Err(self.bad(
                m,
                s,
                role,
                "negate applies only to speeds and torques".into(),
            ));
        }
        if sig.is_signed() || sig.factor() != 1.0 || sig.offset() != 0.0 {
            return Err(self.bad(
                m,
                s,
                role,
                "must be an unsigned raw signal with factor 1 and offset 0".into(),
            ));
        }
        Ok(())
    }
}
