//! Bar charts with error bars: one bar per group at its mean, a whisker of ± one standard
//! deviation, and every underlying value (e.g. one per seed) drawn as a dot — the experiment
//! tables' figure.

use crate::{register_font, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One bar: its label and the values it summarises.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// Label under the bar.
    pub label: String,
    /// The values (mean = bar height, sample sd = whisker).
    pub values: Vec<f64>,
    /// Fill colour, RGB.
    pub color: (u8, u8, u8),
}

/// Mean and sample standard deviation (0 for fewer than two values).
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = gazenav_data::MeanSd::of(v);
    (m.mean, m.sd)
}

/// Draws `bars` (left to right) under `title` with y-axis label `y_label`, as PNG and SVG.
/// Bars without values are left out; labels are written horizontally, 110 px per bar, so keep
/// them to about 16 characters.
pub fn bar_figure(
    title: &str,
    y_label: &str,
    bars: &[Bar],
    png: &Path,
    svg: &Path,
) -> Result<(), String> {
    register_font();
    let bars: Vec<&Bar> = bars.iter().filter(|b| !b.values.is_empty()).collect();
    let size = ((110 * bars.len() as u32).max(360) + 80, 420);
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        draw(root, title, y_label, &bars).map_err(|e| format!("{}: {e}", png.display()))?;
    }
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        draw(root, title, y_label, &bars).map_err(|e| format!("{}: {e}", svg.display()))?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    bars: &[&Bar],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let stats: Vec<(f64, f64)> = bars.iter().map(|b| mean_sd(&b.values)).collect();
    let hi = bars
        .iter()
        .zip(&stats)
        .flat_map(|(b, (m, s))| b.values.iter().copied().chain([m + s]))
        .fold(0f64, f64::max);
    let hi = if hi > 0.0 { hi * 1.1 } else { 1.0 };
    let n = bars.len().max(1);
    let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 17))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0f64..hi)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_label_style((FONT, 10))
        .y_desc(y_label)
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()?;
    for (k, (b, (m, s))) in bars.iter().zip(&stats).enumerate() {
        let x = k as f64;
        let (r, g, bl) = b.color;
        let fill = RGBColor(r, g, bl);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x - 0.35, 0.0), (x + 0.35, *m)],
            fill.mix(0.6).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x, (m - s).max(0.0)), (x, m + s)],
            BLACK.stroke_width(2),
        )))?;
        for y in [(m - s).max(0.0), m + s] {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x - 0.12, y), (x + 0.12, y)],
                BLACK.stroke_width(2),
            )))?;
        }
        let nv = b.values.len().max(2) as f64;
        chart.draw_series(b.values.iter().enumerate().map(|(i, y)| {
            let dx = 0.5 * (i as f64 / (nv - 1.0) - 0.5);
            Circle::new((x + dx, *y), 3, BLACK.mix(0.8).filled())
        }))?;
    }
    root.present()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_write_png_and_svg_with_labels() {
        let d = tempfile::tempdir().unwrap();
        let bars = vec![
            Bar {
                label: "vint".into(),
                values: vec![0.2, 0.21, 0.19],
                color: (90, 90, 90),
            },
            Bar {
                label: "gaze2nav".into(),
                values: vec![0.23, 0.25, 0.22],
                color: (200, 40, 40),
            },
            Bar {
                label: "empty".into(),
                values: vec![],
                color: (0, 0, 0),
            },
        ];
        let (png, svg) = (d.path().join("b.png"), d.path().join("b.svg"));
        bar_figure("ADE", "m", &bars, &png, &svg).unwrap();
        let s = std::fs::read_to_string(&svg).unwrap();
        assert!(s.contains("gaze2nav") && !s.contains("empty"));
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
        let (m, sd) = mean_sd(&[1.0, 2.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12 && (sd - 1.0).abs() < 1e-12);
    }
}
