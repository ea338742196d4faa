//! The two PNG plots: cost per joint against skeleton size, and frame time
//! against character count.

use std::error::Error;
use std::path::Path;

use plotters::coord::combinators::{BindKeyPoints, WithKeyPoints};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::bevy::{self, BevyRow};
use crate::criterion::Bench;
use crate::suite::{self, Rig};

/// Image size of both plots.
const SIZE: (u32, u32) = (1024, 640);
const FONT: &str = "sans-serif";

/// Tableau 10: distinct and colour-blind friendlier than the primaries.
const PALETTE: [RGBColor; 10] = [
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

/// Point marker shape of a series.
#[derive(Clone, Copy)]
enum Marker {
    Circle,
    Triangle,
}

/// One line with points.
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    marker: Marker,
}

type PlotResult = Result<(), Box<dyn Error>>;

/// `cost_vs_joints.png`: ns per joint of every per-joint group, by the joint
/// count of the rig. Returns `false` (and draws nothing) without data.
pub fn cost_vs_joints(benches: &[Bench], path: &Path) -> Result<bool, Box<dyn Error>> {
    let rigs = suite::rigs(benches);
    let series: Vec<Series> = suite::PER_JOINT_GROUPS
        .iter()
        .filter_map(|g| {
            let mut points: Vec<(f64, f64)> = suite::in_group(benches, g)
                .filter_map(|b| Some((suite::joints_of(&rigs, &b.id)? as f64, b.ns_per_element()?)))
                .collect();
            points.sort_by(|a, b| a.partial_cmp(b).unwrap());
            (!points.is_empty()).then(|| Series {
                label: (*g).to_owned(),
                points,
                marker: Marker::Circle,
            })
        })
        .collect();
    if series.is_empty() {
        return Ok(false);
    }
    let all = || series.iter().flat_map(|s| &s.points);
    let (x0, x1) = log_bounds(all().map(|p| p.0), 1.4);
    let (y0, _) = log_bounds(all().map(|p| p.1), 1.5);
    let (_, y1) = log_bounds(all().map(|p| p.1), 2.5); // room for the rig names
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let area = root.margin(10, 0, 0, 0).titled(
        "TroMotion core: cost per joint vs skeleton size",
        (FONT, 28),
    )?;
    let (main, side) = area.split_horizontally(SIZE.0 - 200);
    let mut chart = ChartBuilder::on(&main)
        .margin(20)
        .margin_right(10)
        .x_label_area_size(55)
        .y_label_area_size(75)
        .build_cartesian_2d(log_axis(x0, x1), log_axis(y0, y1))?;
    mesh(
        &mut chart,
        "joints per skeleton (log scale)",
        "ns per joint (mean, log scale)",
    )?;
    rig_guides(&mut chart, &main, &rigs)?;
    draw_series(&mut chart, &series)?;
    side_legend(&side, &series)?;
    root.present()?;
    Ok(true)
}

/// `cost_vs_characters.png`: ms per frame of the criterion crowd groups and
/// of each `bevy.csv` mode's segment time, by character count.
pub fn cost_vs_characters(
    benches: Option<&[Bench]>,
    bevy_rows: Option<&[BevyRow]>,
    path: &Path,
) -> Result<bool, Box<dyn Error>> {
    let mut series = Vec::new();
    for (group, label) in suite::CROWD_GROUPS.iter().zip([
        "TroMotion core, single thread (criterion)",
        "TroMotion core, all cores (criterion)",
    ]) {
        let points: Vec<(f64, f64)> = suite::crowd_points(benches.unwrap_or_default(), group)
            .iter()
            .map(|p| (p.characters as f64, p.ms_per_frame))
            .collect();
        series.push(Series {
            label: label.to_owned(),
            points,
            marker: Marker::Circle,
        });
    }
    if let Some(rows) = bevy_rows {
        for mode in bevy::modes(rows) {
            let mut points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.mode == mode)
                .map(|r| (r.count as f64, r.segment_ms))
                .collect();
            points.sort_by(|a, b| a.partial_cmp(b).unwrap());
            series.push(Series {
                label: bevy::mode_label(&mode),
                points,
                marker: Marker::Triangle,
            });
        }
    }
    // Log axes: zero or negative values (e.g. a baseline with no animation) cannot be drawn.
    for s in &mut series {
        let before = s.points.len();
        s.points.retain(|p| p.0 > 0.0 && p.1 > 0.0);
        if s.points.len() < before {
            println!(
                "notice: {}: {} point(s) <= 0 left out of the log plot",
                s.label,
                before - s.points.len()
            );
        }
    }
    series.retain(|s| !s.points.is_empty());
    if series.is_empty() {
        return Ok(false);
    }
    let all = || series.iter().flat_map(|s| &s.points);
    let (x0, x1) = log_bounds(all().map(|p| p.0), 1.5);
    let (y0, y1) = log_bounds(all().map(|p| p.1), 2.0);
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root.margin(10, 0, 0, 0))
        .caption(
            "Animation cost per frame vs number of characters",
            (FONT, 28),
        )
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(85)
        .build_cartesian_2d(log_axis(x0, x1), log_axis(y0, y1))?;
    mesh(
        &mut chart,
        "characters (log scale)",
        "ms per frame (log scale)",
    )?;
    draw_series(&mut chart, &series)?;
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present()?;
    Ok(true)
}

