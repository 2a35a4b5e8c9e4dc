//! A small line-plot writer: SVG text with axes, ticks, labels with units and a legend.
//!
//! Hand-written because the report must be one self-contained file built by plain Rust: no
//! fonts to find, no system libraries, no scripts from the net. A recording holds one sample
//! per plant tick (190 000 for a 190 s cycle at 1 kHz), far more than a plot has pixels, so each
//! series is decimated first: per pixel column, the smallest and the largest sample are kept, in
//! their order ([`decimate`]). The line then looks as the full series would — every peak and
//! every dip survives — with at most two points per pixel.
//!
//! Each series is one `<path class="series" data-series="LABEL">`; the report's check script
//! measures these paths in the browser.

use std::fmt::Write;

/// Outer width of a plot, px (the SVG scales with the page; this sets its proportions).
pub const WIDTH: f64 = 960.0;
/// Outer height of a plot, px.
pub const HEIGHT: f64 = 300.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 16.0;
const TOP: f64 = 30.0;
const BOTTOM: f64 = 44.0;

/// Pixel columns of the plotting area: the decimation buckets.
pub fn plot_width_px() -> usize {
    (WIDTH - LEFT - RIGHT) as usize
}

/// Line colours, in series order (distinguishable, also in grey print).
const COLOURS: &[&str] = &[
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// One line.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae (usually time, s).
    pub x: Vec<f64>,
    /// Ordinates, in the plot's y unit. Non-finite values leave a gap.
    pub y: Vec<f64>,
    /// Draw dashed (targets and setpoints).
    pub dashed: bool,
}

/// A plot: title, axis labels (with units) and its series.
#[derive(Clone, Debug, Default)]
pub struct Plot {
    /// Id, unique in the page (`speed`); written as `data-plot`.
    pub id: String,
    /// Title above the plot.
    pub title: String,
    /// X axis label with unit: `time [s]`.
    pub x_label: String,
    /// Y axis label with unit: `speed [km/h]`.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Shaded spans of x with a label (a test plan's steps on a time axis), drawn under the
    /// lines; empty for none.
    pub bands: Vec<Band>,
}

/// A span of a plot's x axis, shaded, with a short label at its top (a plan step).
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Start, in x units.
    pub from_x: f64,
    /// End, in x units.
    pub to_x: f64,
    /// Label (the step's number).
    pub label: String,
    /// Tooltip (the step's account).
    pub title: String,
}

/// Min/max decimation: the finite points of `(x, y)` reduced to at most two per bucket, the
/// buckets being `buckets` equal slices of `[x_lo, x_hi]` (pixel columns). In each run of
/// samples that fall into one bucket, the smallest and the largest y are kept, in the order they
/// came. A non-finite sample ends the current line: the result is a list of line segments.
pub fn decimate(
    x: &[f64],
    y: &[f64],
    x_lo: f64,
    x_hi: f64,
    buckets: usize,
) -> Vec<Vec<(f64, f64)>> {
    let n = x.len().min(y.len());
    let buckets = buckets.max(1);
    let span = x_hi - x_lo;
    let scale = if span.is_finite() && span > 0.0 {
        buckets as f64 / span
    } else {
        0.0
    };
    let mut segments = Vec::new();
    let mut line: Vec<(f64, f64)> = Vec::new();
    // The current bucket and the indices of its lowest and highest sample.
    let mut current: Option<(i64, usize, usize)> = None;
    let flush = |current: &mut Option<(i64, usize, usize)>, line: &mut Vec<(f64, f64)>| {
        if let Some((_, lo, hi)) = current.take() {
            let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
            line.push((x[a], y[a]));
            if b != a {
                line.push((x[b], y[b]));
            }
        }
    };
    for i in 0..n {
        let (xi, yi) = (x[i], y[i]);
        if !xi.is_finite() || !yi.is_finite() {
            flush(&mut current, &mut line);
            if !line.is_empty() {
                segments.push(std::mem::take(&mut line));
            }
            continue;
        }
        let bucket = (((xi - x_lo) * scale).floor() as i64).clamp(0, buckets as i64 - 1);
        match &mut current {
            Some((b, lo, hi)) if *b == bucket => {
                if yi < y[*lo] {
                    *lo = i;
                }
                if yi > y[*hi] {
                    *hi = i;
                }
            }
            _ => {
                flush(&mut current, &mut line);
                current = Some((bucket, i, i));
            }
        }
    }
    flush(&mut current, &mut line);
    if !line.is_empty() {
        segments.push(line);
    }
    segments
}

