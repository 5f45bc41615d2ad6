//! PNG plots in the style of the paper's figures: agent paths with formation snapshots
//! (Fig. "Formation maneuver trajectories in 2-D space") and tracking errors (Fig. "Tracking
//! errors").
//!
//! Text needs a font. plotters is built with `ab_glyph` (pure Rust, no fontconfig); a TrueType
//! font is loaded at run time from `$FORMATION_FONT` or a list of common paths (DejaVuSans.ttf,
//! ...). When none is found (or `FORMATION_NO_FONTS=1`), the plots are drawn without any text
//! rather than failing.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Context, Result};
use formation_core::config::AgentId;
use nalgebra::Vector3;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// Common locations of a sans-serif TrueType font.
pub const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
    "/usr/share/fonts/noto/NotoSans-Regular.ttf",
    "/usr/share/fonts/truetype/noto/NotoSans-Regular.ttf",
    "/usr/local/share/fonts/DejaVuSans.ttf",
    "/Library/Fonts/Arial.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Register a font once; true when text can be drawn.
pub fn fonts_available() -> bool {
    static FONTS: OnceLock<bool> = OnceLock::new();
    *FONTS.get_or_init(|| {
        if std::env::var("FORMATION_NO_FONTS").map(|v| !v.is_empty() && v != "0").unwrap_or(false) {
            return false;
        }
        let env = std::env::var("FORMATION_FONT").ok();
        for path in env.iter().map(String::as_str).chain(FONT_CANDIDATES.iter().copied()) {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// What the plots know about the formation (optional: `formation plot` may run without it).
#[derive(Debug, Clone, Default)]
pub struct PlotInfo {
    pub leaders: Vec<AgentId>,
    /// (sensed i, sensing k)
    pub edges: Vec<(AgentId, AgentId)>,
    pub title: String,
    /// Static obstacles (convex polygons, the scenario's `obstacles:`), drawn filled.
    pub obstacles: Vec<Vec<[f64; 2]>>,
}

fn agent_color(a: usize) -> RGBColor {
    const P: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    P[a % P.len()]
}

fn bad<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing failed: {e:?}")
}

/// Snapshot times: every `every` seconds from the start, plus the last sample.
fn snapshot_indices(t: &[f64], every: f64) -> Vec<usize> {
    let mut out = Vec::new();
    if t.is_empty() {
        return out;
    }
    let mut next = t[0];
    for (i, &ti) in t.iter().enumerate() {
        if ti + 1e-9 >= next {
            out.push(i);
            next += every;
            while next <= ti + 1e-9 {
                next += every;
            }
        }
    }
    if *out.last().unwrap() != t.len() - 1 {
        out.push(t.len() - 1);
    }
    out
}

/// A chart in data coordinates (x, y) on a bitmap.
type Chart<'a, 'b, Y> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, Y>>;

/// The x and y extent (x0, x1, y0, y1) of the finite poses and targets; [−1, 1]² if none.
fn data_range(g: &[Vec<Vector3<f64>>], g_star: &[Vec<Vector3<f64>>]) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for row in g.iter().chain(g_star.iter()) {
        for v in row {
            if v.x.is_finite() && v.y.is_finite() {
                x0 = x0.min(v.x);
                x1 = x1.max(v.x);
                y0 = y0.min(v.y);
                y1 = y1.max(v.y);
            }
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    (x0, x1, y0, y1)
}

/// The padded plotted spans (dx, dy) of `range` with equal aspect: the shorter side padded to the
/// plotting area's ratio pw / ph.
fn equal_aspect((x0, x1, y0, y1): (f64, f64, f64, f64), pw: f64, ph: f64) -> (f64, f64) {
    let (mut dx, mut dy) = ((x1 - x0).max(1e-6), (y1 - y0).max(1e-6));
    let pad = 0.06;
    dx *= 1.0 + 2.0 * pad;
    dy *= 1.0 + 2.0 * pad;
    if dx / dy > pw / ph {
        dy = dx * ph / pw;
    } else {
        dx = dy * pw / ph;
    }
    (dx, dy)
}

/// Obstacles filled, clamped to the data range plus 1 m (so a long wall does not shrink the plot).
fn draw_obstacles(
    chart: &mut Chart<'_, '_, RangedCoordf64>,
    obstacles: &[Vec<[f64; 2]>],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Result<()> {
    for poly in obstacles {
        let pts: Vec<(f64, f64)> =
            poly.iter().map(|v| (v[0].clamp(x0 - 1.0, x1 + 1.0), v[1].clamp(y0 - 1.0, y1 + 1.0))).collect();
        chart.draw_series(std::iter::once(Polygon::new(pts.clone(), RGBColor(120, 120, 120).filled()))).map_err(bad)?;
        let mut closed = pts;
        if let Some(&f) = closed.first() {
            closed.push(f);
        }
        chart.draw_series(std::iter::once(PathElement::new(closed, BLACK.stroke_width(1)))).map_err(bad)?;
    }
    Ok(())
}

/// Target paths (grey), then agent paths (labelled when there is text).
fn draw_paths(
    chart: &mut Chart<'_, '_, RangedCoordf64>,
    ids: &[AgentId],
    g: &[Vec<Vector3<f64>>],
    g_star: &[Vec<Vector3<f64>>],
    info: &PlotInfo,
    text: bool,
) -> Result<()> {
    for a in 0..ids.len() {
        chart
            .draw_series(LineSeries::new(
                g_star.iter().map(|r| (r[a].x, r[a].y)),
                RGBColor(200, 200, 200).stroke_width(1),
            ))
            .map_err(bad)?;
    }
    for (a, &id) in ids.iter().enumerate() {
        let s = chart
            .draw_series(LineSeries::new(g.iter().map(|r| (r[a].x, r[a].y)), agent_color(a).stroke_width(2)))
            .map_err(bad)?;
        if text {
            let c = agent_color(a);
            let role = if info.leaders.contains(&id) { " (leader)" } else { "" };
            s.label(format!("agent {id}{role}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
    }
    Ok(())
}

/// Seconds between snapshots for a run of `span` seconds.
fn snapshot_every(span: f64) -> f64 {
    if span > 30.0 {
        5.0
    } else if span > 10.0 {
        2.5
    } else {
        (span / 4.0).max(1e-9)
    }
}

/// One agent in a snapshot at pose `p`: heading arrow (shaft and two barbs, `arrow` long), then
/// a red square for a leader or a circle of its colour for a follower.
fn draw_agent(
    chart: &mut Chart<'_, '_, RangedCoordf64>,
    p: Vector3<f64>,
    leader: bool,
    color: RGBColor,
    arrow: f64,
) -> Result<()> {
    let tip = (p.x + arrow * p.z.cos(), p.y + arrow * p.z.sin());
    let barb = |da: f64| (tip.0 - 0.35 * arrow * (p.z + da).cos(), tip.1 - 0.35 * arrow * (p.z + da).sin());
    chart
        .draw_series([
            PathElement::new(vec![(p.x, p.y), tip], BLACK.stroke_width(2)),
            PathElement::new(vec![barb(0.5), tip, barb(-0.5)], BLACK.stroke_width(2)),
        ])
        .map_err(bad)?;
    if leader {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(p.x - 0.3 * arrow, p.y - 0.3 * arrow), (p.x + 0.3 * arrow, p.y + 0.3 * arrow)],
                RED.filled(),
            )))
            .map_err(bad)?;
    } else {
        chart.draw_series(std::iter::once(Circle::new((p.x, p.y), 5, color.filled()))).map_err(bad)?;
    }
    Ok(())
}

/// The formation at sample `row` (time `t`): links along the sensing edges, each agent, and the
/// time above the topmost agent when there is text.
fn draw_snapshot(
    chart: &mut Chart<'_, '_, RangedCoordf64>,
    ids: &[AgentId],
    row: &[Vector3<f64>],
    t: f64,
    info: &PlotInfo,
    text: bool,
    arrow: f64,
) -> Result<()> {
    let index_of = |id: AgentId| ids.iter().position(|&k| k == id);
    for &(si, sk) in &info.edges {
        if let (Some(a), Some(b)) = (index_of(si), index_of(sk)) {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(row[a].x, row[a].y), (row[b].x, row[b].y)],
                    RGBColor(90, 90, 90).stroke_width(1),
                )))
                .map_err(bad)?;
        }
    }
    for (a, &id) in ids.iter().enumerate() {
        let p = row[a];
        if p.x.is_finite() && p.y.is_finite() && p.z.is_finite() {
            draw_agent(chart, p, info.leaders.contains(&id), agent_color(a), arrow)?;
        }
    }
    if text {
        let p = row.iter().fold((f64::NEG_INFINITY, 0.0), |acc, v| if v.y > acc.0 { (v.y, v.x) } else { acc });
        chart
            .draw_series(std::iter::once(Text::new(
                format!("t={t:.0}s"),
                (p.1, p.0 + 1.5 * arrow),
                ("sans-serif", 14).into_font().color(&RGBColor(60, 60, 60)),
            )))
            .map_err(bad)?;
    }
    Ok(())
}

