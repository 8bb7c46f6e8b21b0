//! The run's figures, as the paper draws them (Fig. 7–11): the contact path on the pattern plane
//! P against the reference path, the contact path in 3D, and time series (f_z against its
//! set-point, tracking error, alignment), and maps over P ([`maps`]). Each figure is written as `NAME.png` and `NAME.svg`.
//!
//! Pure: data in, files out. Text in PNGs uses an embedded DejaVu Sans, so no system font
//! libraries are needed.

pub mod maps;

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot draw: {reason}")]
pub struct PlotError {
    pub path: PathBuf,
    pub reason: String,
}

const W: u32 = 900;
const H: u32 = 600;

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Draws `f` onto a PNG and an SVG beside each other: `base.png`, `base.svg`.
fn both(
    base: &Path,
    f_png: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
    f_svg: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    let png = base.with_extension("png");
    let svg = base.with_extension("svg");
    let err = |p: &Path, reason: String| PlotError { path: p.to_path_buf(), reason };
    {
        let root = BitMapBackend::new(&png, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&png, e.to_string()))?;
        f_png(&root).map_err(|e| err(&png, e))?;
        root.present().map_err(|e| err(&png, e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&svg, e.to_string()))?;
        f_svg(&root).map_err(|e| err(&svg, e))?;
        root.present().map_err(|e| err(&svg, e.to_string()))?;
    }
    Ok(vec![png, svg])
}

fn range(values: impl Iterator<Item = f64>, margin: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * margin).max(1e-6);
    (lo - pad, hi + pad)
}

/// Same scale on both axes (a path in a plane must not look squashed).
fn square(x: (f64, f64), y: (f64, f64)) -> ((f64, f64), (f64, f64)) {
    let (cx, cy) = ((x.0 + x.1) / 2.0, (y.0 + y.1) / 2.0);
    let half = ((x.1 - x.0) * H as f64 / W as f64).max(y.1 - y.0) / 2.0;
    let hx = half * W as f64 / H as f64;
    ((cx - hx, cx + hx), (cy - half, cy + half))
}

/// A named line of a figure.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: &'a [(f64, f64)],
    pub color: RGBColor,
}

pub const BLUE_LINE: RGBColor = RGBColor(31, 119, 180);
pub const ORANGE_LINE: RGBColor = RGBColor(255, 127, 14);
pub const GREEN_LINE: RGBColor = RGBColor(44, 160, 44);
pub const RED_LINE: RGBColor = RGBColor(214, 39, 40);
pub const GREY_LINE: RGBColor = RGBColor(120, 120, 120);
pub const BLACK_LINE: RGBColor = RGBColor(0, 0, 0);

/// Lines on x–y axes; `equal_axes` for paths in a plane (m), else a time series.
pub fn lines(
    base: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    equal_axes: bool,
) -> Result<Vec<PathBuf>, PlotError> {
    lines_on(base, (title, x_label, y_label), (series, &[]), equal_axes)
}

/// Lines on x–y axes with points beside them (e.g. the medians as lines, each repeat a dot).
pub fn lines_and_dots(
    base: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    dots: &[Series],
) -> Result<Vec<PathBuf>, PlotError> {
    lines_on(base, (title, x_label, y_label), (series, dots), false)
}

/// Both of the above: the axes span the lines and the dots.
fn lines_on(
    base: &Path,
    labels: (&str, &str, &str),
    (series, dots): (&[Series], &[Series]),
    equal_axes: bool,
) -> Result<Vec<PathBuf>, PlotError> {
    let all = || series.iter().chain(dots).flat_map(|s| s.points.iter());
    let xr = range(all().map(|p| p.0), 0.03);
    let yr = range(all().map(|p| p.1), 0.08);
    let (xr, yr) = if equal_axes { square(xr, yr) } else { (xr, yr) };
    both(base, |r| draw_lines(r, labels, (series, dots), xr, yr), |r| draw_lines(r, labels, (series, dots), xr, yr))
}

fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (title, x_label, y_label): (&str, &str, &str),
    (series, dots): (&[Series], &[Series]),
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<(), String> {
    {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| e.to_string())?;
        // Later series are drawn thinner, on top (a reference over a measured path stays visible).
        for (i, s) in series.iter().enumerate() {
            let c = s.color;
            let width = if i == 0 { 2 } else { 1 };
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(width)))
                .map_err(|e| e.to_string())?
                .label(s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        for s in dots {
            let c = s.color;
            chart
                .draw_series(s.points.iter().map(|p| Circle::new(*p, 3, c.mix(0.6).filled())))
                .map_err(|e| e.to_string())?
                .label(s.name)
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.mix(0.6).filled()));
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
        Ok(())
    }
}

/// One group of a strip plot: its name under the axis and its values.
pub struct Strip<'a> {
    pub name: &'a str,
    pub values: &'a [f64],
}