/// About `count` round tick values covering `[lo, hi]` (steps of 1, 2 or 5 × 10ⁿ), and the
/// decimals their labels need.
pub fn ticks(lo: f64, hi: f64, count: usize) -> (Vec<f64>, usize) {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return (vec![lo], 0);
    }
    let raw = (hi - lo) / count.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let values = (first..=last).map(|k| k as f64 * step).collect();
    (values, decimals)
}

/// Escapes text for XML/HTML content and attributes.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The range a set of values spans, padded a little, never empty.
fn padded_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(lo.abs()).max(1.0) {
        let half = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        return (lo - half, hi + half);
    }
    let pad = (hi - lo) * 0.05;
    (lo - pad, hi + pad)
}

fn fmt_tick(v: f64, decimals: usize) -> String {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
    format!("{v:.decimals$}")
}

/// The bands within the x range, every other one shaded, each labelled at its top.
fn draw_bands(
    s: &mut String,
    bands: &[Band],
    (x_lo, x_hi): (f64, f64),
    px: &dyn Fn(f64) -> f64,
    inner_h: f64,
) {
    for (i, b) in bands.iter().enumerate() {
        let (from, to) = (b.from_x.max(x_lo), b.to_x.min(x_hi));
        if to.partial_cmp(&from) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        let (x0, x1) = (px(from), px(to));
        let _ = write!(
            s,
            "<g class=\"band\"><title>{title}</title><rect class=\"band{odd}\" x=\"{x0:.1}\" \
             y=\"{TOP}\" width=\"{w:.1}\" height=\"{inner_h}\"/><text class=\"band-label\" \
             x=\"{xl:.1}\" y=\"{yl:.1}\" text-anchor=\"middle\">{label}</text></g>",
            title = escape(&b.title),
            odd = if i % 2 == 1 { " odd" } else { "" },
            w = x1 - x0,
            xl = 0.5 * (x0 + x1),
            yl = TOP + 11.0,
            label = escape(&b.label),
        );
    }
}

