//! Drive cycles: time-ordered (time, speed, grade) points with linear interpolation.
//!
//! Why our own format handling: users bring cycles from many tools (FASTSim `cycSecs,cycMps`,
//! spreadsheets with `speed [km/h]`, files with a UTF-8 BOM and CRLF line ends, irregular time
//! steps). The reader accepts these and says exactly which line is wrong and why. Built-in
//! cycles are segment tables written here, so the project needs no data files.
//!
//! Sampling is O(1) amortised for monotonic time through a cursor kept inside the cycle, with
//! no allocation, so the hard-timed plant can sample every step.

/// One sample of a cycle: the target at a time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CycleSample {
    /// target speed, m/s (≥ 0)
    pub speed_mps: f64,
    /// target acceleration, m/s²: the slope of the segment that starts at or contains the time
    pub accel_mps2: f64,
    /// road grade, rise/run, positive uphill
    pub grade: f64,
}

/// Why a cycle was rejected.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CycleError {
    /// Fewer than two points (a cycle needs a duration).
    #[error("a cycle needs at least 2 points, got {count}")]
    TooFewPoints {
        /// number of points given
        count: usize,
    },
    /// A point given to [`Cycle::from_points`] is invalid (index counts from 0).
    #[error("point {index}: {reason}")]
    Point {
        /// index of the point
        index: usize,
        /// why it is rejected
        reason: String,
    },
    /// The CSV text has no header row.
    #[error("empty CSV: a header row is required")]
    Empty,
    /// A required column is missing from the CSV header (line `line`).
    #[error("line {line}: missing {column} column (header: {header:?}); {hint}")]
    MissingColumn {
        /// line of the header (1-based)
        line: usize,
        /// which column: "time" or "speed"
        column: &'static str,
        /// the header as read
        header: String,
        /// the accepted names
        hint: &'static str,
    },
    /// A data line of the CSV is invalid (line counts from 1, header included).
    #[error("line {line}: {reason}")]
    Line {
        /// line number, 1-based
        line: usize,
        /// why it is rejected
        reason: String,
    },
}

/// A drive cycle: time-ordered points, linear interpolation between them.
/// Equality compares the points only, not the sampling cursor.
#[derive(Clone, Debug)]
pub struct Cycle {
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
    grade: Vec<f64>,
    /// index of the segment [cursor, cursor+1] used last (sampling cursor)
    cursor: usize,
}

impl PartialEq for Cycle {
    fn eq(&self, other: &Cycle) -> bool {
        self.time_s == other.time_s
            && self.speed_mps == other.speed_mps
            && self.grade == other.grade
    }
}

/// Built-in cycle tables: (duration of the segment s, speed at its end km/h, grade at its end),
/// starting from standstill on the flat at t = 0. Speed and grade ramp linearly over a segment.
type SegmentTable = &'static [(f64, f64, f64)];

/// "hilrig-default": the thesis' priority modes in one 190 s run — launch to 90 km/h, cruise,
/// slow down, climb an 18 % hill (grade ramped over 10 s) and descend it, brake to a stop.
const HILRIG_DEFAULT: SegmentTable = &[
    (5.0, 0.0, 0.0),     // standstill
    (25.0, 90.0, 0.0),   // 0 → 90 km/h at 1.0 m/s²
    (20.0, 90.0, 0.0),   // cruise
    (15.0, 40.0, 0.0),   // slow to 40 km/h (−0.93 m/s²)
    (5.0, 40.0, 0.0),    // cruise before the hill
    (10.0, 40.0, 0.18),  // grade ramps 0 → 18 %
    (20.0, 40.0, 0.18),  // climb
    (10.0, 40.0, 0.0),   // crest
    (10.0, 40.0, -0.18), // 0 → −18 %
    (20.0, 40.0, -0.18), // descend
    (10.0, 40.0, 0.0),   // back to the flat
    (10.0, 60.0, 0.0),   // 40 → 60 km/h
    (10.0, 60.0, 0.0),   // cruise
    (15.0, 0.0, 0.0),    // brake to a stop (−1.11 m/s²)
    (5.0, 0.0, 0.0),     // standstill
];

