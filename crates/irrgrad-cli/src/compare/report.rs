//! The report writers: `report.html` (self-contained apart from the PNGs beside it: opens from
//! disk in any browser), `report.md`, `results.csv` and `results.json`. Missing statistics are
//! "n/a" in the tables, `NaN` in the CSV and `null` in the JSON.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::chart::{self, escape, format_number, Series};
use super::CompareError as Error;
use super::{ArmResult, CompareSummary, ReportFiles};
use irrgrad_math::metrics::ErrorMetrics;
use std::fmt::Write;
use std::path::Path;

/// The CSV's columns, in order (one row per arm).
pub const CSV_COLUMNS: [&str; 21] = [
    "arm",
    "order",
    "gradients",
    "error",
    "records",
    "gather_rays",
    "lookups",
    "lookup_hit_rate",
    "mean_one_sidedness",
    "seconds",
    "rays",
    "full_rmse",
    "full_rel_mse",
    "full_mean_abs_rel",
    "full_max_abs",
    "indirect_rmse",
    "indirect_rel_mse",
    "indirect_mean_abs_rel",
    "indirect_max_abs",
    "indirect_source",
    "reference",
];

/// Writes the four report files into `dir`.
pub fn write_all(dir: &Path, summary: &CompareSummary) -> Result<ReportFiles, Error> {
    let files = ReportFiles {
        html: dir.join("report.html"),
        markdown: dir.join("report.md"),
        csv: dir.join("results.csv"),
        json: dir.join("results.json"),
    };
    let json =
        serde_json::to_string_pretty(summary).map_err(|e| Error::Usage(format!("cannot encode results.json: {e}")))?;
    irrgrad::outfile::write_bytes(&files.json, json.as_bytes())?;
    irrgrad::outfile::write_bytes(&files.csv, csv(summary).as_bytes())?;
    irrgrad::outfile::write_bytes(&files.markdown, markdown(summary).as_bytes())?;
    irrgrad::outfile::write_bytes(&files.html, html(summary).as_bytes())?;
    Ok(files)
}

fn opt_u64(v: Option<u64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_else(|| "n/a".into())
}

fn opt_f64(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite()).map(format_number).unwrap_or_else(|| "n/a".into())
}

fn csv_num(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite()).map(|v| format!("{v}")).unwrap_or_else(|| "NaN".into())
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn metric_values(m: Option<&ErrorMetrics>) -> [Option<f64>; 4] {
    match m {
        Some(m) => [Some(m.rmse), Some(m.rel_mse), Some(m.mean_abs_rel), Some(m.max_abs)],
        None => [None; 4],
    }
}

fn origin_name(summary: &CompareSummary) -> &'static str {
    match summary.reference.origin {
        super::ReferenceOrigin::Rendered => "rendered",
        super::ReferenceOrigin::Cached => "cached",
        super::ReferenceOrigin::Extended => "extended",
        super::ReferenceOrigin::File => "file",
    }
}

/// `results.csv`: [`CSV_COLUMNS`], one row per arm.
pub fn csv(summary: &CompareSummary) -> String {
    let mut out = CSV_COLUMNS.join(",") + "\n";
    for a in &summary.arms {
        let mut row = vec![csv_field(&a.label), csv_field(&a.order), csv_field(&a.gradients), format!("{}", a.error)];
        row.extend(
            [a.records, a.gather_rays, a.lookups].map(|v| v.map(|v| v.to_string()).unwrap_or_else(|| "NaN".into())),
        );
        row.extend([a.lookup_hit_rate, a.mean_one_sidedness, Some(a.seconds)].map(csv_num));
        row.push(a.rays.to_string());
        row.extend(metric_values(Some(&a.full)).map(csv_num));
        row.extend(metric_values(a.indirect.as_ref()).map(csv_num));
        row.push(
            serde_json::to_value(a.indirect_source).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default(),
        );
        row.push(origin_name(summary).into());
        out += &row.join(",");
        out.push('\n');
    }
    out
}

