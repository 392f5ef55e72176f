//! Deterministic SVG line charts: the figures of the design report.
//!
//! A [`Figure`] is a grid of [`Panel`]s sharing one legend; a panel has a linear or
//! logarithmic x and y axis and any number of [`Series`]. The output is plain SVG 1.1 (no
//! scripts, no external fonts or references), the same bytes for the same data, and small:
//! a series with more points than the panel has pixels is thinned by keeping, for every
//! pixel column, the first, lowest, highest and last point (min–max decimation), which
//! keeps every peak that could be seen at that resolution.
//!
//! Each series is drawn inside `<g data-series="NAME">` and each panel inside
//! `<g data-panel="TITLE">`, so that tests and scripts can find them.

use std::fmt::Write as _;

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic; values ≤ 0 are not drawn.
    Log,
}

/// Line pattern (the paper's Fig. 6 distinguishes its designs by pattern).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    /// Solid line.
    Solid,
    /// Dashed line.
    Dashed,
    /// Dotted line.
    Dotted,
    /// Dash-dotted line.
    DashDot,
}

impl Dash {
    fn dasharray(self) -> Option<&'static str> {
        match self {
            Dash::Solid => None,
            Dash::Dashed => Some("7 4"),
            Dash::Dotted => Some("1.5 3"),
            Dash::DashDot => Some("8 3 1.5 3"),
        }
    }
}

/// Colour-blind-safe palette (Okabe & Ito, 2008), indexed by [`Series::color`].
pub const PALETTE: [&str; 7] = [
    "#0072B2", "#D55E00", "#009E73", "#000000", "#CC79A7", "#E69F00", "#56B4E9",
];

/// One line of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (series of the same name in several panels share one entry).
    pub name: String,
    /// Points (x, y); a non-finite value (or ≤ 0 on a log axis) breaks the line.
    pub points: Vec<(f64, f64)>,
    /// Index into [`PALETTE`] (taken modulo its length).
    pub color: usize,
    /// Line pattern.
    pub dash: Dash,
    /// Draw a dot at every point (for short series such as iteration tables).
    pub markers: bool,
}

/// One chart of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the y axis.
    pub y_scale: Scale,
    /// The lines.
    pub series: Vec<Series>,
    /// Horizontal reference lines (y value, label), e.g. μ = 1; they are kept in view.
    pub reference: Vec<(f64, String)>,
    /// Largest y span shown (linear axes): a dB response falling towards −400 dB at an
    /// exact zero would otherwise flatten everything else. The top of the data is kept.
    pub max_y_span: Option<f64>,
    /// The x values are whole numbers (orders, iterations): whole-number ticks and one
    /// unit of room on each side.
    pub integer_x: bool,
}

impl Panel {
    /// An empty panel with the given title, labels and scales.
    pub fn new(title: &str, x_label: &str, y_label: &str, x_scale: Scale, y_scale: Scale) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            x_scale,
            y_scale,
            series: Vec::new(),
            reference: Vec::new(),
            max_y_span: None,
            integer_x: false,
        }
    }
}

/// A grid of panels with a title and a shared legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Identifier: prefix of the element ids, unique within an HTML page that inlines
    /// several figures (letters, digits and `-` only).
    pub id: String,
    /// Title on top.
    pub title: String,
    /// Panels per row (at least 1).
    pub columns: usize,
    /// One legend for the whole figure (the panels show the same series, e.g. one per
    /// design); otherwise every panel has its own legend above its chart.
    pub shared_legend: bool,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

const PANEL_W: f64 = 420.0;
const PANEL_H: f64 = 270.0;
const MARGIN_L: f64 = 64.0;
const MARGIN_R: f64 = 16.0;
const MARGIN_T: f64 = 26.0;
const MARGIN_B: f64 = 42.0;
const TITLE_H: f64 = 30.0;
const LEGEND_ROW_H: f64 = 18.0;
const LEGEND_ENTRY_W: f64 = 190.0;
const PANEL_ENTRY_W: f64 = 170.0;

/// Escapes text for XML character data and attribute values.
pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&#39;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => {}
            c => s.push(c),
        }
    }
    s
}