/// The series legend at `position`.
fn draw_legend<'a, 'b: 'a, Y: Ranged>(chart: &mut Chart<'a, 'b, Y>, position: SeriesLabelPosition) -> Result<()> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(bad)
}

/// paths.png: agent paths, formation snapshots (links along the sensing edges), heading arrows,
/// leaders drawn as squares, followers as circles; targets' paths as thin grey lines.
pub fn plot_paths(
    path: &Path,
    ids: &[AgentId],
    t: &[f64],
    g: &[Vec<Vector3<f64>>],
    g_star: &[Vec<Vector3<f64>>],
    info: &PlotInfo,
) -> Result<()> {
    let text = fonts_available();
    let (w, h) = (1400u32, 1000u32);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(bad)?;
    // data range over poses and targets, equal aspect
    let range = data_range(g, g_star);
    let (x0, x1, y0, y1) = range;
    let margin = 40u32;
    let (label_x, label_y) = if text { (50u32, 60u32) } else { (0, 0) };
    let cap = if text { 40u32 } else { 0 };
    let pw = (w - 2 * margin - label_y) as f64;
    let ph = (h - 2 * margin - label_x - cap) as f64;
    let (dx, dy) = equal_aspect(range, pw, ph);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (xr, yr) = ((cx - dx / 2.0)..(cx + dx / 2.0), (cy - dy / 2.0)..(cy + dy / 2.0));
    let mut builder = ChartBuilder::on(&root);
    builder.margin(margin).x_label_area_size(label_x).y_label_area_size(label_y);
    if text {
        let title =
            if info.title.is_empty() { "Formation maneuver trajectories".to_string() } else { info.title.clone() };
        builder.caption(title, ("sans-serif", 26));
    }
    let mut chart = builder.build_cartesian_2d(xr, yr).map_err(bad)?;
    {
        let mut mesh = chart.configure_mesh();
        mesh.light_line_style(RGBColor(235, 235, 235));
        if text {
            mesh.x_desc("x (m)").y_desc("y (m)");
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(bad)?;
    }
    draw_obstacles(&mut chart, &info.obstacles, range)?;
    draw_paths(&mut chart, ids, g, g_star, info, text)?;
    let span = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    let arrow = 0.025 * dx.max(dy);
    for &i in &snapshot_indices(t, snapshot_every(span)) {
        draw_snapshot(&mut chart, ids, &g[i], t[i], info, text, arrow)?;
    }
    if text {
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    }
    root.present().map_err(bad).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// ‖g_k − g*_k‖ per sample and agent, floored at `floor` (NaN where not finite).
fn tracking_errors(g: &[Vec<Vector3<f64>>], g_star: &[Vec<Vector3<f64>>], floor: f64) -> Vec<Vec<f64>> {
    g.iter()
        .zip(g_star)
        .map(|(r, s)| {
            r.iter()
                .zip(s)
                .map(|(a, b)| (a - b).norm())
                .map(|e| if e.is_finite() { e.max(floor) } else { f64::NAN })
                .collect()
        })
        .collect()
}

/// The log axis range: decades around the finite errors ([1e-3, 1] if none).
fn log_range(err: &[Vec<f64>]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in err.iter().flatten().filter(|v| v.is_finite()) {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    if !lo.is_finite() {
        (lo, hi) = (1e-3, 1.0);
    }
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf((hi.log10() + 1e-9).ceil()).max(lo * 10.0);
    (lo, hi)
}

/// errors.png: ‖g_k − g*_k‖ per agent against time, logarithmic scale.
pub fn plot_errors(
    path: &Path,
    ids: &[AgentId],
    t: &[f64],
    g: &[Vec<Vector3<f64>>],
    g_star: &[Vec<Vector3<f64>>],
    info: &PlotInfo,
) -> Result<()> {
    let text = fonts_available();
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(bad)?;
    let err = tracking_errors(g, g_star, 1e-16);
    let (lo, hi) = log_range(&err);
    let (t0, t1) = (t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0));
    let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
    let mut builder = ChartBuilder::on(&root);
    builder.margin(30).x_label_area_size(if text { 50 } else { 0 }).y_label_area_size(if text { 80 } else { 0 });
    if text {
        let title = if info.title.is_empty() {
            "Tracking errors".to_string()
        } else {
            format!("Tracking errors — {}", info.title)
        };
        builder.caption(title, ("sans-serif", 24));
    }
    let mut chart = builder.build_cartesian_2d(t0..t1, (lo..hi).log_scale()).map_err(bad)?;
    {
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("t (s)").y_desc("‖g_k − g*_k‖").y_label_formatter(&|v| format!("{v:.0e}"));
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(bad)?;
    }
    for (a, &id) in ids.iter().enumerate() {
        let c = agent_color(a);
        let s = chart
            .draw_series(LineSeries::new(
                t.iter().zip(&err).filter(|(_, e)| e[a].is_finite()).map(|(&ti, e)| (ti, e[a])),
                c.stroke_width(if info.leaders.contains(&id) { 3 } else { 2 }),
            ))
            .map_err(bad)?;
        if text {
            let role = if info.leaders.contains(&id) { " (leader)" } else { "" };
            s.label(format!("agent {id}{role}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
    }
    if text {
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present().map_err(bad).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Base heading ψ_k beside payload yaw φ_k over time, one panel per agent (runs of platforms
/// with a base heading; `platform[i][a]` = (ψ, payload yaw) of agent `ids[a]` at `t[i]`, as
/// integrated). ψ is drawn on the branch nearest φ (φ + wrap(ψ − φ)), so the gap between the
/// two curves is the payload's joint angle in (−π, π].
pub fn plot_headings(
    path: &Path,
    ids: &[AgentId],
    t: &[f64],
    platform: &[Vec<[f64; 2]>],
    info: &PlotInfo,
) -> Result<()> {
    let text = fonts_available();
    let n = ids.len().max(1);
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let root = BitMapBackend::new(path, (320 * cols as u32 + 40, 240 * rows as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(bad)?;
    let root = if text {
        let title = if info.title.is_empty() {
            "Base heading ψ (colour) and payload yaw φ (black)".to_string()
        } else {
            format!("Base heading ψ (colour) and payload yaw φ (black) — {}", info.title)
        };
        root.titled(&title, ("sans-serif", 22)).map_err(bad)?
    } else {
        root
    };
    let (t0, t1) = (t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0));
    let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
    let platform: Vec<Vec<[f64; 2]>> = platform
        .iter()
        .map(|r| r.iter().map(|&[psi, phi]| [phi + formation_core::geometry::wrap_angle(psi - phi), phi]).collect())
        .collect();
    let platform = &platform;
    for (a, (&id, area)) in ids.iter().zip(root.split_evenly((rows, cols))).enumerate() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in platform.iter().flat_map(|r| r.get(a)).flatten().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        if !lo.is_finite() {
            (lo, hi) = (-std::f64::consts::PI, std::f64::consts::PI);
        }
        let pad = 0.05 * (hi - lo).max(0.2);
        let mut builder = ChartBuilder::on(&area);
        builder.margin(8).x_label_area_size(if text { 28 } else { 0 }).y_label_area_size(if text { 44 } else { 0 });
        if text {
            let role = if info.leaders.contains(&id) { " (leader)" } else { "" };
            builder.caption(format!("agent {id}{role}"), ("sans-serif", 16));
        }
        let mut chart = builder.build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad)).map_err(bad)?;
        {
            let mut mesh = chart.configure_mesh();
            if text {
                mesh.x_labels(5).y_labels(5).y_label_formatter(&|v| format!("{v:.1}"));
            } else {
                mesh.x_labels(0).y_labels(0);
            }
            mesh.draw().map_err(bad)?;
        }
        let c = agent_color(a);
        for (col, style) in [(0usize, c.stroke_width(2)), (1, BLACK.stroke_width(1))] {
            chart
                .draw_series(LineSeries::new(
                    t.iter()
                        .zip(platform)
                        .filter_map(|(&ti, r)| r.get(a).map(|v| (ti, v[col])))
                        .filter(|(_, v)| v.is_finite()),
                    style,
                ))
                .map_err(bad)?;
        }
    }
    root.present().map_err(bad).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Both plots into `dir` (paths.png, errors.png).
pub fn plot_all(
    dir: &Path,
    ids: &[AgentId],
    t: &[f64],
    g: &[Vec<Vector3<f64>>],
    g_star: &[Vec<Vector3<f64>>],
    info: &PlotInfo,
) -> Result<()> {
    plot_paths(&dir.join("paths.png"), ids, t, g, g_star, info)?;
    plot_errors(&dir.join("errors.png"), ids, t, g, g_star, info)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshots() {
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        let s = snapshot_indices(&t, 2.5);
        assert_eq!(s, vec![0, 25, 50, 75, 100]);
        let s = snapshot_indices(&t[..=96], 2.5);
        assert_eq!(s, vec![0, 25, 50, 75, 96]);
    }
}
