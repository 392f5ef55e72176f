//! `report.html` and the SVG plots of an output folder.
//!
//! [`render`] reads what `design` and `simulate` wrote (summary.json, manifest.toml, the
//! CSV tables, bump_summary.json, robustness.json), writes every figure of
//! [`super::figures`] as `plot_*.svg` and one self-contained `report.html`: inline CSS and
//! inline SVG, no scripts, no network, well-formed XML (polyglot HTML5), the same bytes for
//! the same files (wall times are left out).

use super::figures::{self, read_csv, read_optional, ReportError};
use super::svg::{escape, Figure};
use std::fmt::Write as _;
use std::path::Path;

/// The files [`render`] wrote, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// File names inside the folder (`plot_*.svg`, then `report.html`).
    pub files: Vec<String>,
}

fn read_json(dir: &Path, file: &str) -> Result<Option<serde_json::Value>, ReportError> {
    let path = dir.join(file);
    let Some(text) = read_optional(&path)? else {
        return Ok(None);
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| ReportError::Malformed {
            path,
            message: e.to_string(),
        })
}

/// A number for a table cell: 4 significant digits in the range where that reads well.
fn num(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let d = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.3e}")
    }
}

fn cell(v: Option<&serde_json::Value>) -> String {
    match v {
        None | Some(serde_json::Value::Null) => "—".into(),
        Some(serde_json::Value::Number(n)) if n.is_u64() || n.is_i64() => n.to_string(),
        Some(serde_json::Value::Number(n)) => n.as_f64().map_or_else(|| n.to_string(), num),
        Some(serde_json::Value::Bool(b)) => if *b { "yes" } else { "no" }.into(),
        Some(serde_json::Value::String(s)) => escape(s),
        Some(other) => escape(&other.to_string()),
    }
}

/// A JSON number in its shortest round-trip form (for parameters, not results).
fn plain(v: Option<&serde_json::Value>) -> String {
    match v.and_then(|x| x.as_f64()) {
        Some(x) => crate::io::format_number(x),
        None => cell(v),
    }
}

/// The cells of the object `v` at the summary keys of `columns` (`(header, key)` pairs).
fn cells(v: &serde_json::Value, columns: &[(&str, &str)]) -> Vec<String> {
    columns.iter().map(|(_, key)| cell(v.get(*key))).collect()
}

/// Columns of the designs table between the design name and the reduced controller:
/// (header, key of the design in `summary.json`).
const DESIGN_COLUMNS: &[(&str, &str)] = &[
    ("status", "status"),
    ("order", "controller_order"),
    ("peak μ (own structure)", "mu_peak"),
    ("lower bound", "mu_lower_peak"),
    ("floor", "mu_floor"),
    ("peak μ (mixed structure)", "mu_peak_mixed"),
    ("nominal performance", "nominal_performance_peak"),
    ("robust stability (mixed)", "robust_stability_peak_mixed"),
    ("robust performance", "robust_performance"),
    ("certified", "certified"),
];

/// Columns of an iteration table: (header, key of an iteration in `summary.json`).
const ITERATION_COLUMNS: &[(&str, &str)] = &[
    ("iteration", "iteration"),
    ("controller order", "controller_order"),
    ("D-scale order", "d_scale_order"),
    ("G-scale order", "g_scale_order"),
    ("γ achieved", "gamma"),
    ("peak μ", "mu_peak"),
    ("at ω [rad/s]", "mu_peak_omega"),
    ("note", "note"),
];

