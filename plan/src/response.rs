//! A dynamometer's response to a speed-setpoint step, as 40 CFR 1066.245 verifies it: the
//! time the measured shaft speed takes to reach 90 % of the step (rise) and to enter, and stay
//! in, a band of ±10 % of the step around the new setpoint (settling), and how far it
//! overshoots. Taken tick by tick in place: no allocation.

/// The band a response must settle into, as a share of the step (±10 %).
pub const SETTLING_BAND: f64 = 0.1;
/// The share of the step a rise is measured to (90 %).
pub const RISE_SHARE: f64 = 0.9;

/// One stand's response to a step from `from_radps` to `to_radps` at `step_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResponse {
    from_radps: f64,
    to_radps: f64,
    step_s: f64,
    /// First time at or past 90 % of the step, s after it (NaN: not yet).
    rise_s: f64,
    /// The time the speed last entered the band, s after the step (NaN: outside now).
    entered_s: f64,
    /// Farthest beyond the new setpoint, in the step's direction, rad/s (≥ 0).
    overshoot_radps: f64,
    /// Newest measured speed, rad/s.
    last_radps: f64,
}

impl StepResponse {
    /// A response to a step from `from_radps` to `to_radps` made at `step_s` (simulated, s).
    pub fn new(from_radps: f64, to_radps: f64, step_s: f64) -> StepResponse {
        StepResponse {
            from_radps,
            to_radps,
            step_s,
            rise_s: f64::NAN,
            entered_s: f64::NAN,
            overshoot_radps: 0.0,
            last_radps: f64::NAN,
        }
    }

    /// Takes the measured speed at `time_s`; samples before the step and non-finite ones are
    /// ignored.
    pub fn observe(&mut self, time_s: f64, speed_radps: f64) {
        let t = time_s - self.step_s;
        if t < 0.0 || !speed_radps.is_finite() {
            return;
        }
        self.last_radps = speed_radps;
        let step = self.to_radps - self.from_radps;
        let progressed = (speed_radps - self.from_radps) / step;
        if self.rise_s.is_nan() && progressed >= RISE_SHARE {
            self.rise_s = t;
        }
        let beyond = (speed_radps - self.to_radps) * step.signum();
        self.overshoot_radps = self.overshoot_radps.max(beyond);
        let inside = (speed_radps - self.to_radps).abs() <= SETTLING_BAND * step.abs();
        match (inside, self.entered_s.is_nan()) {
            (true, true) => self.entered_s = t,
            (false, _) => self.entered_s = f64::NAN,
            (true, false) => {}
        }
    }

    /// Rise time, s (NaN: it never reached 90 %).
    pub fn rise_time_s(&self) -> f64 {
        self.rise_s
    }

    /// Settling time, s: when it entered the band for good (NaN: outside at the end).
    pub fn settling_time_s(&self) -> f64 {
        self.entered_s
    }

    /// Overshoot, % of the step.
    pub fn overshoot_pct(&self) -> f64 {
        100.0 * self.overshoot_radps / (self.to_radps - self.from_radps).abs()
    }

    /// The last measured speed's distance from the setpoint, rad/s.
    pub fn final_error_radps(&self) -> f64 {
        self.last_radps - self.to_radps
    }
}