/// A strip plot: per group one dot per value (spread sideways in their order, so equal values
/// stay visible) and a bar at `marks[i]` (e.g. the median).
pub fn strips(
    base: &Path,
    title: &str,
    y_label: &str,
    groups: &[Strip],
    marks: &[f64],
) -> Result<Vec<PathBuf>, PlotError> {
    let mut yr = range(groups.iter().flat_map(|g| g.values.iter().copied()).chain(marks.iter().copied()), 0.08);
    yr.0 = yr.0.min(0.0);
    let args = (title, y_label, groups, marks, yr);
    both(base, |r| draw_strips(r, args), |r| draw_strips(r, args))
}

type StripArgs<'a> = (&'a str, &'a str, &'a [Strip<'a>], &'a [f64], (f64, f64));

fn draw_strips<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (title, y_label, groups, marks, yr): StripArgs,
) -> Result<(), String> {
    let n = groups.len().max(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..n - 0.5, yr.0..yr.1)
        .map_err(|e| e.to_string())?;
    let names: Vec<String> = groups.iter().map(|g| g.name.to_string()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len())
        .x_label_formatter(&|x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, g) in groups.iter().enumerate() {
        let k = g.values.len().max(1) as f64;
        let dots = g.values.iter().enumerate().map(|(j, v)| {
            let dx = if k > 1.0 { -0.2 + 0.4 * j as f64 / (k - 1.0) } else { 0.0 };
            Circle::new((i as f64 + dx, *v), 4, BLUE_LINE.mix(0.7).filled())
        });
        chart.draw_series(dots).map_err(|e| e.to_string())?;
        if let Some(m) = marks.get(i).filter(|m| m.is_finite()) {
            let bar = [(i as f64 - 0.3, *m), (i as f64 + 0.3, *m)];
            chart.draw_series(LineSeries::new(bar, RED_LINE.stroke_width(3))).map_err(|e| e.to_string())?;
        }
    }
    root.draw(&Text::new("dots: one per repeat; bar: median", (90, 50), ("sans-serif", 14)))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// A path in 3D (m), e.g. the contact point in G.
pub fn path_3d(base: &Path, title: &str, points: &[(f64, f64, f64)]) -> Result<Vec<PathBuf>, PlotError> {
    let xr = range(points.iter().map(|p| p.0), 0.05);
    let yr = range(points.iter().map(|p| p.1), 0.05);
    let zr = range(points.iter().map(|p| p.2), 0.05);
    let r = (xr, yr, zr);
    both(base, |root| draw_3d(root, title, points, r), |root| draw_3d(root, title, points, r))
}

type Ranges3 = ((f64, f64), (f64, f64), (f64, f64));

/// A 3D chart over G's x, y, z (`ranges`; drawn with z up: plotters' second axis is the vertical
/// one, so points go in as (x, z, y)), seen from `(pitch, yaw)`, its axes drawn.
type Chart3d<'a, DB> = ChartContext<'a, DB, plotters::coord::ranged3d::Cartesian3d<F64, F64, F64>>;
type F64 = plotters::coord::types::RangedCoordf64;

fn chart_3d<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    (xr, yr, zr): Ranges3,
    (pitch, yaw): (f64, f64),
) -> Result<Chart3d<'a, DB>, String> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .build_cartesian_3d(xr.0..xr.1, zr.0..zr.1, yr.0..yr.1)
        .map_err(|e| e.to_string())?;
    chart.with_projection(|mut p| {
        p.pitch = pitch;
        p.yaw = yaw;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(("sans-serif", 12))
        .light_grid_style(RGBColor(235, 235, 235))
        .max_light_lines(3)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

fn draw_3d<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    points: &[(f64, f64, f64)],
    (xr, yr, zr): Ranges3,
) -> Result<(), String> {
    {
        let mut chart = chart_3d(root, title, (xr, yr, zr), (0.5, 0.6))?;
        // Axes: x, z (up), y — plotters draws its second axis vertically.
        chart
            .draw_series(LineSeries::new(points.iter().map(|p| (p.0, p.2, p.1)), BLUE_LINE.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        root.draw(&Text::new("x, y, z in G (m); z up", (20, H as i32 - 30), ("sans-serif", 14)))
            .map_err(|e| e.to_string())?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png_and_an_svg_that_show_the_data() {
        let dir = std::env::temp_dir().join(format!("cabwipe-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts: Vec<(f64, f64)> = (0..100).map(|i| (i as f64 * 0.01, (i as f64 * 0.1).sin())).collect();
        let files = lines(
            &dir.join("sine"),
            "A sine",
            "t (s)",
            "y",
            &[Series { name: "sin", points: &pts, color: BLUE_LINE }],
            false,
        )
        .unwrap();
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("<svg") && svg.contains("A sine") && svg.contains("polyline"));
        let p3: Vec<(f64, f64, f64)> = (0..50).map(|i| (i as f64, 1.0, i as f64 * 0.5)).collect();
        let files = path_3d(&dir.join("p3"), "3D", &p3).unwrap();
        assert!(std::fs::metadata(&files[0]).unwrap().len() > 1000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
