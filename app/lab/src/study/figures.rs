//! The study's figures, drawn with plotters from the recorded rows (never by hand):
//! success per row and domain with Wilson 95 % bars, 20-episode-block box plots (the seed's
//! Figure 2), the weight-precision curve and the λ_priv sweep, and the perception error of
//! successful against failed episodes.

use std::path::{Path, PathBuf};

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use serde_json::Value;

use super::format::err;

const WIDTH: u32 = 1100;
const HEIGHT: u32 = 580;
/// Room under per-row charts for the longest row id (`concat_s0_dagger`, `pfp_lambda_0.1`)
/// written upright at 14 px.
const ROW_LABELS_PX: u32 = 140;
const TRAIN: RGBColor = RGBColor(52, 101, 164);
const TARGET: RGBColor = RGBColor(204, 102, 0);

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// One point of a curve: x, (success, Wilson low, high), mean cube error.
type CurvePoint = (f64, (f64, f64, f64), Option<f64>);

/// A white canvas of the figures' size.
fn canvas(path: &Path) -> anyhow::Result<Area<'_>> {
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    Ok(root)
}

/// A chart with one group per row along x (`i..i + 1`), the row ids under the groups.
fn categorical<'a, 'b>(
    root: &'a Area<'b>,
    caption: &str,
    labels: &[String],
    top: f64,
    y_desc: &str,
) -> anyhow::Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(ROW_LABELS_PX)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..labels.len() as f64, 0f64..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .light_line_style(WHITE)
        .y_desc(y_desc)
        .draw()
        .map_err(err)?;
    row_labels(root, &chart, labels)?;
    Ok(chart)
}

/// The legend, then the file.
fn finish<'a, 'b: 'a>(
    root: &Area<'_>,
    chart: &mut Chart<'a, 'b>,
    at: SeriesLabelPosition,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

fn domains() -> [(&'static str, RGBColor); 2] {
    [("train", TRAIN), ("target", TARGET)]
}

/// Success rate and Wilson interval of one evaluation.
fn success(eval: &Value) -> Option<(f64, f64, f64)> {
    Some((
        eval["success_rate"].as_f64()?,
        eval["wilson95"][0].as_f64()?,
        eval["wilson95"][1].as_f64()?,
    ))
}

/// Success rates of consecutive 20-episode blocks.
fn blocks(eval: &Value) -> Vec<f32> {
    let results = eval["results"].as_array().cloned().unwrap_or_default();
    results
        .chunks(20)
        .filter(|c| c.len() == 20)
        .map(|c| c.iter().filter(|r| r["success"] == true).count() as f32 / 20.0)
        .collect()
}

fn label(row: &Value) -> String {
    row["id"].as_str().unwrap_or("?").to_string()
}

/// Writes every figure the recorded rows allow into `dir`; returns the files written.
pub fn write(dir: &Path, results: &[Value]) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let rows: Vec<&Value> = results
        .iter()
        .filter(|r| success(&r["evals"]["train"]).is_some())
        .collect();
    if rows.is_empty() {
        return Ok(written);
    }
    let path = dir.join("success.png");
    success_bars(&path, &rows)?;
    written.push(path);
    let path = dir.join("blocks.png");
    block_boxes(&path, &rows)?;
    written.push(path);
    let quant: Vec<&Value> = rows.iter().copied().filter(|r| r["table"] == 3).collect();
    if quant.len() >= 2 {
        let path = dir.join("quantization.png");
        curve(&path, &quant, "bits", "weight bits (packed size)", |r| {
            let bits = r["bits"].as_f64().unwrap_or(0.0);
            let mb = r["packed_bytes"].as_f64().unwrap_or(0.0) / 1e6;
            (bits, format!("{bits:.0} ({mb:.1} MB)"))
        })?;
        written.push(path);
    }
    let lambda: Vec<&Value> = rows
        .iter()
        .copied()
        .filter(|r| r["table"] == 2 || r["id"] == "pfp_s0")
        .collect();
    if lambda.len() >= 2 {
        let path = dir.join("lambda.png");
        curve(&path, &lambda, "λ_priv", "λ_priv", |r| {
            let l = r["recipe"]["lambda_priv"].as_f64().unwrap_or(0.0);
            (l, super::format::weight_text(l))
        })?;
        written.push(path);
    }
    let perceiving: Vec<&Value> = rows
        .iter()
        .copied()
        .filter(|r| r["evals"]["train"]["perception"].is_object())
        .collect();
    if !perceiving.is_empty() {
        let path = dir.join("perception.png");
        perception_bars(&path, &perceiving)?;
        written.push(path);
    }
    Ok(written)
}

/// Writes each row's id under its group of bars (group `i` spans `i..i + 1` on the x axis),
/// turned a quarter so that long ids fit.
fn row_labels<X, Y>(
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    chart: &ChartContext<'_, BitMapBackend<'_>, Cartesian2d<X, Y>>,
    labels: &[String],
) -> anyhow::Result<()>
where
    X: Ranged,
    Y: Ranged,
    X::ValueType: From<f32>,
    Y::ValueType: From<f32>,
{
    let style = ("sans-serif", 14)
        .into_font()
        .transform(FontTransform::Rotate90)
        .color(&BLACK);
    for (i, text) in labels.iter().enumerate() {
        let (px, py) =
            chart.backend_coord(&(X::ValueType::from(i as f32 + 0.5), Y::ValueType::from(0.0)));
        root.draw(&Text::new(text.clone(), (px + 6, py + 8), style.clone()))
            .map_err(err)?;
    }
    Ok(())
}