/// A mapped axis: data interval, scale and tick positions (data units).
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    scale: Scale,
    /// Axis interval in transformed units (log10 for a log axis).
    lo: f64,
    hi: f64,
    /// Major ticks in data units.
    ticks: Vec<f64>,
    /// Minor ticks (log axes: 2…9 per decade when every decade is labelled).
    minor: Vec<f64>,
    /// Decimal places of the linear tick labels.
    decimals: usize,
}

impl Axis {
    fn transform(&self, v: f64) -> Option<f64> {
        match self.scale {
            Scale::Linear => v.is_finite().then_some(v),
            Scale::Log => (v.is_finite() && v > 0.0).then(|| v.log10()),
        }
    }

    /// Fraction 0..1 along the axis, or None if the value cannot be drawn.
    fn fraction(&self, v: f64) -> Option<f64> {
        self.transform(v)
            .map(|t| (t - self.lo) / (self.hi - self.lo))
    }

    fn label(&self, v: f64) -> String {
        match self.scale {
            Scale::Linear => {
                let s = format!("{:.*}", self.decimals, v);
                if s.trim_start_matches('-')
                    .chars()
                    .all(|c| c == '0' || c == '.')
                {
                    format!("{:.*}", self.decimals, 0.0)
                } else {
                    s
                }
            }
            Scale::Log => {
                let k = v.log10().round() as i32;
                if (-3..=4).contains(&k) {
                    let d = if k < 0 { (-k) as usize } else { 0 };
                    format!("{:.*}", d, 10f64.powi(k))
                } else {
                    format!("1e{k}")
                }
            }
        }
    }

    /// A linear axis for whole-number data: whole-number ticks, one unit of room each side.
    fn fit_integer(values: &[f64]) -> Self {
        let (lo, hi) = min_max(values).unwrap_or((0.0, 1.0));
        let lo = (lo.floor() - 1.0).max(if lo >= 0.0 { 0.0 } else { f64::MIN });
        let hi = hi.ceil() + 1.0;
        let raw = nice_step((hi - lo) / 6.0);
        let step = if raw <= 1.0 {
            1.0
        } else if raw == 2.5 {
            2.0
        } else {
            raw
        };
        let lo_t = (lo / step).floor() * step;
        let hi_t = (hi / step).ceil() * step;
        let n = ((hi_t - lo_t) / step).round() as usize;
        Self {
            scale: Scale::Linear,
            lo: lo_t,
            hi: hi_t,
            ticks: (0..=n).map(|i| lo_t + i as f64 * step).collect(),
            minor: Vec::new(),
            decimals: 0,
        }
    }