/// The table's header and one row of text cells per arm (shared by HTML and Markdown).
fn table(summary: &CompareSummary) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let header = vec![
        "arm",
        "records",
        "gather rays",
        "time (s)",
        "one-sidedness",
        "RMSE",
        "relMSE",
        "mean |rel|",
        "max",
        "ind. RMSE",
        "ind. relMSE",
        "ind. mean |rel|",
        "ind. max",
    ];
    let rows = summary
        .arms
        .iter()
        .map(|a| {
            let mut r = vec![
                a.label.clone(),
                opt_u64(a.records),
                opt_u64(a.gather_rays),
                format!("{:.3}", a.seconds),
                opt_f64(a.mean_one_sidedness),
            ];
            r.extend(metric_values(Some(&a.full)).map(opt_f64));
            r.extend(metric_values(a.indirect.as_ref()).map(opt_f64));
            r
        })
        .collect();
    (header, rows)
}

/// For each metric column (from index 5), the row with the smallest value (highlighted).
fn best_rows(summary: &CompareSummary) -> Vec<Option<usize>> {
    (0..8)
        .map(|c| {
            let v = |a: &ArmResult| {
                if c < 4 {
                    metric_values(Some(&a.full))[c]
                } else {
                    metric_values(a.indirect.as_ref())[c - 4]
                }
            };
            summary
                .arms
                .iter()
                .enumerate()
                .filter_map(|(i, a)| v(a).filter(|x| x.is_finite()).map(|x| (i, x)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i)
        })
        .collect()
}

/// Picks one number of an arm.
type ArmValue = fn(&ArmResult) -> f64;

/// The chart's y metric: indirect relMSE when every arm has it, else full-image relMSE.
fn chart_metric(summary: &CompareSummary) -> (&'static str, ArmValue) {
    if summary.heat_buffer == "indirect" {
        ("indirect relMSE", |a| a.indirect.map(|m| m.rel_mse).unwrap_or(f64::NAN))
    } else {
        ("full-image relMSE", |a| a.full.rel_mse)
    }
}

/// Error-vs-records and error-vs-time series, one per order × gradients.
fn series(summary: &CompareSummary, x: impl Fn(&ArmResult) -> f64) -> Vec<Series> {
    let (_, y) = chart_metric(summary);
    let mut out: Vec<Series> = Vec::new();
    for a in &summary.arms {
        let point = (
            x(a),
            y(a),
            format!("{}: {} records, {:.3} s, {}", a.label, opt_u64(a.records), a.seconds, opt_f64(Some(y(a)))),
        );
        match out.iter_mut().find(|s| s.name == a.series) {
            Some(s) => s.points.push(point),
            None => out.push(Series { name: a.series.clone(), points: vec![point] }),
        }
    }
    out
}

fn charts(summary: &CompareSummary) -> (String, String) {
    let (metric, _) = chart_metric(summary);
    let records = series(summary, |a| a.records.map(|r| r as f64).unwrap_or(f64::NAN));
    let time = series(summary, |a| a.seconds);
    (
        chart::line_chart(&format!("{metric} vs records"), &records, "records", metric),
        chart::line_chart(&format!("{metric} vs render time"), &time, "render time (s)", metric),
    )
}

/// Mean |rel| of the heat-map buffer against render time, one curve per order × gradients
/// (the error–time curve), with the reference's own error as a floor.
fn error_time_chart(summary: &CompareSummary) -> String {
    let indirect = summary.heat_buffer == "indirect";
    let mare =
        |a: &ArmResult| if indirect { a.indirect.map_or(f64::NAN, |m| m.mean_abs_rel) } else { a.full.mean_abs_rel };
    let mut out: Vec<Series> = Vec::new();
    for a in &summary.arms {
        let point = (
            a.seconds,
            mare(a),
            format!("{}: {:.3} s, {} records, {}", a.label, a.seconds, opt_u64(a.records), opt_f64(Some(mare(a)))),
        );
        match out.iter_mut().find(|s| s.name == a.series) {
            Some(s) => s.points.push(point),
            None => out.push(Series { name: a.series.clone(), points: vec![point] }),
        }
    }
    let metric = if indirect { "indirect mean |rel|" } else { "mean |rel|" };
    let floor = summary.reference.check.as_ref().map(|c| (c.estimate, "reference's own error"));
    chart::line_chart_with_floor(&format!("{metric} vs render time"), &out, "render time (s)", metric, floor)
}

/// The report's lines on the reference's own error.
fn check_line(s: &CompareSummary) -> String {
    match &s.reference.check {
        None => "reference's own error: unknown (a user file)".into(),
        Some(c) => format!(
            "reference's own error: {} (mean |rel| of the {} buffer, {}) = {:.3}× the best arm's ({}, {}): {}",
            format_number(c.estimate),
            c.buffer,
            c.method,
            c.ratio,
            format_number(c.best_arm_error),
            c.best_arm,
            if c.trustworthy {
                "at most a tenth, so the metrics measure the arms".to_string()
            } else {
                format!(
                    "NOT at most a tenth ({}): the metrics partly measure the reference's noise",
                    super::TRUSTWORTHY_RATIO
                )
            }
        ),
    }
}

fn settings_lines(s: &CompareSummary) -> Vec<String> {
    let r = &s.reference;
    let how = match (r.origin, &r.sizing) {
        (super::ReferenceOrigin::File, _) => String::new(),
        (super::ReferenceOrigin::Cached, _) => format!(", cached from an earlier run ({})", r.path),
        (super::ReferenceOrigin::Extended, Some(z)) => format!(
            ", {} batches cached from an earlier run, {} added in {:.2} s ({})",
            z.batches - z.rendered_batches,
            z.rendered_batches,
            r.seconds.unwrap_or(0.0),
            r.path
        ),
        _ => format!(", rendered in {:.2} s ({})", r.seconds.unwrap_or(0.0), r.path),
    };
    let sized = match &r.sizing {
        None => String::new(),
        Some(z) => {
            let unit = match z.batch {
                super::ReferenceKind::BruteForce { rays } => format!("{rays} rays"),
                super::ReferenceKind::Path { spp } => format!("{spp} spp"),
            };
            let stop = if z.capped {
                format!("stopped by the cap of {} batches", z.cap)
            } else {
                format!("until its own error was at most {} of the best arm's", super::TRUSTWORTHY_RATIO)
            };
            format!(" (sized to the arms: {} independent batches of {unit}, {stop})", z.batches)
        }
    };
    let bounces = r.max_bounces.map(|v| v.to_string()).unwrap_or_else(|| "?".into());
    let reference = match (r.kind.as_str(), r.rays, r.spp) {
        ("file", _, _) => format!("user file {}", r.path),
        ("bruteforce", Some(rays), _) => format!(
            "brute-force same-sample integrator: {rays} stratified bounce rays at every camera sample of the arms ({} spp){sized}, no cache, {bounces} bounces{how}",
            s.spp
        ),
        (_, _, spp) => format!(
            "path tracer, {} spp{sized}, {bounces} bounces{how}",
            spp.map(|v| v.to_string()).unwrap_or_else(|| "?".into())
        ),
    };
    vec![
        format!("scene: {}", s.scene),
        format!(
            "resolution {}x{}, {} spp, cache bounces {}, {} gather rays per record, {} threads",
            s.resolution[0], s.resolution[1], s.spp, s.bounces, s.gather_rays, s.threads
        ),
        format!("reference: {reference}"),
        check_line(s),
        format!("reference has an indirect buffer: {}", if r.has_indirect { "yes" } else { "no (full images only)" }),
        format!(
            "heat maps: relative error |x − r| / (r + 0.01) of the {} buffer; white = {}",
            s.heat_buffer,
            format_number(s.heat_scale as f64)
        ),
        format!("world build {:.2} s (once for all arms); time = render time per arm", s.world_build_seconds),
    ]
}

/// `report.md`.
pub fn markdown(s: &CompareSummary) -> String {
    let mut out = format!("# irrgrad compare: {}\n\n", s.scene);
    for l in settings_lines(s) {
        out += &format!("- {l}\n");
    }
    for n in &s.notes {
        out += &format!("- note: {n}\n");
    }
    let (header, rows) = table(s);
    out += &format!("\n| {} |\n|{}\n", header.join(" | "), " --- |".repeat(header.len()));
    for r in rows {
        out += &format!("| {} |\n", r.join(" | "));
    }
    out += "\nMetrics: RMSE, relMSE = mean((x − r)² / (r² + 0.01)), mean |rel| = mean(|x − r| / (r + 0.01)), max = largest absolute error; \"ind.\" = indirect-only buffer ρ/π·E; one-sidedness: §6.3 item 4 (0 = interpolation, 1 = extrapolation).\n\n";
    out += &format!("Reference: ![reference]({})", s.reference.preview);
    if let Some(p) = &s.reference.indirect_preview {
        out += &format!(" ![reference indirect]({p})");
    }
    out += "\n\n";
    for a in &s.arms {
        out += &format!("### {}\n\n![image]({}) ![error]({})", a.label, a.images.preview, a.images.heat);
        if let Some(p) = &a.images.records {
            out += &format!(" ![records]({p})");
        }
        if let Some(p) = &a.images.one_sidedness {
            out += &format!(" ![one-sidedness]({p})");
        }
        out += "\n\n";
    }
    out += "Files: [report.html](report.html), [results.csv](results.csv), [results.json](results.json)\n";
    out
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em;color:#222}table{border-collapse:collapse;font-size:13px}\
td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}td:first-child,th:first-child{text-align:left}\
th{background:#f3f3f3}td.best{font-weight:bold;background:#e8f5e9}.row{display:flex;flex-wrap:wrap;gap:10px;margin:6px 0 16px}\
figure{margin:0}figcaption{font-size:12px;color:#555}img{width:256px;image-rendering:pixelated;border:1px solid #ccc}\
.notes{color:#a05000}";

fn figure(src: &str, caption: &str) -> String {
    format!(
        r#"<figure><a href="{0}"><img src="{0}" alt="{1}"></a><figcaption>{1}</figcaption></figure>"#,
        escape(src),
        escape(caption)
    )
}

/// `report.html`: settings, notes, the table (best value per metric in bold), the charts, and
/// per arm its image, error heat map, record overlay and one-sidedness map beside the reference.
pub fn html(s: &CompareSummary) -> String {
    let mut h = String::new();
    let _ = write!(h, "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>irrgrad compare: {}</title><style>{STYLE}</style></head><body>", escape(&s.scene));
    let _ = write!(h, "<h1>irrgrad compare: {}</h1><ul>", escape(&s.scene));
    for l in settings_lines(s) {
        let _ = write!(h, "<li>{}</li>", escape(&l));
    }
    h += "</ul>";
    if !s.notes.is_empty() {
        h += "<ul class=\"notes\">";
        for n in &s.notes {
            let _ = write!(h, "<li>{}</li>", escape(n));
        }
        h += "</ul>";
    }
    let (header, rows) = table(s);
    let best = best_rows(s);
    h += "<h2>Metrics</h2><table><tr>";
    for c in &header {
        let _ = write!(h, "<th>{}</th>", escape(c));
    }
    h += "</tr>";
    for (i, r) in rows.iter().enumerate() {
        h += "<tr>";
        for (c, cell) in r.iter().enumerate() {
            let class = if c >= 5 && best[c - 5] == Some(i) { " class=\"best\"" } else { "" };
            let _ = write!(h, "<td{class}>{}</td>", escape(cell));
        }
        h += "</tr>";
    }
    h += "</table><p>RMSE; relMSE = mean((x − r)² / (r² + 0.01)); mean |rel| = mean(|x − r| / (r + 0.01)); max = largest absolute error. \
          \"ind.\" = the indirect-only buffer ρ/π·E (§6.3 item 2). One-sidedness: weighted mean tangent-plane offset of the contributing \
          records over their mean distance (0 = interpolation, 1 = extrapolation; §6.3 item 4).</p>";
    let (records_svg, time_svg) = charts(s);
    h += "<h2>Error vs cost</h2><div class=\"row\">";
    h += &records_svg;
    h += &time_svg;
    h += &error_time_chart(s);
    h += "</div><h2>Images</h2><div class=\"row\">";
    h += &figure(&s.reference.preview, "reference");
    if let Some(p) = &s.reference.indirect_preview {
        h += &figure(p, "reference indirect");
    }
    h += "</div>";
    for a in &s.arms {
        let _ = write!(
            h,
            "<h3>{} <small><a href=\"{}\">EXR</a></small></h3><div class=\"row\">",
            escape(&a.label),
            escape(&a.images.exr)
        );
        h += &figure(&a.images.preview, "image");
        h += &figure(&a.images.heat, &format!("relative error ({})", s.heat_buffer));
        if let Some(p) = &a.images.records {
            h += &figure(p, "records");
        }
        if let Some(p) = &a.images.one_sidedness {
            h += &figure(p, "one-sidedness (0..1)");
        }
        h += "</div>";
    }
    h += "<p>Data: <a href=\"results.csv\">results.csv</a> · <a href=\"results.json\">results.json</a> · <a href=\"report.md\">report.md</a>";
    if s.reference.origin != super::ReferenceOrigin::File {
        h += " · <a href=\"reference.exr\">reference.exr</a>";
    }
    h += "</p></body></html>\n";
    h
}
