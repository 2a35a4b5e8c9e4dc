//! Open-loop pedal profiles: accelerator and brake as functions of time, no driver model.
//!
//! Why: some tests are defined by the pedal, not by a speed target — a full-throttle launch on
//! ice, a brake step for lock-up, a tip-in/tip-out for driveline shuffle. Closing a speed loop
//! around those would hide exactly what they test.
//!
//! The profile interpolates the *signed demand* u = accel − brake linearly between points and
//! splits it again (u > 0 accelerator, u < 0 brake), so accelerator and brake are never both
//! pressed (as [`Pedals`] promises), and a ramp from full throttle to full brake passes through
//! "both released". Points that press both pedals are rejected. Before the first point the
//! first point holds, after the last the last point holds. Sampling is O(1) amortised for
//! monotonic time through a cursor, with no allocation.

use crate::cycle::{clean_field, split_unit};
use crate::{CycleError, Pedals};

/// Accelerator and brake over time. Equality compares the points, not the cursor.
#[derive(Clone, Debug)]
pub struct PedalProfile {
    time_s: Vec<f64>,
    /// signed demand u = accel − brake, −1..1
    demand: Vec<f64>,
    cursor: usize,
}

impl PartialEq for PedalProfile {
    fn eq(&self, other: &PedalProfile) -> bool {
        self.time_s == other.time_s && self.demand == other.demand
    }
}

impl PedalProfile {
    /// A profile from `(time_s, accel, brake)` points: at least 2, times finite, ≥ 0 and
    /// strictly increasing, pedals in 0..=1 and not both > 0.
    pub fn from_points(points: Vec<(f64, f64, f64)>) -> Result<PedalProfile, CycleError> {
        if points.len() < 2 {
            return Err(CycleError::TooFewPoints {
                count: points.len(),
            });
        }
        for (index, &(t, a, b)) in points.iter().enumerate() {
            let previous = index.checked_sub(1).map(|j| points[j].0);
            if let Some(reason) = check_point(t, a, b, previous) {
                return Err(CycleError::Point { index, reason });
            }
        }
        Ok(PedalProfile {
            time_s: points.iter().map(|p| p.0).collect(),
            demand: points.iter().map(|p| p.1 - p.2).collect(),
            cursor: 0,
        })
    }

    /// Parses a CSV profile. A header row is required (BOM, CRLF, `#` comments, `,`/`;`/tab as
    /// for [`crate::Cycle::from_csv_str`]). Columns, case-insensitive, unit in brackets allowed:
    /// * time: `time`, `time_s`, `t`, `seconds`, `secs`;
    /// * accelerator: `pedal`, `accel`, `accelerator`, `accel_pedal`, `throttle`;
    /// * brake (optional, 0 when absent): `brake`, `brake_pedal`.
    ///
    /// Pedals are fractions 0..1, or percent when the unit is `[%]`. Errors name the line.
    pub fn from_csv_str(text: &str) -> Result<PedalProfile, CycleError> {
        let mut lines = crate::table_text::table_lines(text);
        let (header_line, header) = lines.next().ok_or(CycleError::Empty)?;
        let delimiter = [',', ';', '\t']
            .into_iter()
            .find(|d| header.contains(*d))
            .unwrap_or(',');
        let mut time = None;
        let mut accel = None;
        let mut brake = None;
        for (idx, raw) in header.split(delimiter).enumerate() {
            let (name, unit) = split_unit(&clean_field(raw).to_lowercase());
            let name = name.replace([' ', '-'], "_");
            let scale = if unit.trim() == "%" { 0.01 } else { 1.0 };
            match name.as_str() {
                "time" | "time_s" | "t" | "seconds" | "secs" if time.is_none() => time = Some(idx),
                "pedal" | "accel" | "accelerator" | "accel_pedal" | "throttle"
                    if accel.is_none() =>
                {
                    accel = Some((idx, scale))
                }
                "brake" | "brake_pedal" if brake.is_none() => brake = Some((idx, scale)),
                _ => {}
            }
        }
        let missing = |column: &'static str, hint: &'static str| CycleError::MissingColumn {
            line: header_line,
            column,
            header: header.to_string(),
            hint,
        };
        let time = time.ok_or_else(|| missing("time", "name it time, time_s or t"))?;
        let accel = accel.ok_or_else(|| {
            missing(
                "pedal",
                "name it pedal, accel, accelerator or throttle (and the brake column brake)",
            )
        })?;
        let mut points: Vec<(f64, f64, f64)> = Vec::new();
        for (line, text) in lines {
            let fields: Vec<&str> = text.split(delimiter).map(clean_field).collect();
            let get = |idx: usize, name: &str| -> Result<f64, CycleError> {
                let field = fields.get(idx).ok_or_else(|| CycleError::Line {
                    line,
                    reason: format!(
                        "has {} fields, the {name} column is field {}",
                        fields.len(),
                        idx + 1
                    ),
                })?;
                match field.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(CycleError::Line {
                        line,
                        reason: format!("{name} {field:?} is not a finite number"),
                    }),
                }
            };
            let t = get(time, "time")?;
            let a = get(accel.0, "pedal")? * accel.1;
            let b = match brake {
                Some((idx, scale)) => get(idx, "brake")? * scale,
                None => 0.0,
            };
            if let Some(reason) = check_point(t, a, b, points.last().map(|p| p.0)) {
                return Err(CycleError::Line { line, reason });
            }
            points.push((t, a, b));
        }
        PedalProfile::from_points(points)
    }

    /// Time of the last point, s.
    pub fn duration_s(&self) -> f64 {
        *self.time_s.last().unwrap_or(&0.0)
    }

    /// The points as `(time_s, accel, brake)`.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.time_s
            .iter()
            .zip(self.demand.iter())
            .map(|(t, u)| (*t, u.max(0.0), (-u).max(0.0)))
    }

    /// The pedals at `time_s` (s): the demand u = accel − brake interpolated linearly, split
    /// into accelerator (u > 0) and brake (u < 0). Holds the end points outside the table; a
    /// NaN time gives the first point. O(1) amortised for monotonic time; no allocation.
    pub fn sample(&mut self, time_s: f64) -> Pedals {
        let last = self.time_s.len() - 1;
        let u = if time_s.is_nan() || time_s <= self.time_s[0] {
            self.cursor = 0;
            self.demand[0]
        } else if time_s >= self.time_s[last] {
            self.cursor = last - 1;
            self.demand[last]
        } else {
            let mut k = self.cursor.min(last - 1);
            while time_s >= self.time_s[k + 1] {
                k += 1;
            }
            while time_s < self.time_s[k] {
                k -= 1;
            }
            self.cursor = k;
            let (t0, t1) = (self.time_s[k], self.time_s[k + 1]);
            let (u0, u1) = (self.demand[k], self.demand[k + 1]);
            u0 + (u1 - u0) * (time_s - t0) / (t1 - t0)
        };
        Pedals {
            accel: u.max(0.0),
            brake: (-u).max(0.0),
        }
    }
}