fn table(s: &mut String, header: &[&str], rows: &[Vec<String>]) {
    s.push_str("<table>\n<thead><tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            if c.parse::<f64>().is_ok() || c == "—" {
                let _ = write!(s, "<td class=\"n\">{c}</td>");
            } else {
                let _ = write!(s, "<td>{c}</td>");
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody>\n</table>\n");
}

const STYLE: &str = "body{font-family:Helvetica,Arial,sans-serif;margin:2em auto;max-width:1700px;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:0.6em 0}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}\
th{background:#f2f2f2}td.n{text-align:right;font-variant-numeric:tabular-nums}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto}figcaption{font-size:0.9em;color:#555}\
pre{background:#f7f7f7;padding:0.8em;overflow:auto}.note{color:#555;font-size:0.92em}.warn{color:#a00}";

/// The run identifier of the folder ([`crate::io::run_id`]) from `manifest.toml` and
/// `summary.json`, and a warning when they differ: files of two runs are mixed.
fn run_id_note(s: &mut String, manifest: Option<&str>, summary: Option<&str>) {
    let from_manifest = manifest.and_then(crate::io::manifest_run_id);
    match (from_manifest, summary) {
        (Some(a), Some(b)) if a != b => {
            let _ = writeln!(
                s,
                "<p class=\"warn\"><b>Warning: files of two runs are mixed in this folder</b>: manifest.toml has run id {} but summary.json has {}; rerun the design into an empty folder.</p>",
                escape(a),
                escape(b)
            );
        }
        (Some(id), _) | (None, Some(id)) => {
            let _ = writeln!(s, "<p class=\"note\">Run id {}.</p>", escape(id));
        }
        (None, None) => {}
    }
}

fn config_section(s: &mut String, manifest: &str) {
    s.push_str("<h2 id=\"config\">Configuration</h2>\n");
    let Ok(v) = manifest.parse::<toml::Table>() else {
        s.push_str("<p class=\"note\">manifest.toml could not be parsed.</p>\n");
        return;
    };
    let mut rows = Vec::new();
    for section in [
        "vehicle",
        "uncertainty",
        "synthesis",
        "reduction",
        "simulation",
    ] {
        let Some(t) = v.get(section).and_then(|x| x.as_table()) else {
            continue;
        };
        let text: Vec<String> = t
            .iter()
            .filter(|(_, x)| !x.is_table())
            .map(|(k, x)| format!("{k} = {x}"))
            .collect();
        rows.push(vec![escape(section), escape(&text.join(", "))]);
    }
    if !rows.is_empty() {
        table(s, &["section", "values"], &rows);
    }
    let _ = write!(
        s,
        "<details><summary>manifest.toml (the resolved config; rerun it with <code>suspmu design manifest.toml</code>)</summary>\n<pre>{}</pre>\n</details>\n",
        escape(manifest)
    );
}

fn designs_section(s: &mut String, summary: &serde_json::Value) {
    let Some(designs) = summary.get("designs").and_then(|d| d.as_object()) else {
        return;
    };
    s.push_str("<h2 id=\"results\">Results</h2>\n");
    let mut rows = Vec::new();
    for (name, d) in designs {
        let reduced = d.get("reduced").map_or_else(
            || "—".to_string(),
            |r| match r.get("order") {
                Some(o) if !o.is_null() => format!(
                    "order {} ({}), μ {}",
                    cell(Some(o)),
                    cell(r.get("method")),
                    cell(r.get("mu_peak"))
                ),
                _ => cell(r.get("status")),
            },
        );
        let mut row = vec![escape(name)];
        row.extend(cells(d, DESIGN_COLUMNS));
        row.push(reduced);
        rows.push(row);
    }
    let mut header = vec!["design"];
    header.extend(DESIGN_COLUMNS.iter().map(|(h, _)| *h));
    header.push("reduced controller");
    table(s, &header, &rows);
    s.push_str("<p class=\"note\">Every μ is a certified upper bound (its D,G certificate checked by an eigenvalue solve). The floor is the controller-independent lower bound at the tyre-hop invariant point: the body accelerations there are the same for every controller, so no design can go below it.</p>\n");
    for (name, d) in designs {
        if let Some(reason) = d.get("reason").and_then(|r| r.as_str()) {
            let _ = writeln!(s, "<p><b>{}</b>: {}</p>", escape(name), escape(reason));
        }
    }
}

/// Columns of the α search's trial table: (header, key of a trial in `summary.json`).
const TRIAL_COLUMNS: &[(&str, &str)] = &[
    ("level α", "alpha"),
    ("trial", "kind"),
    ("peak μ", "mu_peak"),
    ("certified at the target", "passed"),
    ("note", "note"),
];

/// The cells of one α trial; a floor proof shows as its own kind, with the floor as a
/// lower bound in the μ column.
fn trial_cells(t: &serde_json::Value) -> Vec<String> {
    let mut row = cells(t, TRIAL_COLUMNS);
    if let Some(value) = t.get("floor").and_then(|f| f.get("value")) {
        row[1] = "floor proof".into();
        row[2] = format!("≥ {}", cell(Some(value)));
    }
    row
}

/// Whether a design of `summary` carries an `alpha` record (`objective =
/// "max_performance"`).
fn has_alpha(summary: &serde_json::Value) -> bool {
    summary
        .get("designs")
        .and_then(|d| d.as_object())
        .is_some_and(|m| {
            m.values()
                .any(|d| d.get("alpha").is_some_and(|a| a.is_object()))
        })
}

/// The performance-level search of each `max_performance` design: the exported level, its
/// bracket and every trial (syntheses and analyses of their controllers).
fn alpha_section(s: &mut String, summary: &serde_json::Value) {
    let Some(designs) = summary.get("designs").and_then(|d| d.as_object()) else {
        return;
    };
    let with_alpha: Vec<_> = designs
        .iter()
        .filter_map(|(n, d)| d.get("alpha").filter(|a| a.is_object()).map(|a| (n, a)))
        .collect();
    if with_alpha.is_empty() {
        return;
    }
    s.push_str("<h2 id=\"alpha\">Performance level α</h2>\n");
    s.push_str("<p class=\"note\">The comfort weights w_p1, w_p2 are scaled by α, and each design is the one of the largest level with a certified peak μ at the target whose controller keeps every sampled flexible vehicle stable. A synthesis trial runs D–K / D,G–K at its level; an analysis trial certifies an earlier synthesis's controller at a higher level without a new synthesis; a floor proof shows that the controller-independent floor at its level exceeds the target, so that no controller certifies it, and runs no synthesis. α_high is the smallest level where a synthesis failed or a floor proof holds.</p>\n");
    // The ride budget (`[ride] budget`): one config, the same record for every design.
    if let Some(b) = designs.values().find_map(|d| d.get("ride_budget")) {
        let speeds: Vec<String> = b
            .get("speeds_m_s")
            .and_then(|v| v.as_array())
            .map(|v| {
                v.iter()
                    .filter_map(|x| x.as_f64())
                    .map(|x| x.to_string())
                    .collect()
            })
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "<p class=\"note\">Ride budget: every controller a design accepts (an iterate that reaches the target, an α trial's controller, a reduced controller) keeps each comfort, travel and tyre-load RMS within {} × the passive car's at {} m/s on {}; a trial whose controllers break it fails.</p>",
            b.get("budget")
                .and_then(|x| x.as_f64())
                .map_or_else(|| "—".to_string(), |x| x.to_string()),
            speeds.join(", "),
            escape(b.get("vehicles").and_then(|v| v.as_str()).unwrap_or("the budget's vehicles"))
        );
    }
    for (name, a) in with_alpha {
        let _ = writeln!(
            s,
            "<h3>{}: α = {}, bracket [{}, {}] ({})</h3>",
            escape(name),
            cell(a.get("alpha")),
            cell(a.get("alpha_low")),
            cell(a.get("alpha_high")),
            cell(a.get("status"))
        );
        let rows: Vec<Vec<String>> = a
            .get("trials")
            .and_then(|t| t.as_array())
            .map(|t| t.iter().map(trial_cells).collect())
            .unwrap_or_default();
        let header: Vec<&str> = TRIAL_COLUMNS.iter().map(|(h, _)| *h).collect();
        table(s, &header, &rows);
    }
}

