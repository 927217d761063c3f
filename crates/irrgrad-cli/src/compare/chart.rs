//! A small inline-SVG line chart (no dependencies, no scripts), for the report's
//! error-vs-records and error-vs-time curves. An axis is logarithmic when all its values are
//! positive and span at least a factor of 10 (record counts grow like 1/a² over a sweep).
use std::fmt::Write;

/// One curve: points (x, y, tooltip), joined in order of x when there are two or more.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64, String)>,
}

const W: f64 = 680.0;
const H: f64 = 400.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 190.0;
const TOP: f64 = 20.0;
const BOTTOM: f64 = 50.0;
const PALETTE: [&str; 10] =
    ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"];

/// Escapes text for HTML/SVG content and attribute values.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A linear or logarithmic axis mapping a value range onto pixels.
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Axis {
    fn new(values: &[f64]) -> Axis {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let (min, max) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        if finite.is_empty() {
            return Axis { log: false, lo: 0.0, hi: 1.0 };
        }
        let log = min > 0.0 && max / min >= 10.0;
        let (a, b) = if log { (min.log10(), max.log10()) } else { (min, max) };
        let span = b - a;
        let pad = if span > 0.0 {
            0.06 * span
        } else if log {
            0.5
        } else {
            (a.abs() * 0.1).max(1e-12)
        };
        let (mut lo, hi) = (a - pad, b + pad);
        if !log && min >= 0.0 && lo < 0.0 {
            lo = 0.0;
        }
        Axis { log, lo, hi }
    }

    /// Position in [0, 1] along the axis.
    fn unit(&self, v: f64) -> f64 {
        let v = if self.log { v.log10() } else { v };
        (v - self.lo) / (self.hi - self.lo)
    }

    fn plottable(&self, v: f64) -> bool {
        v.is_finite() && (!self.log || v > 0.0)
    }

    /// Tick values: 1-2-5 steps (linear) or 1-2-5 × 10^k (log), about 4–8 of them.
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (k0, k1) = (self.lo.floor() as i32, self.hi.ceil() as i32);
            for mantissas in [&[1.0, 2.0, 5.0][..], &[1.0][..]] {
                let t: Vec<f64> = (k0..=k1)
                    .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
                    .filter(|v| (self.lo..=self.hi).contains(&v.log10()))
                    .collect();
                if t.len() <= 9 {
                    return t;
                }
            }
            return Vec::new();
        }
        let span = self.hi - self.lo;
        if span <= 0.0 || !span.is_finite() {
            return vec![self.lo];
        }
        let mag = 10f64.powf((span / 6.0).log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= 8.0).unwrap_or(10.0 * mag);
        let mut t = Vec::new();
        let mut v = (self.lo / step).ceil() * step;
        while v <= self.hi + 1e-9 * step && t.len() < 20 {
            t.push(if v.abs() < 1e-12 * step { 0.0 } else { v });
            v += step;
        }
        t
    }
}

/// A compact number label: 3 significant digits, exponent form for very large/small values.
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The chart as an `<svg>` element. Points that cannot be drawn (NaN, or ≤ 0 on a log axis)
/// are left out and counted in a note under the plot.
pub fn line_chart(title: &str, series: &[Series], x_label: &str, y_label: &str) -> String {
    line_chart_with_floor(title, series, x_label, y_label, None)
}