/// "accel-brake": 0 → 50 km/h → 0 in 20 s.
const ACCEL_BRAKE: SegmentTable = &[
    (2.0, 0.0, 0.0),  // standstill
    (8.0, 50.0, 0.0), // 1.74 m/s²
    (2.0, 50.0, 0.0), // cruise
    (6.0, 0.0, 0.0),  // −2.31 m/s²
    (2.0, 0.0, 0.0),  // standstill
];

/// "hill-18": a short 18 % climb and descent at 20 km/h, 42 s.
const HILL_18: SegmentTable = &[
    (2.0, 0.0, 0.0),    // standstill
    (4.0, 20.0, 0.0),   // launch
    (6.0, 20.0, 0.18),  // grade ramps up (3 %/s)
    (4.0, 20.0, 0.18),  // climb
    (6.0, 20.0, 0.0),   // crest
    (6.0, 20.0, -0.18), // over the top
    (3.0, 20.0, -0.18), // descend
    (6.0, 20.0, 0.0),   // back to the flat
    (3.0, 0.0, 0.0),    // stop
    (2.0, 0.0, 0.0),    // standstill
];

/// "haul-18": a loaded mining dump truck's haul over a ridge: up an 18 % ramp at the crawl a
/// diesel-electric truck of its class climbs at (8 km/h on ≈ 1 MW at the wheels, 237 t), over
/// the crest, and down the 18 % on the other side at 15 km/h, braked electrically (the driver's
/// brake goes to the traction motors as regeneration when `[driver] regen_share` says so).
/// 118 s, 0.4 km.
const HAUL_18: SegmentTable = &[
    (2.0, 0.0, 0.0),     // standstill
    (8.0, 8.0, 0.0),     // launch (0.28 m/s²)
    (6.0, 8.0, 0.18),    // grade ramps up (3 %/s)
    (30.0, 8.0, 0.18),   // climb
    (6.0, 8.0, 0.0),     // crest
    (6.0, 10.0, -0.18),  // over the top
    (6.0, 15.0, -0.18),  // let it roll up to descent speed
    (34.0, 15.0, -0.18), // descend on electric braking
    (6.0, 15.0, 0.0),    // back to the flat
    (12.0, 0.0, 0.0),    // stop (0.35 m/s²)
    (2.0, 0.0, 0.0),     // standstill
];

const KMH_TO_MPS: f64 = 1.0 / 3.6;
const MPH_TO_MPS: f64 = 0.44704;