/// A log-axis range around the values: from min / `pad` to max × `pad`.
fn log_bounds(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = if lo.is_finite() && lo > 0.0 {
        (lo, hi)
    } else {
        (1.0, 10.0)
    };
    (lo / pad, hi * pad)
}

/// A log axis from `lo` to `hi` labelled at 1-2-5 steps (only at powers of
/// ten when that would be too many labels), with light lines at 1..9 steps.
fn log_axis(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let decades = (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32);
    let steps = |mults: &[f64]| -> Vec<f64> {
        decades
            .clone()
            .flat_map(|d| mults.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|v| *v >= lo && *v <= hi)
            .collect()
    };
    let mut bold = steps(&[1.0, 2.0, 5.0]);
    if bold.len() > 10 {
        bold = steps(&[1.0]);
    }
    let light = steps(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    (lo..hi)
        .log_scale()
        .with_key_points(bold)
        .with_light_points(light)
}

/// Numbers for axis labels: `1000`, `20`, `0.5`, `0.01`.
fn tick(v: f64) -> String {
    if v >= 1.0 || v == 0.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

fn mesh<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    x_desc: &str,
    y_desc: &str,
) -> PlotResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 20))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()?;
    Ok(())
}

/// Light vertical lines at each rig's joint count, named along the top of
/// the plot (names that would overlap go on the next row down).
fn rig_guides<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    area: &DrawingArea<DB, Shift>,
    rigs: &[Rig],
) -> PlotResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let (y_bottom, y_top) = (chart.y_range().start, chart.y_range().end);
    let guide = RGBColor(175, 175, 175).stroke_width(1);
    let style = TextStyle::from((FONT, 15).into_font()).color(&RGBColor(80, 80, 80));
    let right_edge = chart.backend_coord(&(chart.x_range().end, y_top)).0;
    let mut row_ends: Vec<i32> = Vec::new(); // rightmost pixel used in each row
    let lines = rigs.iter().map(|r| {
        PathElement::new(
            vec![(r.joints as f64, y_bottom), (r.joints as f64, y_top)],
            guide,
        )
    });
    chart.draw_series(lines)?;
    for rig in rigs {
        let x = rig.joints as f64;
        let (px, py) = chart.backend_coord(&(x, y_top));
        let text = format!("{} ({})", rig.name, rig.joints);
        let (width, height) = area.estimate_text_size(&text, &style)?;
        let (width, height) = (width as i32, height as i32);
        // Right of the line, or left of it where it would leave the plot.
        let left = if px + 4 + width > right_edge {
            px - 4 - width
        } else {
            px + 4
        };
        let row = row_ends
            .iter()
            .position(|&end| end + 6 < left)
            .unwrap_or(row_ends.len());
        if row == row_ends.len() {
            row_ends.push(0);
        }
        row_ends[row] = left + width;
        // `area` coordinates are relative to the area, the chart's are absolute.
        let origin = area.get_base_pixel();
        let (tx, ty) = (left - origin.0, py - origin.1 + 4 + row as i32 * 19);
        let backdrop = [(tx - 2, ty - 1), (tx + width + 2, ty + height + 2)];
        area.draw(&Rectangle::new(backdrop, WHITE.mix(0.85).filled()))?;
        area.draw(&Text::new(text, (tx, ty), style.clone()))?;
    }
    Ok(())
}

fn draw_series<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    series: &[Series],
) -> PlotResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for (i, s) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let marker = s.marker;
        let anno = chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(2),
            ))?
            .label(s.label.clone());
        let line = move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(-12, 0), (12, 0)], color.stroke_width(2))
        };
        match marker {
            Marker::Circle => {
                anno.legend(move |p| line(p) + Circle::new((0, 0), 4, color.filled()))
            }
            Marker::Triangle => {
                anno.legend(move |p| line(p) + TriangleMarker::new((0, 0), 6, color.filled()))
            }
        };
        let points = s.points.iter().copied();
        match marker {
            Marker::Circle => {
                chart.draw_series(points.map(|p| Circle::new(p, 4, color.filled())))?
            }
            Marker::Triangle => {
                chart.draw_series(points.map(|p| TriangleMarker::new(p, 6, color.filled())))?
            }
        };
    }
    Ok(())
}

/// A legend beside the chart, in `side` (for short labels).
fn side_legend<DB>(side: &DrawingArea<DB, Shift>, series: &[Series]) -> PlotResult
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let style = TextStyle::from((FONT, 16).into_font()).color(&BLACK);
    for (i, s) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = 40 + i as i32 * 28;
        side.draw(&PathElement::new(
            vec![(4, y), (32, y)],
            color.stroke_width(2),
        ))?;
        match s.marker {
            Marker::Circle => side.draw(&Circle::new((18, y), 4, color.filled()))?,
            Marker::Triangle => side.draw(&TriangleMarker::new((18, y), 6, color.filled()))?,
        }
        side.draw(&Text::new(s.label.clone(), (40, y - 9), style.clone()))?;
    }
    Ok(())
}

fn legend<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    pos: SeriesLabelPosition,
) -> PlotResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .configure_series_labels()
        .position(pos)
        .margin(12)
        .legend_area_size(30)
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(160, 160, 160))
        .draw()?;
    Ok(())
}