/// [`line_chart`] with a dashed horizontal line at `floor` (value, label), e.g. the
/// reference's own error: below it the chart cannot tell arms apart.
pub fn line_chart_with_floor(
    title: &str,
    series: &[Series],
    x_label: &str,
    y_label: &str,
    floor: Option<(f64, &str)>,
) -> String {
    let xs: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).collect();
    let mut ys: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).collect();
    ys.extend(floor.map(|f| f.0).filter(|v| v.is_finite() && *v > 0.0));
    let (xa, ya) = (Axis::new(&xs), Axis::new(&ys));
    let (pw, ph) = (W - LEFT - RIGHT, H - TOP - BOTTOM);
    let px = |v: f64| LEFT + xa.unit(v) * pw;
    let py = |v: f64| TOP + (1.0 - ya.unit(v)) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img" font-family="sans-serif" font-size="11"><title>{}</title>"#,
        escape(title)
    );
    let _ = write!(s, r##"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="#fff" stroke="#444"/>"##);
    for t in xa.ticks() {
        let x = px(t);
        let _ = write!(s, r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{:.1}" stroke="#ddd"/>"##, TOP + ph);
        let _ = write!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            TOP + ph + 15.0,
            format_number(t)
        );
    }
    for t in ya.ticks() {
        let y = py(t);
        let _ = write!(s, r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/>"##, LEFT + pw);
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 5.0,
            y + 4.0,
            format_number(t)
        );
    }
    let log_note = |a: &Axis| if a.log { " (log)" } else { "" };
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}{}</text>"#,
        LEFT + pw / 2.0,
        H - 12.0,
        escape(x_label),
        log_note(&xa)
    );
    let _ = write!(
        s,
        r#"<text transform="translate(16 {:.1}) rotate(-90)" text-anchor="middle">{}{}</text>"#,
        TOP + ph / 2.0,
        escape(y_label),
        log_note(&ya)
    );
    if let Some((v, label)) = floor.filter(|f| ya.plottable(f.0)) {
        let y = py(v);
        let _ = write!(
            s,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#555" stroke-dasharray="5,4"/><text x="{:.1}" y="{:.1}" text-anchor="end" fill="#555">{}</text>"##,
            LEFT + pw,
            LEFT + pw - 4.0,
            y - 4.0,
            escape(label)
        );
    }
    let mut skipped = 0;
    for (i, se) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let mut pts: Vec<&(f64, f64, String)> =
            se.points.iter().filter(|p| xa.plottable(p.0) && ya.plottable(p.1)).collect();
        skipped += se.points.len() - pts.len();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if pts.len() >= 2 {
            let line: Vec<String> = pts.iter().map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1))).collect();
            let _ = write!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.8"/>"#,
                line.join(" ")
            );
        }
        for p in &pts {
            let _ = write!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="3.5" fill="{colour}"><title>{}</title></circle>"#,
                px(p.0),
                py(p.1),
                escape(&p.2)
            );
        }
        let ly = TOP + 8.0 + 16.0 * i as f64;
        let lx = LEFT + pw + 12.0;
        let _ =
            write!(s, r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"/>"#, lx + 18.0);
        let _ = write!(s, r#"<circle cx="{}" cy="{ly}" r="3.5" fill="{colour}"/>"#, lx + 9.0);
        let _ = write!(s, r#"<text x="{}" y="{}">{}</text>"#, lx + 24.0, ly + 4.0, escape(&se.name));
    }
    if skipped > 0 {
        let _ = write!(
            s,
            r##"<text x="{LEFT}" y="{:.1}" fill="#a00">{skipped} point(s) not drawn (missing or non-positive)</text>"##,
            H - 28.0
        );
    }
    s.push_str("</svg>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_draws_curves_and_skips_nan() {
        let s = Series {
            name: "psr / both".into(),
            points: vec![(100.0, 0.01, "a".into()), (4000.0, 0.001, "b".into()), (f64::NAN, 1.0, "c".into())],
        };
        let svg = line_chart("t", &[s], "records", "relMSE");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert_eq!(svg.matches("<polyline").count(), 1);
        assert!(svg.contains("1 point(s) not drawn"));
        assert!(svg.contains("(log)"));
    }

    #[test]
    fn floor_line_is_drawn_inside_the_axis() {
        let s = Series { name: "psr".into(), points: vec![(1.0, 0.05, "a".into()), (2.0, 0.03, "b".into())] };
        let svg =
            line_chart_with_floor("t", std::slice::from_ref(&s), "s", "mare", Some((0.004, "reference's own error")));
        assert!(svg.contains("stroke-dasharray") && svg.contains("reference's own error"));
        // The axis grows to show the floor: its line lies inside the plot.
        let y: f64 = svg
            .split("stroke-dasharray")
            .next()
            .unwrap()
            .rsplit("y1=\"")
            .next()
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(y > TOP && y < H - BOTTOM, "{y}");
        assert!(!line_chart("t", &[s], "s", "mare").contains("stroke-dasharray"));
    }

    #[test]
    fn ticks_and_labels() {
        let a = Axis::new(&[0.0, 1.0]);
        assert!(!a.log && a.ticks().len() >= 4);
        let l = Axis::new(&[10.0, 5000.0]);
        assert!(l.log && l.ticks().contains(&100.0));
        assert_eq!(format_number(0.125), "0.125");
        assert_eq!(format_number(1500.0), "1500");
        assert_eq!(escape("<a&\">"), "&lt;a&amp;&quot;&gt;");
    }
}
