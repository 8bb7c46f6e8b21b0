//! What to wipe again: the planned cells not wiped within the force band, grouped into regions
//! (their bounding boxes in P, near ones merged), and a pattern over them — a raster over one
//! region, or one polyline that rasters each region in turn.

use crate::maps::Maps;
use nalgebra::Vector2;

/// Regions smaller than this many cells (1 mm²) are left: slivers along the planned area's
/// edge that a re-wipe's own edge would leave again.
pub const MIN_REGION_CELLS: usize = 10;

/// A missed region: its bounding box in P (cell centres) and its size in cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    pub lo: Vector2<f64>,
    pub hi: Vector2<f64>,
    pub cells: usize,
}

/// The missed regions of `maps` (4-connected cells, planned and not wiped within the band),
/// boxes closer than `join` (m) merged, largest first.
pub fn regions(maps: &Maps, join: f64) -> Vec<Region> {
    let g = maps.grid;
    let missed = |i: usize| maps.planned[i] && !maps.in_band(i);
    let mut seen = vec![false; g.nx * g.ny];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..seen.len() {
        if seen[start] || !missed(start) {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut r = Region { lo: g.centre(start), hi: g.centre(start), cells: 0 };
        while let Some(i) = stack.pop() {
            r.cells += 1;
            let c = g.centre(i);
            r.lo = r.lo.inf(&c);
            r.hi = r.hi.sup(&c);
            let (ix, iy) = (i % g.nx, i / g.nx);
            let next = [
                (ix > 0).then(|| i - 1),
                (ix + 1 < g.nx).then(|| i + 1),
                (iy > 0).then(|| i - g.nx),
                (iy + 1 < g.ny).then(|| i + g.nx),
            ];
            for j in next.into_iter().flatten() {
                if !seen[j] && missed(j) {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if r.cells >= MIN_REGION_CELLS {
            out.push(r);
        }
    }
    merge(out, join)
}

/// Merges boxes that come within `join` of each other until none do.
fn merge(mut rs: Vec<Region>, join: f64) -> Vec<Region> {
    let near = |a: &Region, b: &Region| {
        let gap = (a.lo - b.hi).sup(&(b.lo - a.hi));
        gap.x <= join && gap.y <= join
    };
    loop {
        let pair =
            (0..rs.len()).flat_map(|i| (i + 1..rs.len()).map(move |j| (i, j))).find(|&(i, j)| near(&rs[i], &rs[j]));
        let Some((i, j)) = pair else { break };
        let b = rs.swap_remove(j);
        let a = &mut rs[i];
        a.lo = a.lo.inf(&b.lo);
        a.hi = a.hi.sup(&b.hi);
        a.cells += b.cells;
    }
    rs.sort_by_key(|r| std::cmp::Reverse(r.cells));
    rs
}

/// A pattern that wipes the regions, in P.
#[derive(Debug, Clone, PartialEq)]
pub enum Rewipe {
    /// One region: a raster centred on `centre` (the plane's origin moves there).
    Raster { centre: Vector2<f64>, width: f64, height: f64, spacing: f64 },
    /// Several: one path through a raster of each, corners rounded.
    Polyline { points: Vec<[f64; 2]>, corner_radius: f64 },
}

/// The lines of a raster over `r`, `spacing` apart: (y, width) with the box's x range, lines
/// at least `spacing` long and spanning at least `spacing` (a raster has two lines or more).
fn lines(r: &Region, spacing: f64) -> (f64, f64, Vec<f64>) {
    let c = (r.lo + r.hi) / 2.0;
    let width = (r.hi.x - r.lo.x).max(spacing);
    let n = (((r.hi.y - r.lo.y) / spacing).ceil() as usize).max(1) + 1;
    let y0 = c.y - (n - 1) as f64 * spacing / 2.0;
    (c.x - width / 2.0, c.x + width / 2.0, (0..n).map(|k| y0 + k as f64 * spacing).collect())
}

/// The pattern over `regions` with lines `spacing` apart; `None` when there is nothing to wipe.
pub fn plan(regions: &[Region], spacing: f64) -> Option<Rewipe> {
    match regions {
        [] => None,
        [r] => {
            let (x0, x1, ys) = lines(r, spacing);
            let height = (ys.len() - 1) as f64 * spacing;
            let centre = Vector2::new((x0 + x1) / 2.0, (ys[0] + ys[ys.len() - 1]) / 2.0);
            Some(Rewipe::Raster { centre, width: x1 - x0, height, spacing })
        }
        _ => {
            let mut points = Vec::new();
            for r in regions {
                let (x0, x1, ys) = lines(r, spacing);
                for (k, y) in ys.iter().enumerate() {
                    let (a, b) = if k % 2 == 0 { (x0, x1) } else { (x1, x0) };
                    points.push([a, *y]);
                    points.push([b, *y]);
                }
            }
            points.dedup_by(|a, b| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-6);
            Some(Rewipe::Polyline { points, corner_radius: 0.4 * spacing })
        }
    }
}