    /// An axis holding `values` (already filtered to drawable ones), with "nice" ticks.
    fn fit(scale: Scale, values: &[f64], max_span: Option<f64>) -> Self {
        match scale {
            Scale::Linear => {
                let (mut lo, mut hi) = min_max(values).unwrap_or((0.0, 1.0));
                if let Some(span) = max_span {
                    lo = lo.max(hi - span);
                }
                let width = hi - lo;
                if width <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
                    let pad = if hi == 0.0 { 1.0 } else { 0.1 * hi.abs() };
                    lo -= pad;
                    hi += pad;
                }
                let step = nice_step((hi - lo) / 5.0);
                let lo_t = (lo / step + 1e-9).floor() * step;
                let hi_t = (hi / step - 1e-9).ceil() * step;
                let n = ((hi_t - lo_t) / step).round() as usize;
                let ticks: Vec<f64> = (0..=n).map(|i| lo_t + i as f64 * step).collect();
                let k = step.log10().floor();
                let extra = if (step / 10f64.powf(k) - 2.5).abs() < 1e-9 {
                    1.0
                } else {
                    0.0
                };
                let decimals = (extra - k).clamp(0.0, 9.0) as usize;
                Self {
                    scale,
                    lo: lo_t,
                    hi: hi_t,
                    ticks,
                    minor: Vec::new(),
                    decimals,
                }
            }
            Scale::Log => {
                let logs: Vec<f64> = values.iter().map(|v| v.log10()).collect();
                let (lo, hi) = min_max(&logs).unwrap_or((0.0, 1.0));
                let e_lo = (lo + 1e-9).floor();
                let e_hi = (hi - 1e-9).ceil().max(e_lo + 1.0);
                let decades = (e_hi - e_lo) as usize;
                let every = decades.div_ceil(7).max(1);
                let ticks: Vec<f64> = (0..=decades)
                    .step_by(every)
                    .map(|k| 10f64.powf(e_lo + k as f64))
                    .collect();
                let minor = if every == 1 {
                    (0..decades)
                        .flat_map(|k| {
                            let base = 10f64.powf(e_lo + k as f64);
                            (2..10).map(move |m| base * m as f64)
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                Self {
                    scale,
                    lo: e_lo,
                    hi: e_hi,
                    ticks,
                    minor,
                    decimals: 0,
                }
            }
        }
    }
}

fn min_max(values: &[f64]) -> Option<(f64, f64)> {
    values.iter().fold(None, |acc, &v| match acc {
        None => Some((v, v)),
        Some((a, b)) => Some((a.min(v), b.max(v))),
    })
}

/// The smallest of 1, 2, 2.5, 5 × 10^k that is ≥ `raw`.
fn nice_step(raw: f64) -> f64 {
    let raw = if raw.is_finite() && raw > 0.0 {
        raw
    } else {
        1.0
    };
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&s| s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// Thins pixel-space runs to first/min/max/last per pixel column.
fn decimate(run: &[(f64, f64)], width: f64) -> Vec<(f64, f64)> {
    if run.len() as f64 <= 4.0 * width {
        return run.to_vec();
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < run.len() {
        let col = run[i].0.floor();
        let mut j = i;
        let (mut lo, mut hi) = (i, i);
        while j < run.len() && run[j].0.floor() == col {
            if run[j].1 < run[lo].1 {
                lo = j;
            }
            if run[j].1 > run[hi].1 {
                hi = j;
            }
            j += 1;
        }
        let mut keep = vec![i, lo, hi, j - 1];
        keep.sort_unstable();
        keep.dedup();
        out.extend(keep.into_iter().map(|k| run[k]));
        i = j;
    }
    out
}

type LegendEntry = (String, usize, Dash, bool);

fn legend_entries<'a>(panels: impl IntoIterator<Item = &'a Panel>) -> Vec<LegendEntry> {
    let mut seen: Vec<LegendEntry> = Vec::new();
    for p in panels {
        for s in &p.series {
            if !seen.iter().any(|e| e.0 == s.name) {
                seen.push((s.name.clone(), s.color, s.dash, s.markers));
            }
        }
    }
    seen
}

/// Draws legend entries in rows of `per_row`, the first row centred on `y`.
fn legend_svg(
    s: &mut String,
    entries: &[LegendEntry],
    x0: f64,
    y0: f64,
    per_row: usize,
    entry_w: f64,
) {
    for (k, (name, color, dash, markers)) in entries.iter().enumerate() {
        let x = x0 + (k % per_row) as f64 * entry_w;
        let y = y0 + (k / per_row) as f64 * LEGEND_ROW_H;
        let _ = write!(
            s,
            "<g data-legend=\"{n}\"><line x1=\"{x:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" {}/>",
            x + 24.0,
            stroke_attrs(*color, *dash, 2.0),
            n = escape(name)
        );
        if *markers {
            let _ = write!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"{}\"/>",
                x + 12.0,
                PALETTE[color % PALETTE.len()]
            );
        }
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\">{}</text></g>",
            x + 29.0,
            y + 4.0,
            escape(name)
        );
    }
}

fn stroke_attrs(color: usize, dash: Dash, width: f64) -> String {
    let mut a = format!(
        "fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\" stroke-linejoin=\"round\"",
        PALETTE[color % PALETTE.len()]
    );
    if let Some(d) = dash.dasharray() {
        let _ = write!(a, " stroke-dasharray=\"{d}\"");
    }
    a
}

/// Legend entries per row inside a panel.
fn panel_legend_per_row() -> usize {
    ((PANEL_W - MARGIN_L - MARGIN_R) / PANEL_ENTRY_W)
        .floor()
        .max(1.0) as usize
}

impl Figure {
    /// Renders the figure as a standalone SVG document (no XML declaration, so that it
    /// can also be inlined in HTML).
    pub fn to_svg(&self) -> String {
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        let width = columns as f64 * PANEL_W;
        let (legend, per_row) = if self.shared_legend {
            let per_row = ((width - 20.0) / LEGEND_ENTRY_W).floor().max(1.0) as usize;
            (legend_entries(&self.panels), per_row)
        } else {
            (Vec::new(), 1)
        };
        let legend_rows = legend.len().div_ceil(per_row);
        let panel_legend_rows = if self.shared_legend {
            0
        } else {
            self.panels
                .iter()
                .map(|p| legend_entries([p]).len().div_ceil(panel_legend_per_row()))
                .max()
                .unwrap_or(0)
        };
        let legend_h = panel_legend_rows as f64 * LEGEND_ROW_H;
        let panel_h = PANEL_H + legend_h;
        let top = TITLE_H + legend_rows as f64 * LEGEND_ROW_H + 6.0;
        let height = top + rows as f64 * panel_h;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" id=\"{id}\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" font-family=\"Helvetica, Arial, sans-serif\" font-size=\"11\">",
            id = escape(&self.id)
        );
        let _ = writeln!(s, "<title>{}</title>", escape(&self.title));
        let _ = writeln!(
            s,
            "<rect x=\"0\" y=\"0\" width=\"{width}\" height=\"{height}\" fill=\"#ffffff\"/>"
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"20\" text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\">{}</text>",
            width / 2.0,
            escape(&self.title)
        );
        legend_svg(
            &mut s,
            &legend,
            10.0,
            TITLE_H + 8.0,
            per_row,
            LEGEND_ENTRY_W,
        );
        for (i, panel) in self.panels.iter().enumerate() {
            let ox = (i % columns) as f64 * PANEL_W;
            let oy = top + (i / columns) as f64 * panel_h;
            self.panel_svg(&mut s, i, panel, ox, oy, legend_h);
        }
        s.push_str("</svg>\n");
        s
    }