impl Cycle {
    /// Names accepted by [`Cycle::builtin`].
    pub const BUILTIN_NAMES: &'static [&'static str] =
        &["hilrig-default", "accel-brake", "hill-18", "haul-18"];

    /// A cycle from `(time_s, speed_mps, grade)` points: at least 2, times finite, ≥ 0 and
    /// strictly increasing, speeds finite and ≥ 0, grades finite.
    pub fn from_points(points: Vec<(f64, f64, f64)>) -> Result<Cycle, CycleError> {
        if points.len() < 2 {
            return Err(CycleError::TooFewPoints {
                count: points.len(),
            });
        }
        for (index, &(t, v, g)) in points.iter().enumerate() {
            if let Some(reason) = check_point(t, v, g, index.checked_sub(1).map(|j| points[j].0)) {
                return Err(CycleError::Point { index, reason });
            }
        }
        Ok(Cycle {
            time_s: points.iter().map(|p| p.0).collect(),
            speed_mps: points.iter().map(|p| p.1).collect(),
            grade: points.iter().map(|p| p.2).collect(),
            cursor: 0,
        })
    }

    /// Parses a CSV cycle. A header row is required (blank lines and lines starting with `#`
    /// before or among the data are skipped; a UTF-8 BOM and CRLF are accepted; the delimiter
    /// is `,`, `;` or tab, whichever the header uses). Column names are matched
    /// case-insensitively, a unit may follow in brackets (`speed [km/h]`, `time (s)`):
    /// * time: `time`, `time_s`, `t`, `cycSecs`, `seconds`, `secs`;
    /// * speed: `speed_kmh`, `speed_kph`, `kmh`, `kph` (km/h); `speed_mps`, `mps`, `cycMps`
    ///   (m/s); `speed_mph`, `mph` (mph); or `speed`/`velocity`/`v` with a unit
    ///   `[km/h]`, `[kph]`, `[m/s]`, `[mps]`, `[mph]`;
    /// * grade (optional, rise/run): `grade`, `cycGrade`, `slope`; in percent when the unit is
    ///   `[%]` or the name is `grade_pct`/`grade_percent`.
    ///
    /// Other columns are ignored. Time steps may be irregular. Errors name the line (1-based).
    pub fn from_csv_str(text: &str) -> Result<Cycle, CycleError> {
        let mut lines = crate::table_text::table_lines(text);
        let (header_line, header) = lines.next().ok_or(CycleError::Empty)?;
        let delimiter = [',', ';', '\t']
            .into_iter()
            .find(|d| header.contains(*d))
            .unwrap_or(',');
        let columns = Columns::from_header(header, delimiter, header_line)?;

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
                let value: f64 = field.parse().map_err(|_| CycleError::Line {
                    line,
                    reason: format!("{name} {field:?} is not a number"),
                })?;
                if value.is_finite() {
                    Ok(value)
                } else {
                    Err(CycleError::Line {
                        line,
                        reason: format!("{name} {field:?} is not finite"),
                    })
                }
            };
            let t = get(columns.time, "time")?;
            let v = get(columns.speed, "speed")? * columns.speed_to_mps;
            let g = match columns.grade {
                Some(idx) => get(idx, "grade")? * columns.grade_scale,
                None => 0.0,
            };
            if let Some(reason) = check_point(t, v, g, points.last().map(|p| p.0)) {
                return Err(CycleError::Line { line, reason });
            }
            points.push((t, v, g));
        }
        if points.len() < 2 {
            return Err(CycleError::TooFewPoints {
                count: points.len(),
            });
        }
        Cycle::from_points(points)
    }

    /// A built-in cycle by name (see [`Cycle::BUILTIN_NAMES`]), `None` for an unknown name.
    pub fn builtin(name: &str) -> Option<Cycle> {
        let table = match name {
            "hilrig-default" => HILRIG_DEFAULT,
            "accel-brake" => ACCEL_BRAKE,
            "hill-18" => HILL_18,
            "haul-18" => HAUL_18,
            _ => return None,
        };
        let mut points = Vec::with_capacity(table.len() + 1);
        let mut t = 0.0;
        points.push((0.0, 0.0, 0.0));
        for &(duration_s, speed_kmh, grade) in table {
            t += duration_s;
            points.push((t, speed_kmh * KMH_TO_MPS, grade));
        }
        Cycle::from_points(points).ok()
    }

    /// Time of the last point, s (cycles are sampled from t = 0).
    pub fn duration_s(&self) -> f64 {
        *self.time_s.last().unwrap_or(&0.0)
    }

    /// The points as `(time_s, speed_mps, grade)`.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.time_s
            .iter()
            .zip(self.speed_mps.iter())
            .zip(self.grade.iter())
            .map(|((t, v), g)| (*t, *v, *g))
    }

    /// The target at `time_s`: speed and grade interpolated linearly, accel = the slope of the
    /// segment containing the time (at a point, the segment starting there, so a launch is seen
    /// at its first instant). Before the first point / after the last, that point's values hold
    /// with zero acceleration. O(1) amortised for monotonic time; no allocation.
    pub fn sample(&mut self, time_s: f64) -> CycleSample {
        let n = self.time_s.len();
        let last = n - 1;
        if time_s.is_nan() || time_s < self.time_s[0] {
            // Before the start (or NaN): hold the first point.
            self.cursor = 0;
            return CycleSample {
                speed_mps: self.speed_mps[0],
                accel_mps2: 0.0,
                grade: self.grade[0],
            };
        }
        if time_s >= self.time_s[last] {
            self.cursor = last - 1;
            return CycleSample {
                speed_mps: self.speed_mps[last],
                accel_mps2: 0.0,
                grade: self.grade[last],
            };
        }
        // Move the cursor so that time_s ∈ [t[k], t[k+1]).
        let mut k = self.cursor.min(last - 1);
        while time_s >= self.time_s[k + 1] {
            k += 1;
        }
        while time_s < self.time_s[k] {
            k -= 1;
        }
        self.cursor = k;
        let (t0, t1) = (self.time_s[k], self.time_s[k + 1]);
        let span_s = t1 - t0;
        let frac = (time_s - t0) / span_s;
        let (v0, v1) = (self.speed_mps[k], self.speed_mps[k + 1]);
        let (g0, g1) = (self.grade[k], self.grade[k + 1]);
        CycleSample {
            speed_mps: v0 + (v1 - v0) * frac,
            accel_mps2: (v1 - v0) / span_s,
            grade: g0 + (g1 - g0) * frac,
        }
    }
}