/// The level and iteration table of the synthesis trial that designed a design's exported
/// controller, when an analysis trial certified it at a higher level (`None` otherwise).
fn designing_synthesis(
    d: &serde_json::Value,
) -> Option<(serde_json::Value, &Vec<serde_json::Value>)> {
    let a = d.get("alpha")?;
    let at = a.get("designed_at")?;
    if at.as_f64()? == a.get("alpha")?.as_f64()? {
        return None;
    }
    let syn = a.get("trials")?.as_array()?.iter().find(|t| {
        t.get("kind").and_then(|k| k.as_str()) == Some("synthesis")
            && t.get("alpha").and_then(|x| x.as_f64()) == at.as_f64()
    })?;
    Some((at.clone(), syn.get("iterations")?.as_array()?))
}

fn iterations_section(s: &mut String, summary: &serde_json::Value) {
    let Some(designs) = summary.get("designs").and_then(|d| d.as_object()) else {
        return;
    };
    let with_rows: Vec<_> = designs
        .iter()
        .filter_map(|(n, d)| {
            d.get("iterations")
                .and_then(|i| i.as_array())
                .filter(|a| !a.is_empty())
                .map(|a| (n, a))
        })
        .collect();
    if with_rows.is_empty() {
        return;
    }
    s.push_str("<h2 id=\"iterations\">Iteration tables</h2>\n");
    for (name, its) in with_rows {
        let method = if name == "mixed" {
            "D,G–K iteration (mixed μ synthesis, as in the paper's Table 2)"
        } else {
            "D–K iteration (complex μ synthesis, as in the paper's Table 1)"
        };
        let _ = writeln!(s, "<h3>{}: {method}</h3>", escape(name));
        let header: Vec<&str> = ITERATION_COLUMNS.iter().map(|(h, _)| *h).collect();
        // A controller certified by an analysis trial was designed by an earlier
        // synthesis: its table is the one that made it.
        if let Some((at, syn)) = designing_synthesis(&designs[name.as_str()]) {
            let _ = writeln!(
                s,
                "<p class=\"note\">The exported controller was designed by the synthesis at α = {} and certified at α = {} by an analysis; the synthesis's iterations:</p>",
                cell(Some(&at)),
                cell(designs[name.as_str()].get("alpha").and_then(|a| a.get("alpha")))
            );
            let rows: Vec<Vec<String>> = syn.iter().map(|r| cells(r, ITERATION_COLUMNS)).collect();
            table(s, &header, &rows);
            s.push_str("<p class=\"note\">The analysis at the exported level:</p>\n");
        }
        let rows: Vec<Vec<String>> = its.iter().map(|r| cells(r, ITERATION_COLUMNS)).collect();
        table(s, &header, &rows);
    }
}

