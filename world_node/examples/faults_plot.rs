//! Plot of `tools/faults_table.sh`'s table: max tracking error over 40–45 s per imperfection
//! setting (log scale), one bar per row of the CSV.
//!
//!   cargo run -p world_node --example faults_plot -- out/faults/table.csv out/faults/faults.png

use anyhow::{bail, Context, Result};
use plotters::prelude::*;

const FONTS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

fn fonts() -> bool {
    for p in std::env::var("FORMATION_FONT").ok().iter().map(String::as_str).chain(FONTS.iter().copied()) {
        if let Ok(b) = std::fs::read(p) {
            let b: &'static [u8] = Box::leak(b.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, b).is_ok() {
                return true;
            }
        }
    }
    false
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        bail!("usage: faults_plot TABLE.csv OUT.png");
    }
    let text = std::fs::read_to_string(&args[1]).with_context(|| format!("reading {}", args[1]))?;
    let mut rows: Vec<(String, f64)> = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        if v.len() < 5 {
            continue;
        }
        let f = |i: usize| v[i].parse::<f64>().unwrap_or(f64::NAN);
        let label = format!("{}cm/{}° {}% {}ms", f(0) * 100.0, f(1), f(2) * 100.0, f(3) * 1000.0);
        rows.push((label, f(4)));
    }
    if rows.is_empty() {
        bail!("{}: no rows", args[1]);
    }
    let finite: Vec<f64> = rows.iter().map(|r| r.1).filter(|e| e.is_finite() && *e > 0.0).collect();
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min).min(1e-3) / 2.0;
    let hi = finite.iter().copied().fold(0.0, f64::max).max(1e-2) * 2.0;
    let text_ok = fonts();
    let root = BitMapBackend::new(&args[2], (1100, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut b = ChartBuilder::on(&root);
    b.margin(20).x_label_area_size(if text_ok { 150 } else { 10 }).y_label_area_size(if text_ok { 70 } else { 10 });
    if text_ok {
        b.caption("paper example, 100 Hz: max ‖g − g*‖ over 40–45 s in an imperfect world", ("sans-serif", 20));
    }
    let n = rows.len();
    let mut chart = b.build_cartesian_2d((0..n).into_segmented(), (lo..hi).log_scale())?;
    if text_ok {
        let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc("max error over 40–45 s")
            .x_labels(n)
            .x_label_formatter(&|x| match x {
                SegmentValue::CenterOf(i) => labels.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .x_label_style(("sans-serif", 12).into_font().transform(FontTransform::Rotate90))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .draw()?;
    }
    chart.draw_series(rows.iter().enumerate().filter(|(_, r)| r.1.is_finite() && r.1 > 0.0).map(|(i, r)| {
        let mut bar =
            Rectangle::new([(SegmentValue::Exact(i), lo), (SegmentValue::Exact(i + 1), r.1)], BLUE.mix(0.6).filled());
        bar.set_margin(0, 0, 8, 8);
        bar
    }))?;
    // the 1e-2 line
    chart.draw_series(LineSeries::new(
        [(SegmentValue::Exact(0), 1e-2), (SegmentValue::Exact(n), 1e-2)],
        RED.stroke_width(2),
    ))?;
    root.present()?;
    println!("wrote {}", args[2]);
    Ok(())
}