fn check_point(t: f64, accel: f64, brake: f64, previous_time_s: Option<f64>) -> Option<String> {
    if !t.is_finite() || !accel.is_finite() || !brake.is_finite() {
        return Some(format!(
            "non-finite value (time {t}, pedal {accel}, brake {brake})"
        ));
    }
    if t < 0.0 {
        return Some(format!("time {t} s is negative"));
    }
    if let Some(prev) = previous_time_s
        && t <= prev
    {
        return Some(format!("time {t} s is not increasing (previous {prev} s)"));
    }
    if !(0.0..=1.0).contains(&accel) {
        return Some(format!("pedal {accel} is outside 0..1"));
    }
    if !(0.0..=1.0).contains(&brake) {
        return Some(format!("brake {brake} is outside 0..1"));
    }
    if accel > 0.0 && brake > 0.0 {
        return Some(format!(
            "pedal {accel} and brake {brake} are both pressed: give one of them as 0"
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_the_signed_demand() {
        let mut p =
            PedalProfile::from_points(vec![(0.0, 0.0, 0.0), (1.0, 1.0, 0.0), (3.0, 0.0, 1.0)])
                .unwrap();
        assert_eq!(p.sample(-1.0), Pedals::default());
        assert_eq!(p.sample(0.5).accel, 0.5);
        // Half-way from full throttle to full brake: both released.
        assert_eq!(p.sample(2.0), Pedals::default());
        let s = p.sample(2.5);
        assert_eq!((s.accel, s.brake), (0.0, 0.5));
        assert_eq!(p.sample(10.0).brake, 1.0);
        assert_eq!(p.sample(0.25).accel, 0.25); // backwards in time
        assert_eq!(p.duration_s(), 3.0);
    }

    #[test]
    fn csv_with_bom_percent_and_errors_by_line() {
        let mut p =
            PedalProfile::from_csv_str("\u{feff}time_s;pedal [%];brake\r\n0;0;0\r\n2;50;0\r\n")
                .unwrap();
        assert_eq!(p.sample(1.0).accel, 0.25);
        let e = PedalProfile::from_csv_str("t,pedal,brake\n0,0,0\n1,0.5,0.5\n").unwrap_err();
        assert!(e.to_string().contains("line 3") && e.to_string().contains("both"));
        let e = PedalProfile::from_csv_str("t,brake\n0,0\n").unwrap_err();
        assert!(e.to_string().contains("pedal"), "{e}");
        let e = PedalProfile::from_csv_str("t,pedal\n0,0\n0,1.5\n").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }
}