fn reduction_section(s: &mut String, dir: &Path, names: &[String]) -> Result<(), ReportError> {
    let mut any = false;
    for name in names {
        let Some(csv) = read_csv(dir, &format!("reduction_{name}.csv"))? else {
            continue;
        };
        if !any {
            s.push_str("<h2 id=\"reduction\">Controller order reduction</h2>\n");
            any = true;
        }
        let _ = writeln!(s, "<h3>{}</h3>", escape(name));
        let header: Vec<&str> = csv.header.iter().map(String::as_str).collect();
        let rows: Vec<Vec<String>> = csv
            .rows
            .iter()
            .map(|r| {
                r.iter()
                    .map(|c| match c.parse::<f64>() {
                        Ok(_) if c.parse::<i64>().is_ok() => c.clone(),
                        Ok(v) => num(v),
                        Err(_) if c.is_empty() => "—".into(),
                        Err(_) => escape(c),
                    })
                    .collect()
            })
            .collect();
        table(s, &header, &rows);
    }
    Ok(())
}

fn simulation_section(
    s: &mut String,
    bump: Option<&serde_json::Value>,
    robustness: Option<&serde_json::Value>,
) {
    if bump.is_none() && robustness.is_none() {
        return;
    }
    s.push_str("<h2 id=\"simulation\">Flexible vehicle: bump and sampled vehicles</h2>\n");
    if let Some(b) = bump {
        if let Some(p) = b.get("bump") {
            let _ = writeln!(
                s,
                "<p>1 − cos bump of height {} m and length {} m at {} m/s (rear wheel {} s later), time step {} s.</p>",
                plain(p.get("height")),
                plain(p.get("length")),
                plain(p.get("speed")),
                plain(p.get("rear_delay_s")),
                plain(p.get("dt"))
            );
        }
        if let Some(designs) = b.get("designs").and_then(|d| d.as_object()) {
            let names: Vec<&String> = designs.keys().collect();
            let mut header = vec!["signal".to_string(), "unit".to_string()];
            for n in &names {
                for what in ["peak", "RMS", "settling [s]"] {
                    header.push(format!("{n} {what}"));
                }
            }
            let mut rows = Vec::new();
            for sig in crate::io::contract::BUMP_SIGNALS {
                let mut row = vec![escape(sig), escape(figures::unit(sig))];
                for n in &names {
                    let m = designs
                        .get(n.as_str())
                        .and_then(|d| d.get("signals"))
                        .and_then(|x| x.get(sig));
                    for key in ["peak", "rms", "settling_time_s"] {
                        row.push(cell(m.and_then(|m| m.get(key))));
                    }
                }
                rows.push(row);
            }
            let header: Vec<&str> = header.iter().map(String::as_str).collect();
            table(s, &header, &rows);
            s.push_str("<p class=\"note\">Peak of |signal|, RMS over the run and 2 % settling time; a design without numbers left the flexible vehicle unstable (its status is in bump_summary.json).</p>\n");
        }
    }
    if let Some(r) = robustness {
        if let Some(designs) = r.get("designs").and_then(|d| d.as_object()) {
            let rows: Vec<Vec<String>> = designs
                .iter()
                .map(|(name, d)| {
                    vec![
                        escape(name),
                        cell(d.get("stable")),
                        cell(d.get("fraction_stable")),
                        cell(d.get("worst").and_then(|w| w.get("max_real_part"))),
                    ]
                })
                .collect();
            s.push_str(
                "<h3>Sampled vehicles (uniform in the uncertainty box, plus its vertices)</h3>\n",
            );
            table(
                s,
                &[
                    "design",
                    "stable samples",
                    "fraction stable",
                    "worst max Re(pole) [1/s]",
                ],
                &rows,
            );
        }
        if let Some(f) = r.get("model_failures").and_then(|m| m.as_array()) {
            if !f.is_empty() {
                let _ = writeln!(
                    s,
                    "<p class=\"note\">{} sampled vehicles could not be built (see robustness.json).</p>",
                    f.len()
                );
            }
        }
    }
}