    fn panel_svg(&self, s: &mut String, index: usize, p: &Panel, ox: f64, oy: f64, legend_h: f64) {
        let x0 = ox + MARGIN_L;
        let y0 = oy + MARGIN_T + legend_h;
        let w = PANEL_W - MARGIN_L - MARGIN_R;
        let h = PANEL_H - MARGIN_T - MARGIN_B;
        let drawable = |scale: Scale, v: f64| match scale {
            Scale::Linear => v.is_finite(),
            Scale::Log => v.is_finite() && v > 0.0,
        };
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for ser in &p.series {
            for &(x, y) in &ser.points {
                if drawable(p.x_scale, x) && drawable(p.y_scale, y) {
                    xs.push(x);
                    ys.push(y);
                }
            }
        }
        let has_data = !xs.is_empty();
        for (y, _) in &p.reference {
            if drawable(p.y_scale, *y) && has_data {
                ys.push(*y);
            }
        }
        let ax = if p.integer_x && p.x_scale == Scale::Linear {
            Axis::fit_integer(&xs)
        } else {
            Axis::fit(p.x_scale, &xs, None)
        };
        let ay = Axis::fit(p.y_scale, &ys, p.max_y_span);
        let px = |v: f64| ax.fraction(v).map(|f| x0 + f * w);
        let py = |v: f64| ay.fraction(v).map(|f| y0 + h - f * h);
        let clip = format!("{}-clip{index}", self.id);
        let _ = writeln!(s, "<g data-panel=\"{}\">", escape(&p.title));
        let _ = writeln!(
            s,
            "<defs><clipPath id=\"{clip}\"><rect x=\"{x0:.1}\" y=\"{y0:.1}\" width=\"{w:.1}\" height=\"{h:.1}\"/></clipPath></defs>"
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"12\" font-weight=\"bold\">{}</text>",
            x0 + w / 2.0,
            oy + 17.0,
            escape(&p.title)
        );
        if !self.shared_legend {
            legend_svg(
                s,
                &legend_entries([p]),
                x0,
                oy + MARGIN_T + 4.0,
                panel_legend_per_row(),
                PANEL_ENTRY_W,
            );
        }
        let _ = writeln!(
            s,
            "<rect x=\"{x0:.1}\" y=\"{y0:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"none\" stroke=\"#444444\" stroke-width=\"1\"/>"
        );
        for &t in &ax.minor {
            if let Some(x) = px(t).filter(|x| *x > x0 + 0.5 && *x < x0 + w - 0.5) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{x:.1}\" y1=\"{y0:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#eeeeee\" stroke-width=\"1\"/>",
                    y0 + h
                );
            }
        }
        for &t in &ay.minor {
            if let Some(y) = py(t).filter(|y| *y > y0 + 0.5 && *y < y0 + h - 0.5) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{x0:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#eeeeee\" stroke-width=\"1\"/>",
                    x0 + w
                );
            }
        }
        for &t in &ax.ticks {
            if let Some(x) = px(t) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{x:.1}\" y1=\"{y0:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#d0d0d0\" stroke-width=\"1\"/><text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
                    y0 + h,
                    y0 + h + 14.0,
                    escape(&ax.label(t))
                );
            }
        }
        for &t in &ay.ticks {
            if let Some(y) = py(t) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{x0:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#d0d0d0\" stroke-width=\"1\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                    x0 + w,
                    x0 - 5.0,
                    y + 4.0,
                    escape(&ay.label(t))
                );
            }
        }
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            x0 + w / 2.0,
            oy + legend_h + PANEL_H - 10.0,
            escape(&p.x_label)
        );
        let (lx, ly) = (ox + 14.0, y0 + h / 2.0);
        let _ = writeln!(
            s,
            "<text x=\"{lx:.1}\" y=\"{ly:.1}\" text-anchor=\"middle\" transform=\"rotate(-90 {lx:.1} {ly:.1})\">{}</text>",
            escape(&p.y_label)
        );
        if !has_data {
            let _ = writeln!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#888888\">no data</text>",
                x0 + w / 2.0,
                y0 + h / 2.0
            );
        }
        for (k, (y, label)) in p.reference.iter().enumerate() {
            if let Some(yy) = py(*y).filter(|_| has_data) {
                let (lx, anchor) = if k % 2 == 0 {
                    (x0 + w - 4.0, "end")
                } else {
                    (x0 + 4.0, "start")
                };
                let _ = writeln!(
                    s,
                    "<g data-reference=\"{l}\"><line x1=\"{x0:.1}\" y1=\"{yy:.1}\" x2=\"{:.1}\" y2=\"{yy:.1}\" stroke=\"#888888\" stroke-width=\"1\" stroke-dasharray=\"3 3\"/><text x=\"{lx:.1}\" y=\"{:.1}\" text-anchor=\"{anchor}\" fill=\"#666666\">{l}</text></g>",
                    x0 + w,
                    yy - 3.0,
                    l = escape(label)
                );
            }
        }
        for ser in &p.series {
            let _ = write!(
                s,
                "<g data-series=\"{}\" clip-path=\"url(#{clip})\">",
                escape(&ser.name)
            );
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for &(x, y) in &ser.points {
                match (px(x), py(y)) {
                    (Some(a), Some(b)) => runs.last_mut().map_or((), |r| r.push((a, b))),
                    _ => {
                        if runs.last().is_some_and(|r| !r.is_empty()) {
                            runs.push(Vec::new());
                        }
                    }
                }
            }
            let attrs = stroke_attrs(ser.color, ser.dash, 1.6);
            for run in runs.iter().filter(|r| !r.is_empty()) {
                let thin = decimate(run, w);
                let mut pts = String::with_capacity(thin.len() * 14);
                for (k, (a, b)) in thin.iter().enumerate() {
                    if k > 0 {
                        pts.push(' ');
                    }
                    let _ = write!(pts, "{a:.1},{b:.1}");
                }
                let _ = write!(s, "<polyline {attrs} points=\"{pts}\"/>");
                if ser.markers {
                    for (a, b) in run {
                        let _ = write!(
                            s,
                            "<circle cx=\"{a:.1}\" cy=\"{b:.1}\" r=\"2.5\" fill=\"{}\"/>",
                            PALETTE[ser.color % PALETTE.len()]
                        );
                    }
                }
            }
            s.push_str("</g>\n");
        }
        s.push_str("</g>\n");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(name: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.to_string(),
            points,
            color: 0,
            dash: Dash::Solid,
            markers: false,
        }
    }

    #[test]
    fn nice_steps_cover_the_raw_step() {
        for (raw, want) in [
            (0.3, 0.5),
            (1.0, 1.0),
            (1.2, 2.0),
            (2.2, 2.5),
            (7.0, 10.0),
            (0.0042, 0.005),
        ] {
            assert!((nice_step(raw) - want).abs() < 1e-12 * want, "{raw}");
        }
    }

    #[test]
    fn linear_axis_ticks_bracket_the_data() {
        let q = Axis::fit(Scale::Linear, &[0.0, 1.2], None);
        let labels: Vec<String> = q.ticks.iter().map(|&t| q.label(t)).collect();
        assert_eq!(labels, ["0.00", "0.25", "0.50", "0.75", "1.00", "1.25"]);
        let a = Axis::fit(Scale::Linear, &[-13.2, 41.7], None);
        assert!(a.lo <= -13.2 && a.hi >= 41.7);
        assert_eq!(a.ticks.first().copied(), Some(a.lo));
        assert!((a.ticks.last().unwrap() - a.hi).abs() < 1e-9);
        assert!(a.ticks.len() >= 4 && a.ticks.len() <= 12);
        let labels: Vec<String> = a.ticks.iter().map(|&t| a.label(t)).collect();
        assert!(labels.contains(&"0".to_string()), "{labels:?}");
        let span = Axis::fit(Scale::Linear, &[-400.0, -20.0], Some(100.0));
        assert!(span.lo >= -130.0 && span.hi >= -20.0, "{span:?}");
    }

    #[test]
    fn log_axis_labels_decades() {
        let a = Axis::fit(Scale::Log, &[0.1, 1000.0], None);
        assert_eq!((a.lo, a.hi), (-1.0, 3.0));
        let labels: Vec<String> = a.ticks.iter().map(|&t| a.label(t)).collect();
        assert_eq!(labels, ["0.1", "1", "10", "100", "1000"]);
        assert_eq!(a.minor.len(), 4 * 8);
        let wide = Axis::fit(Scale::Log, &[1e-9, 1e5], None);
        assert!(wide.ticks.len() <= 8 && wide.minor.is_empty());
        assert_eq!(wide.label(1e-9), "1e-9");
        let flat = Axis::fit(Scale::Log, &[2.0, 2.0], None);
        assert!(flat.hi > flat.lo);
    }

    #[test]
    fn decimation_keeps_extremes_of_each_column() {
        let run: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                let x = i as f64 / 100.0;
                (x, if i == 5_555 { 99.0 } else { (x * 7.0).sin() })
            })
            .collect();
        let thin = decimate(&run, 100.0);
        assert!(thin.len() <= 4 * 100);
        assert!(thin.contains(&(55.55, 99.0)));
        assert_eq!(thin.first(), run.first());
        assert_eq!(thin.last(), run.last());
    }

    #[test]
    fn svg_is_deterministic_escaped_and_breaks_at_gaps() {
        let mut p = Panel::new("a < b & c", "ω [rad/s]", "μ", Scale::Log, Scale::Linear);
        p.series.push(series(
            "upper \"bound\"",
            vec![
                (0.0, 1.0),
                (1.0, 0.5),
                (10.0, f64::NAN),
                (100.0, 0.7),
                (1000.0, 0.8),
            ],
        ));
        p.reference.push((1.0, "target".into()));
        let f = Figure {
            id: "fig-t".into(),
            title: "T".into(),
            columns: 2,
            shared_legend: false,
            panels: vec![p],
        };
        let svg = f.to_svg();
        assert_eq!(svg, f.to_svg());
        assert!(svg.contains("a &lt; b &amp; c"));
        assert!(svg.contains("data-series=\"upper &quot;bound&quot;\""));
        assert_eq!(svg.matches("<polyline").count(), 2, "{svg}");
        assert!(svg.contains("data-reference=\"target\""));
        assert!(svg.contains("clip-path=\"url(#fig-t-clip0)\""));
    }

    #[test]
    fn empty_panel_says_no_data() {
        let f = Figure {
            id: "e".into(),
            title: "E".into(),
            columns: 1,
            shared_legend: true,
            panels: vec![Panel::new("p", "x", "y", Scale::Log, Scale::Log)],
        };
        let svg = f.to_svg();
        assert!(svg.contains("no data"));
        assert!(!svg.contains("<polyline"));
    }
}