/// The plot as an `<svg>` element (no XML prolog: it is meant to sit inside HTML).
pub fn render(plot: &Plot) -> String {
    let inner_w = WIDTH - LEFT - RIGHT;
    let inner_h = HEIGHT - TOP - BOTTOM;
    // x range over every series' finite samples; decimate each on that grid.
    let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &plot.series {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if x.is_finite() && y.is_finite() {
                x_lo = x_lo.min(x);
                x_hi = x_hi.max(x);
            }
        }
    }
    if !(x_lo.is_finite() && x_hi.is_finite()) {
        (x_lo, x_hi) = (0.0, 1.0);
    } else if x_hi <= x_lo {
        x_hi = x_lo + 1.0;
    }
    let decimated: Vec<Vec<Vec<(f64, f64)>>> = plot
        .series
        .iter()
        .map(|s| decimate(&s.x, &s.y, x_lo, x_hi, plot_width_px()))
        .collect();
    let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for segments in &decimated {
        for &(_, y) in segments.iter().flatten() {
            y_lo = y_lo.min(y);
            y_hi = y_hi.max(y);
        }
    }
    let (y_lo, y_hi) = padded_range(y_lo, y_hi);
    let px = |x: f64| LEFT + (x - x_lo) / (x_hi - x_lo) * inner_w;
    let py = |y: f64| TOP + (1.0 - (y - y_lo) / (y_hi - y_lo)) * inner_h;

    let mut s = String::with_capacity(64 * 1024);
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" data-plot=\"{id}\" \
         viewBox=\"0 0 {WIDTH} {HEIGHT}\" role=\"img\" aria-label=\"{title}\">",
        id = escape(&plot.id),
        title = escape(&plot.title),
    );
    let _ = write!(s, "<title>{}</title>", escape(&plot.title));
    // frame and grid
    let _ = write!(
        s,
        "<rect class=\"frame\" x=\"{LEFT}\" y=\"{TOP}\" width=\"{inner_w}\" height=\"{inner_h}\"/>"
    );
    let (x_ticks, x_dec) = ticks(x_lo, x_hi, 10);
    for &t in &x_ticks {
        let x = px(t);
        let _ = write!(
            s,
            "<line class=\"grid\" x1=\"{x:.1}\" y1=\"{TOP}\" x2=\"{x:.1}\" y2=\"{b:.1}\"/>\
             <text class=\"tick\" x=\"{x:.1}\" y=\"{ty:.1}\" text-anchor=\"middle\">{label}</text>",
            b = TOP + inner_h,
            ty = TOP + inner_h + 15.0,
            label = fmt_tick(t, x_dec),
        );
    }
    let (y_ticks, y_dec) = ticks(y_lo, y_hi, 6);
    for &t in &y_ticks {
        let y = py(t);
        let _ = write!(
            s,
            "<line class=\"grid\" x1=\"{LEFT}\" y1=\"{y:.1}\" x2=\"{r:.1}\" y2=\"{y:.1}\"/>\
             <text class=\"tick\" x=\"{tx:.1}\" y=\"{ty:.1}\" text-anchor=\"end\">{label}</text>",
            r = LEFT + inner_w,
            tx = LEFT - 6.0,
            ty = y + 4.0,
            label = fmt_tick(t, y_dec),
        );
    }
    if y_lo < 0.0 && y_hi > 0.0 {
        let y = py(0.0);
        let _ = write!(
            s,
            "<line class=\"zero\" x1=\"{LEFT}\" y1=\"{y:.1}\" x2=\"{r:.1}\" y2=\"{y:.1}\"/>",
            r = LEFT + inner_w
        );
    }
    // axis labels
    let _ = write!(
        s,
        "<text class=\"label\" x=\"{x:.1}\" y=\"{y:.1}\" text-anchor=\"middle\">{}</text>",
        escape(&plot.x_label),
        x = LEFT + inner_w / 2.0,
        y = HEIGHT - 8.0,
    );
    let _ = write!(
        s,
        "<text class=\"label\" transform=\"translate(16 {y:.1}) rotate(-90)\" \
         text-anchor=\"middle\">{}</text>",
        escape(&plot.y_label),
        y = TOP + inner_h / 2.0,
    );
    draw_bands(&mut s, &plot.bands, (x_lo, x_hi), &px, inner_h);
    // series
    for (i, (series, segments)) in plot.series.iter().zip(&decimated).enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let mut d = String::with_capacity(16 * segments.iter().map(Vec::len).sum::<usize>());
        for segment in segments {
            for (k, &(x, y)) in segment.iter().enumerate() {
                let _ = match k {
                    0 => write!(d, "M{:.1},{:.1}", px(x), py(y)),
                    1 => write!(d, "L{:.1},{:.1}", px(x), py(y)),
                    _ => write!(d, " {:.1},{:.1}", px(x), py(y)),
                };
            }
            if segment.len() == 1 {
                // A lone sample: a dot-sized line so it shows.
                let _ = write!(d, "h0.5");
            }
        }
        let _ = write!(
            s,
            "<path class=\"series\" data-series=\"{label}\" data-points=\"{points}\" \
             stroke=\"{colour}\"{dash} d=\"{d}\"><title>{label}</title></path>",
            label = escape(&series.label),
            points = segments.iter().map(Vec::len).sum::<usize>(),
            dash = if series.dashed {
                " stroke-dasharray=\"6 4\""
            } else {
                ""
            },
        );
    }
    // legend, right-aligned above the plot
    let char_px = 6.6;
    let widths: Vec<f64> = plot
        .series
        .iter()
        .map(|s| 28.0 + s.label.chars().count() as f64 * char_px + 14.0)
        .collect();
    let mut x = (WIDTH - RIGHT - widths.iter().sum::<f64>()).max(LEFT);
    for (i, (series, w)) in plot.series.iter().zip(&widths).enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let _ = write!(
            s,
            "<line class=\"key\" x1=\"{x:.1}\" y1=\"16\" x2=\"{x2:.1}\" y2=\"16\" \
             stroke=\"{colour}\"{dash}/><text class=\"legend\" x=\"{tx:.1}\" y=\"20\">{}</text>",
            escape(&series.label),
            x2 = x + 22.0,
            tx = x + 28.0,
            dash = if series.dashed {
                " stroke-dasharray=\"6 4\""
            } else {
                ""
            },
        );
        x += w;
    }
    s.push_str("</svg>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_every_peak_and_bounds_the_points() {
        // 190 000 samples of a 1 kHz run: a slow wave with one-sample spikes.
        let n = 190_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let mut y: Vec<f64> = x.iter().map(|t| (t * 0.3).sin() * 10.0).collect();
        y[12_345] = 55.0;
        y[150_001] = -42.0;
        y[150_002] = 41.0;
        let buckets = plot_width_px();
        let segments = decimate(&x, &y, 0.0, x[n - 1], buckets);
        assert_eq!(segments.len(), 1);
        let points = &segments[0];
        assert!(points.len() <= 2 * buckets, "{} points", points.len());
        assert!(points.len() <= 2000);
        let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
        for peak in [55.0, -42.0, 41.0] {
            assert!(ys.contains(&peak), "peak {peak} lost");
        }
        // Every bucket's true min and max is there.
        // (the same arithmetic as `decimate`, so boundary samples land alike)
        let scale = buckets as f64 / x[n - 1];
        let bucket_of = |x: f64| ((x * scale).floor() as usize).min(buckets - 1);
        let mut truth = vec![(f64::INFINITY, f64::NEG_INFINITY); buckets];
        for i in 0..n {
            let t = &mut truth[bucket_of(x[i])];
            *t = (t.0.min(y[i]), t.1.max(y[i]));
        }
        let mut kept = vec![Vec::new(); buckets];
        for p in points {
            kept[bucket_of(p.0)].push(p.1);
        }
        for (b, (lo, hi)) in truth.iter().enumerate() {
            assert!(kept[b].contains(lo) && kept[b].contains(hi), "bucket {b}");
        }
        // Order in time is kept.
        assert!(points.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn decimation_keeps_short_series_and_splits_at_gaps() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, 2.0, f64::NAN, 4.0, 5.0];
        let segments = decimate(&x, &y, 0.0, 4.0, 100);
        assert_eq!(
            segments,
            vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(3.0, 4.0), (4.0, 5.0)]]
        );
        assert!(decimate(&[], &[], 0.0, 1.0, 10).is_empty());
        // A constant x range still works (everything in one bucket).
        let segments = decimate(&[1.0, 1.0, 1.0], &[3.0, 1.0, 2.0], 1.0, 1.0, 10);
        assert_eq!(segments, vec![vec![(1.0, 3.0), (1.0, 1.0)]]);
    }

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        let (t, d) = ticks(0.0, 190.0, 10);
        assert_eq!(t, (0..=9).map(|k| k as f64 * 20.0).collect::<Vec<_>>());
        assert_eq!(d, 0);
        let (t, d) = ticks(-0.013, 0.021, 6);
        assert_eq!(d, 2);
        assert!(t.iter().all(|v| (-0.013..=0.021).contains(v)));
        assert!(t.len() >= 3);
    }

    #[test]
    fn plot_has_a_path_per_series_labels_and_escaped_text() {
        let plot = Plot {
            bands: Vec::new(),
            id: "p".into(),
            title: "A <b> & c".into(),
            x_label: "time [s]".into(),
            y_label: "speed [km/h]".into(),
            series: vec![
                Series {
                    label: "vehicle".into(),
                    x: vec![0.0, 1.0, 2.0],
                    y: vec![0.0, 5.0, 3.0],
                    dashed: false,
                },
                Series {
                    label: "cycle".into(),
                    x: vec![0.0, 2.0],
                    y: vec![1.0, 1.0],
                    dashed: true,
                },
            ],
        };
        let svg = render(&plot);
        assert!(svg.starts_with("<svg ") && svg.ends_with("</svg>"));
        assert_eq!(svg.matches("class=\"series\"").count(), 2);
        assert!(svg.contains("data-plot=\"p\""));
        assert!(svg.contains("A &lt;b&gt; &amp; c"));
        assert!(svg.contains(">time [s]<") && svg.contains(">speed [km/h]<"));
        assert!(svg.contains("stroke-dasharray"));
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }
}