/// Why a point is invalid, or None. `previous_time_s` is the time of the point before.
fn check_point(t: f64, v: f64, g: f64, previous_time_s: Option<f64>) -> Option<String> {
    if !t.is_finite() || !v.is_finite() || !g.is_finite() {
        return Some(format!("non-finite value (time {t}, speed {v}, grade {g})"));
    }
    if t < 0.0 {
        return Some(format!("time {t} s is negative"));
    }
    if let Some(prev) = previous_time_s
        && t <= prev
    {
        return Some(format!("time {t} s is not increasing (previous {prev} s)"));
    }
    if v < 0.0 {
        return Some(format!("speed {v} m/s is negative"));
    }
    None
}

pub(crate) fn clean_field(field: &str) -> &str {
    field.trim().trim_matches('"').trim()
}

/// Where the columns are and how to convert them.
struct Columns {
    time: usize,
    speed: usize,
    speed_to_mps: f64,
    grade: Option<usize>,
    grade_scale: f64,
}

impl Columns {
    fn from_header(header: &str, delimiter: char, line: usize) -> Result<Columns, CycleError> {
        let mut time = None;
        let mut speed = None;
        let mut grade = None;
        for (idx, raw) in header.split(delimiter).enumerate() {
            let (name, unit) = split_unit(&clean_field(raw).to_lowercase());
            let name = name.replace([' ', '-'], "_");
            let unit = unit.replace(' ', "");
            if time.is_none()
                && matches!(
                    name.as_str(),
                    "time" | "time_s" | "t" | "cycsecs" | "seconds" | "secs"
                )
            {
                time = Some(idx);
                continue;
            }
            if speed.is_none() {
                let by_name = match name.as_str() {
                    "speed_kmh" | "speed_kph" | "kmh" | "kph" | "speed_km/h" => Some(KMH_TO_MPS),
                    "speed_mps" | "mps" | "cycmps" | "speed_m/s" => Some(1.0),
                    "speed_mph" | "mph" => Some(MPH_TO_MPS),
                    "speed" | "velocity" | "v" | "vehicle_speed" => match unit.as_str() {
                        "km/h" | "kph" | "kmh" => Some(KMH_TO_MPS),
                        "m/s" | "mps" => Some(1.0),
                        "mph" => Some(MPH_TO_MPS),
                        _ => None,
                    },
                    _ => None,
                };
                if let Some(scale) = by_name {
                    speed = Some((idx, scale));
                    continue;
                }
            }
            if grade.is_none() {
                let scale = match name.as_str() {
                    "grade" | "cycgrade" | "slope" => Some(if unit == "%" { 0.01 } else { 1.0 }),
                    "grade_pct" | "grade_percent" => Some(0.01),
                    _ => None,
                };
                if let Some(scale) = scale {
                    grade = Some((idx, scale));
                }
            }
        }
        let time = time.ok_or_else(|| CycleError::MissingColumn {
            line,
            column: "time",
            header: header.to_string(),
            hint: "name it time, time_s, t, cycSecs or seconds",
        })?;
        let (speed, speed_to_mps) = speed.ok_or_else(|| CycleError::MissingColumn {
            line,
            column: "speed",
            header: header.to_string(),
            hint: "name it speed_kmh, speed_mps, speed_mph, cycMps, or speed with a unit like \
                   \"speed [km/h]\"",
        })?;
        Ok(Columns {
            time,
            speed,
            speed_to_mps,
            grade: grade.map(|g| g.0),
            grade_scale: grade.map_or(1.0, |g| g.1),
        })
    }
}

/// "speed [km/h]" → ("speed", "km/h"); "time (s)" → ("time", "s"); "t" → ("t", "").
pub(crate) fn split_unit(name: &str) -> (String, String) {
    if let Some(open) = name.find(['[', '(']) {
        let close = name[open..]
            .find([']', ')'])
            .map_or(name.len(), |c| open + c);
        let unit = name[open + 1..close].trim().to_string();
        (name[..open].trim().to_string(), unit)
    } else {
        (name.trim().to_string(), String::new())
    }
}