/// Writes the SVG plots and `report.html` of an output folder.
///
/// # Errors
/// [`ReportError::Empty`] if the folder holds neither `summary.json` nor `bump.csv`;
/// [`ReportError::Malformed`]/[`ReportError::Io`] for unreadable files;
/// [`ReportError::Output`] if a file cannot be written.
pub fn render(dir: &Path) -> Result<Rendered, ReportError> {
    let summary = read_json(dir, "summary.json")?;
    let bump = read_json(dir, "bump_summary.json")?;
    let robustness = read_json(dir, "robustness.json")?;
    let ride = read_json(dir, "ride_summary.json")?;
    if summary.is_none() && !dir.join("bump.csv").is_file() {
        return Err(ReportError::Empty(dir.to_path_buf()));
    }
    let figs = figures::figures(dir, summary.as_ref())?;
    let mut files = Vec::new();
    let mut svgs = Vec::new();
    for (file, fig) in &figs {
        let svg = fig.to_svg();
        crate::io::atomic_write(&dir.join(file), svg.as_bytes())?;
        files.push(file.clone());
        svgs.push((file, fig, svg));
    }
    let mut ride_svgs = Vec::new();
    for (file, fig) in ride
        .as_ref()
        .map(super::ride::ride_figures)
        .unwrap_or_default()
    {
        let svg = fig.to_svg();
        crate::io::atomic_write(&dir.join(&file), svg.as_bytes())?;
        files.push(file.clone());
        ride_svgs.push((file, fig, svg));
    }
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n<title>suspmu design report</title>\n");
    let _ = writeln!(s, "<style>{STYLE}</style>\n</head>\n<body>");
    s.push_str("<h1>suspmu design report</h1>\n");
    let version = summary
        .as_ref()
        .and_then(|v| v.get("suspmu_version"))
        .and_then(|v| v.as_str())
        .unwrap_or(env!("CARGO_PKG_VERSION"));
    let _ = writeln!(
        s,
        "<p class=\"note\">Written by suspmu {} from the files of this folder. Robust active-suspension design after Gáspár, Szászi &amp; Bokor, <i>Design of robust controllers for active vehicle suspensions</i>.</p>",
        escape(version)
    );
    s.push_str("<p>");
    let mut toc = vec![("config", "Configuration")];
    if let Some(sm) = &summary {
        toc.push(("results", "Results"));
        if has_alpha(sm) {
            toc.push(("alpha", "Performance level"));
        }
        toc.extend([
            ("iterations", "Iteration tables"),
            ("reduction", "Reduction"),
        ]);
    }
    if bump.is_some() || robustness.is_some() {
        toc.push(("simulation", "Simulation"));
    }
    if ride.is_some() {
        toc.push(("ride", "Ride"));
    }
    toc.push(("figures", "Figures"));
    let links: Vec<String> = toc
        .iter()
        .map(|(id, t)| format!("<a href=\"#{id}\">{t}</a>"))
        .collect();
    s.push_str(&links.join(" · "));
    s.push_str("</p>\n");
    let manifest = read_optional(&dir.join("manifest.toml"))?;
    run_id_note(
        &mut s,
        manifest.as_deref(),
        summary
            .as_ref()
            .and_then(|v| v.get("run_id"))
            .and_then(|v| v.as_str()),
    );
    if let Some(m) = manifest {
        config_section(&mut s, &m);
    } else {
        s.push_str("<h2 id=\"config\">Configuration</h2>\n<p class=\"note\">No manifest.toml in this folder.</p>\n");
    }
    if let Some(sm) = &summary {
        designs_section(&mut s, sm);
        alpha_section(&mut s, sm);
        iterations_section(&mut s, sm);
        let names: Vec<String> = sm
            .get("designs")
            .and_then(|d| d.as_object())
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default();
        reduction_section(&mut s, dir, &names)?;
    }
    simulation_section(&mut s, bump.as_ref(), robustness.as_ref());
    if let Some(r) = &ride {
        super::ride::ride_section(&mut s, r, &ride_svgs)?;
    }
    s.push_str("<h2 id=\"figures\">Figures</h2>\n");
    for (file, fig, svg) in &svgs {
        figure_html(&mut s, file, fig, svg);
    }
    s.push_str("</body>\n</html>\n");
    crate::io::atomic_write(&dir.join("report.html"), s.as_bytes())?;
    files.push("report.html".to_string());
    Ok(Rendered { files })
}