fn success_bars(path: &Path, rows: &[&Value]) -> anyhow::Result<()> {
    let root = canvas(path)?;
    let labels: Vec<String> = rows.iter().map(|r| label(r)).collect();
    let caption = "Success per policy and domain (Wilson 95 %)";
    let mut chart = categorical(&root, caption, &labels, 1.0, "success rate")?;
    for (d, (domain, color)) in domains().into_iter().enumerate() {
        let offset = 0.1 + 0.4 * d as f64;
        let bars: Vec<(usize, (f64, f64, f64))> = rows
            .iter()
            .enumerate()
            .filter_map(|(i, r)| success(&r["evals"][domain]).map(|s| (i, s)))
            .collect();
        chart
            .draw_series(bars.iter().map(|(i, (rate, _, _))| {
                let x = *i as f64 + offset;
                Rectangle::new([(x, 0.0), (x + 0.38, *rate)], color.filled())
            }))
            .map_err(err)?
            .label(domain)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
        chart
            .draw_series(bars.iter().map(|(i, (rate, lo, hi))| {
                let x = *i as f64 + offset + 0.19;
                ErrorBar::new_vertical(x, *lo, *rate, *hi, BLACK.stroke_width(1), 6)
            }))
            .map_err(err)?;
    }
    finish(&root, &mut chart, SeriesLabelPosition::UpperRight)
}

fn block_boxes(path: &Path, rows: &[&Value]) -> anyhow::Result<()> {
    let root = canvas(path)?;
    let labels: Vec<String> = rows.iter().map(|r| label(r)).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Success over 20-episode blocks (box: quartiles, whiskers: range)",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(ROW_LABELS_PX)
        .y_label_area_size(50)
        .build_cartesian_2d(0f32..labels.len() as f32, 0f32..1f32)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .light_line_style(WHITE)
        .y_desc("block success rate")
        .draw()
        .map_err(err)?;
    row_labels(&root, &chart, &labels)?;
    for (d, (domain, color)) in domains().into_iter().enumerate() {
        let offset = 0.3 + 0.4 * d as f32;
        let boxes: Vec<_> = rows
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                let b = blocks(&r["evals"][domain]);
                (!b.is_empty()).then(|| {
                    Boxplot::new_vertical(i as f32 + offset, &Quartiles::new(&b))
                        .width(14)
                        .style(color)
                })
            })
            .collect();
        chart.draw_series(boxes).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Success per domain (the curve, with Wilson bars) and mean cube error (in the legend)
/// against the rows' `x_of` value.
fn curve(
    path: &Path,
    rows: &[&Value],
    title: &str,
    x_desc: &str,
    x_of: impl Fn(&Value) -> (f64, String),
) -> anyhow::Result<()> {
    let mut points: Vec<(f64, String, &Value)> = rows
        .iter()
        .map(|r| {
            let (x, l) = x_of(r);
            (x, l, *r)
        })
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let root = canvas(path)?;
    let n = points.len();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Success and cube error against {title} (Wilson 95 %)"),
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(50)
        .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0f64..1f64)
        .map_err(err)?;
    let labels: Vec<String> = points.iter().map(|p| p.1.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .light_line_style(WHITE)
        .x_desc(x_desc)
        .y_desc("success rate")
        .draw()
        .map_err(err)?;
    for (domain, color) in domains() {
        let series: Vec<CurvePoint> = points
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                let e = &p.2["evals"][domain];
                success(e).map(|s| {
                    (
                        i as f64,
                        s,
                        e["perception"]["cube_error_mm"]["all"].as_f64(),
                    )
                })
            })
            .collect();
        let errors: Vec<String> = series
            .iter()
            .map(|s| s.2.map_or("–".into(), |e| format!("{e:.0}")))
            .collect();
        chart
            .draw_series(LineSeries::new(
                series.iter().map(|s| (s.0, s.1.0)),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("{domain} (cube error mm: {})", errors.join(", ")))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        chart
            .draw_series(series.iter().map(|s| {
                ErrorBar::new_vertical(s.0, s.1.1, s.1.0, s.1.2, color.stroke_width(1), 8)
            }))
            .map_err(err)?;
    }
    finish(&root, &mut chart, SeriesLabelPosition::LowerRight)
}

fn perception_bars(path: &Path, rows: &[&Value]) -> anyhow::Result<()> {
    let split =
        |r: &Value, d: &str, k: &str| r["evals"][d]["perception"]["cube_error_mm"][k].as_f64();
    let top = rows
        .iter()
        .flat_map(|r| {
            ["train", "target"]
                .into_iter()
                .flat_map(move |d| ["successful", "failed"].map(|k| split(r, d, k)))
        })
        .flatten()
        .fold(10.0f64, f64::max)
        * 1.15;
    let root = canvas(path)?;
    let labels: Vec<String> = rows.iter().map(|r| label(r)).collect();
    let caption = "Predicted cube error: successful (solid) and failed (light) episodes";
    let mut chart = categorical(&root, caption, &labels, top, "mean cube error (mm)")?;
    for (d, (domain, color)) in domains().into_iter().enumerate() {
        for (k, (kind, alpha)) in [("successful", 1.0), ("failed", 0.4)]
            .into_iter()
            .enumerate()
        {
            let x0 = 0.08 + 0.42 * d as f64 + 0.2 * k as f64;
            let bars: Vec<Rectangle<(f64, f64)>> = rows
                .iter()
                .enumerate()
                .filter_map(|(i, r)| {
                    split(r, domain, kind).map(|v| {
                        let x = i as f64 + x0;
                        Rectangle::new([(x, 0.0), (x + 0.18, v)], color.mix(alpha).filled())
                    })
                })
                .collect();
            chart
                .draw_series(bars)
                .map_err(err)?
                .label(format!("{domain}, {kind}"))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.mix(alpha).filled())
                });
        }
    }
    finish(&root, &mut chart, SeriesLabelPosition::UpperRight)
}
