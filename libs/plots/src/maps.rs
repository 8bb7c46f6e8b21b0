//! Maps over a plane: a heat map of values on a grid of cells, with regions outlined, and the
//! same colours on a surface in 3D.

use crate::{both, PlotError, H, W};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Values on a grid of square cells (row-major from the cell whose centre is (`x0`, `y0`)), NaN
/// where there is none (drawn blank), coloured over `range`.
pub struct HeatMap<'a> {
    pub x0: f64,
    pub y0: f64,
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
    pub values: &'a [f64],
    pub range: (f64, f64),
    /// What the colours mean, with the unit (the colour bar's label).
    pub label: &'a str,
}

/// Cells to outline (same grid as the map), in a colour, named in the legend.
pub struct Outline<'a> {
    pub cells: &'a [bool],
    pub color: RGBColor,
    pub name: &'a str,
}

/// Viridis, at five stops: dark blue (low) to yellow (high), readable in grey too.
const STOPS: [(u8, u8, u8); 5] = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];

/// The colour of `v` over `range`.
pub fn colour(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    let t = if hi > lo { ((v - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.5 };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A heat map on P (equal axes) with a colour bar and the outlines.
pub fn heat_map(
    base: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    map: &HeatMap,
    outlines: &[Outline],
) -> Result<Vec<PathBuf>, PlotError> {
    both(
        base,
        |r| draw_map(r, title, (x_label, y_label), map, outlines),
        |r| draw_map(r, title, (x_label, y_label), map, outlines),
    )
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    (x_label, y_label): (&str, &str),
    m: &HeatMap,
    outlines: &[Outline],
) -> Result<(), String> {
    let (plot, bar) = root.split_horizontally(W - 120);
    let half = m.cell / 2.0;
    let (x0, x1) = (m.x0 - half, m.x0 + (m.nx as f64 - 0.5) * m.cell);
    let (y0, y1) = (m.y0 - half, m.y0 + (m.ny as f64 - 0.5) * m.cell);
    // Equal axes within the plot's area.
    let (pw, ph) = ((W - 120) as f64 - 90.0, H as f64 - 110.0);
    let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hx, hy) = (scale * pw / 2.0, scale * ph / 2.0);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(cx - hx..cx + hx, cy - hy..cy + hy)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(runs(m).into_iter().map(|(ix0, ix1, iy, c)| {
            let (xa, xb, y) = (m.x0 + ix0 as f64 * m.cell, m.x0 + ix1 as f64 * m.cell, m.y0 + iy as f64 * m.cell);
            Rectangle::new([(xa - half, y - half), (xb + half, y + half)], c.filled())
        }))
        .map_err(|e| e.to_string())?;
    for o in outlines {
        let edges = edges(m, o.cells);
        let color = o.color;
        chart
            .draw_series(edges.into_iter().map(|e| PathElement::new(vec![e.0, e.1], color.stroke_width(2))))
            .map_err(|e| e.to_string())?
            .label(o.name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    if !outlines.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    colour_bar(&bar, m.range, m.label)
}

/// The map's cells as runs of one colour along each row (first and last column, row, colour):
/// one rectangle per run keeps an SVG small.
fn runs(m: &HeatMap) -> Vec<(usize, usize, usize, RGBColor)> {
    let mut out: Vec<(usize, usize, usize, RGBColor)> = Vec::new();
    for iy in 0..m.ny {
        for ix in 0..m.nx {
            let v = m.values[iy * m.nx + ix];
            if !v.is_finite() {
                continue;
            }
            let c = colour(v, m.range);
            match out.last_mut() {
                Some(r) if r.2 == iy && r.1 + 1 == ix && r.3 == c => r.1 = ix,
                _ => out.push((ix, ix, iy, c)),
            }
        }
    }
    out
}

/// The boundary of the `cells` set: the cell edges between a member and a non-member.
type Edge = ((f64, f64), (f64, f64));

fn edges(m: &HeatMap, cells: &[bool]) -> Vec<Edge> {
    let half = m.cell / 2.0;
    let at = |ix: i64, iy: i64| {
        ix >= 0 && iy >= 0 && (ix as usize) < m.nx && (iy as usize) < m.ny && cells[iy as usize * m.nx + ix as usize]
    };
    let mut out = Vec::new();
    for iy in 0..m.ny as i64 {
        for ix in 0..m.nx as i64 {
            if !at(ix, iy) {
                continue;
            }
            let (x, y) = (m.x0 + ix as f64 * m.cell, m.y0 + iy as f64 * m.cell);
            let (l, r, b, t) = (x - half, x + half, y - half, y + half);
            if !at(ix - 1, iy) {
                out.push(((l, b), (l, t)));
            }
            if !at(ix + 1, iy) {
                out.push(((r, b), (r, t)));
            }
            if !at(ix, iy - 1) {
                out.push(((l, b), (r, b)));
            }
            if !at(ix, iy + 1) {
                out.push(((l, t), (r, t)));
            }
        }
    }
    out
}

fn colour_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, range: (f64, f64), label: &str) -> Result<(), String> {
    let (top, bottom, left) = (70, H as i32 - 70, 20);
    let steps = 100;
    for k in 0..steps {
        let v = range.0 + (range.1 - range.0) * (k as f64 + 0.5) / steps as f64;
        let y1 = bottom - (bottom - top) * k / steps;
        let y0 = bottom - (bottom - top) * (k + 1) / steps;
        area.draw(&Rectangle::new([(left, y0), (left + 25, y1)], colour(v, range).filled()))
            .map_err(|e| e.to_string())?;
    }
    let text = |s: String, y: i32| Text::new(s, (left + 30, y - 7), ("sans-serif", 13));
    for k in 0..=4 {
        let v = range.0 + (range.1 - range.0) * k as f64 / 4.0;
        area.draw(&text(
            format!("{v:.3}").trim_end_matches('0').trim_end_matches('.').to_string(),
            bottom - (bottom - top) * k / 4,
        ))
        .map_err(|e| e.to_string())?;
    }
    area.draw(&Text::new(label.to_string(), (5, top - 30), ("sans-serif", 13))).map_err(|e| e.to_string())?;
    Ok(())
}

/// A surface in 3D: `points` on an `nx` × `ny` grid of nodes (x, y, z in G; NaN where none),
/// each quad coloured by the mean of its four nodes' `values` over `range` — grey where any of
/// them has none.
pub struct Surface3d<'a> {
    pub nx: usize,
    pub ny: usize,
    pub points: &'a [[f64; 3]],
    pub values: &'a [f64],
    pub range: (f64, f64),
    pub label: &'a str,
}

pub fn surface_3d(base: &Path, title: &str, s: &Surface3d) -> Result<Vec<PathBuf>, PlotError> {
    both(base, |r| draw_surface(r, title, s), |r| draw_surface(r, title, s))
}

fn draw_surface<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, s: &Surface3d) -> Result<(), String> {
    let (plot, bar) = root.split_horizontally(W - 120);
    let finite = || s.points.iter().filter(|p| p.iter().all(|v| v.is_finite()));
    // One scale on all three axes: the surface's true shape, not each axis stretched to the box.
    let r = |k: usize| crate::range(finite().map(|p| p[k]), 0.05);
    let (xr, yr, zr) = (r(0), r(1), r(2));
    let half = [xr, yr, zr].iter().map(|r| (r.1 - r.0) / 2.0).fold(0.0, f64::max);
    let cube = |r: (f64, f64)| ((r.0 + r.1) / 2.0 - half, (r.0 + r.1) / 2.0 + half);
    let mut chart = crate::chart_3d(&plot, title, (cube(xr), cube(yr), cube(zr)), (0.7, 0.5))?;
    let mut quads = Vec::new();
    for iy in 0..s.ny.saturating_sub(1) {
        for ix in 0..s.nx.saturating_sub(1) {
            let ids = [iy * s.nx + ix, iy * s.nx + ix + 1, (iy + 1) * s.nx + ix + 1, (iy + 1) * s.nx + ix];
            if ids.iter().any(|&i| !s.points[i].iter().all(|c| c.is_finite())) {
                continue;
            }
            let v: Vec<f64> = ids.iter().map(|&i| s.values[i]).collect();
            let color = if v.iter().all(|v| v.is_finite()) {
                colour(v.iter().sum::<f64>() / 4.0, s.range)
            } else {
                RGBColor(190, 190, 190)
            };
            // Axes: x, z (up), y — plotters draws its second axis vertically.
            let poly: Vec<(f64, f64, f64)> =
                ids.iter().map(|&i| (s.points[i][0], s.points[i][2], s.points[i][1])).collect();
            let spec = chart.as_coord_spec();
            let depth: i64 = poly.iter().map(|p| spec.projected_depth(&p.0, &p.1, &p.2) as i64).sum();
            quads.push((depth, Polygon::new(poly, color.filled())));
        }
    }
    // Painter's order: the farthest first, so nearer quads cover them.
    quads.sort_by_key(|q| std::cmp::Reverse(q.0));
    chart.draw_series(quads.into_iter().map(|q| q.1)).map_err(|e| e.to_string())?;
    root.draw(&Text::new("x, y, z in G (m); z up", (20, H as i32 - 30), ("sans-serif", 14)))
        .map_err(|e| e.to_string())?;
    colour_bar(&bar, s.range, s.label)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_and_a_surface_show_their_cells_in_their_colours() {
        let dir = std::env::temp_dir().join(format!("cabwipe-maps-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A ridge; its first third without values (grey), the rest coloured by row.
        let (nx, ny) = (20, 30);
        let mut points = Vec::new();
        let mut values = Vec::new();
        for iy in 0..ny {
            for ix in 0..nx {
                let (x, y) = (0.4 + ix as f64 * 0.01, 0.3 + iy as f64 * 0.01);
                points.push([x, y, 0.1 - (y - 0.45f64).powi(2)]);
                values.push(if iy < 10 { f64::NAN } else { iy as f64 });
            }
        }
        let s = Surface3d { nx, ny, points: &points, values: &values, range: (0.0, 30.0), label: "v" };
        let files = surface_3d(&dir.join("s"), "ridge", &s).unwrap();
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        let hex = |c: RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
        assert!(svg.contains(&hex(RGBColor(190, 190, 190))), "grey quads");
        assert!(svg.contains(&hex(colour(28.5, (0.0, 30.0)))), "the last quad row's colour: rows 28 and 29");
        // A 3 × 2 map with one cell outlined: its four edges, nothing else.
        let v = [0.0, 1.0, 2.0, 3.0, f64::NAN, 5.0];
        let m = HeatMap { x0: 0.0, y0: 0.0, cell: 0.01, nx: 3, ny: 2, values: &v, range: (0.0, 5.0), label: "v" };
        let one = [false, true, false, false, false, false];
        assert_eq!(edges(&m, &one).len(), 4);
        let two = [true, true, false, false, false, false];
        assert_eq!(edges(&m, &two).len(), 6, "the shared edge is not a boundary");
        // Runs: one per cell here (all colours differ), none for the blank one.
        assert_eq!(runs(&m).len(), 5);
        let same = [1.0, 1.0, 1.0, 2.0, f64::NAN, 2.0];
        let flat = HeatMap { values: &same, ..m };
        assert_eq!(runs(&flat).iter().map(|r| (r.0, r.1, r.2)).collect::<Vec<_>>(), [(0, 2, 0), (0, 0, 1), (2, 2, 1)]);
        let files =
            heat_map(&dir.join("m"), "map", ("x", "y"), &m, &[Outline { cells: &one, color: BLACK, name: "one" }])
                .unwrap();
        assert!(std::fs::read_to_string(&files[1]).unwrap().contains(&hex(colour(5.0, (0.0, 5.0)))));
        assert_eq!(colour(0.0, (0.0, 1.0)), RGBColor(68, 1, 84));
        assert_eq!(colour(2.0, (0.0, 1.0)), RGBColor(253, 231, 37), "clamped");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