/// An inline SVG figure with its caption (title and file name).
pub(crate) fn figure_html(s: &mut String, file: &str, fig: &Figure, svg: &str) {
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        "<figure id=\"{}-figure\">\n{}<figcaption>{} ({})</figcaption>\n</figure>",
        escape(&fig.id),
        svg,
        escape(&fig.title),
        escape(file)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_well() {
        assert_eq!(num(1.039712), "1.040");
        assert_eq!(num(0.7234), "0.7234");
        assert_eq!(num(8209.29), "8209");
        assert_eq!(num(2.4e-7), "2.400e-7");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(f64::NAN), "—");
    }

    #[test]
    fn an_empty_folder_is_an_error_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(render(dir.path()), Err(ReportError::Empty(_))));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    /// A `max_performance` design gets its α record: level, bracket and every trial, each
    /// with its kind; a folder without one gets no such section.
    #[test]
    fn the_alpha_search_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        let summary = serde_json::json!({
            "designs": {"mixed": {
                "status": "target_reached", "mu_peak": 0.9975,
                "iterations": [{"iteration": 1, "mu_peak": 0.9975, "note": "warm start from a given controller"}],
                "alpha": {
                    "alpha": 3.9759, "alpha_low": 3.9759, "alpha_high": 4.0,
                    "status": "bracketed", "designed_at": 4.0,
                    "trials": [
                        {"alpha": 1.0, "kind": "synthesis", "mu_peak": 0.6745, "passed": true, "note": "at iteration 1"},
                        {"alpha": 4.0, "kind": "synthesis", "mu_peak": 1.0005, "passed": false, "note": "iteration limit",
                         "iterations": [{"iteration": 1, "mu_peak": 1.1177, "note": "first"},
                                        {"iteration": 2, "mu_peak": 1.0005, "note": "second"}]},
                        {"alpha": 3.9759, "kind": "analysis", "mu_peak": 0.9975, "passed": true, "note": "analysis of the controller designed at alpha 4.0000"},
                        {"alpha": 6.0, "kind": "synthesis", "mu_peak": null, "passed": false, "note": "floor",
                         "floor": {"value": 1.2234, "omega_rad_s": 57.2, "delta": [0.1]}}
                    ]
                }
            }}
        });
        std::fs::write(dir.path().join("summary.json"), summary.to_string()).unwrap();
        render(dir.path()).unwrap();
        let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
        assert!(html.contains("<h2 id=\"alpha\">Performance level α</h2>"));
        assert!(html.contains("<a href=\"#alpha\">"));
        assert!(
            html.contains("mixed: α = 3.976, bracket [3.976, 4.000] (bracketed)"),
            "{html}"
        );
        assert_eq!(html.matches("<td>analysis</td>").count(), 1);
        assert_eq!(html.matches("<td>synthesis</td>").count(), 2);
        // A floor proof is its own kind, its floor a lower bound in the μ column.
        assert_eq!(html.matches("<td>floor proof</td>").count(), 1);
        assert!(html.contains("≥ 1.223"), "{html}");
        // The iteration tables show the synthesis that designed the exported controller,
        // then the analysis at the exported level.
        assert!(
            html.contains("designed by the synthesis at α = 4.000 and certified at α = 3.976"),
            "{html}"
        );
        let it = &html[html.find("id=\"iterations\"").unwrap()..];
        let (second, warm) = (
            it.find("<td>second</td>").unwrap(),
            it.find("<td>warm start").unwrap(),
        );
        assert!(second < warm);
        let plain = tempfile::tempdir().unwrap();
        std::fs::write(
            plain.path().join("summary.json"),
            serde_json::json!({"designs": {"mixed": {"status": "stalled"}}}).to_string(),
        )
        .unwrap();
        render(plain.path()).unwrap();
        let html = std::fs::read_to_string(plain.path().join("report.html")).unwrap();
        assert!(!html.contains("id=\"alpha\""));
    }

    #[test]
    fn malformed_summary_is_reported_with_its_path() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("summary.json"), "{ not json").unwrap();
        let e = render(dir.path()).unwrap_err();
        assert!(e.to_string().contains("summary.json"), "{e}");
    }
}
