//! The grid over P the coverage is counted on, and the planned area on it: cells of 1 mm over
//! the path's bounding box grown by the pad, and the coverage of that area by the pad's
//! footprint (the simulation's true contact points here; the measured footprint in
//! [`crate::maps`]).

use cabwipe_path_tracker::pattern::{Pattern, PlannedArea};
use cabwipe_path_tracker::Plane;
use nalgebra::{Point3, Vector2};

/// A regular grid of square cells over P, row-major from (`x0`, `y0`) (cell centres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub x0: f64,
    pub y0: f64,
    pub nx: usize,
    pub ny: usize,
    pub cell: f64,
}

impl Grid {
    /// The centre of cell `i` in P.
    pub fn centre(&self, i: usize) -> Vector2<f64> {
        Vector2::new(self.x0 + (i % self.nx) as f64 * self.cell, self.y0 + (i / self.nx) as f64 * self.cell)
    }

    /// The cell whose centre is nearest `p`, `None` outside the grid.
    pub fn cell_at(&self, p: &Vector2<f64>) -> Option<usize> {
        let (cx, cy) = (((p.x - self.x0) / self.cell).round(), ((p.y - self.y0) / self.cell).round());
        (cx >= 0.0 && cy >= 0.0 && (cx as usize) < self.nx && (cy as usize) < self.ny)
            .then(|| cy as usize * self.nx + cx as usize)
    }

    /// Calls `f` with every cell whose centre is within `r` of `centre`.
    pub fn each_in_disk(&self, centre: Vector2<f64>, r: f64, mut f: impl FnMut(usize)) {
        let lo = |c: f64, o: f64| ((c - r - o) / self.cell).floor().max(0.0) as usize;
        let hi = |c: f64, o: f64| ((c + r - o) / self.cell).ceil().max(0.0) as usize;
        let (ix0, ix1) = (lo(centre.x, self.x0), hi(centre.x, self.x0));
        let (iy0, iy1) = (lo(centre.y, self.y0), hi(centre.y, self.y0));
        for iy in iy0..=iy1.min(self.ny - 1) {
            for ix in ix0..=ix1.min(self.nx - 1) {
                let p = Vector2::new(self.x0 + ix as f64 * self.cell, self.y0 + iy as f64 * self.cell);
                if (p - centre).norm_squared() <= r * r {
                    f(iy * self.nx + ix);
                }
            }
        }
    }
}

/// A coarser grid over a [`Grid`]: `b` × `b` blocks of its cells (the last row and column may
/// be narrower) — the maps' pictures and their grids on the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blocks {
    pub grid: Grid,
    pub b: usize,
    pub nx: usize,
    pub ny: usize,
}

impl Blocks {
    /// Blocks of `b` cells a side.
    pub fn of_size(grid: Grid, b: usize) -> Blocks {
        let b = b.max(1);
        Blocks { grid, b, nx: grid.nx.div_ceil(b), ny: grid.ny.div_ceil(b) }
    }

    /// Blocks so that the longer side has at most `max` of them.
    pub fn at_most(grid: Grid, max: usize) -> Blocks {
        Blocks::of_size(grid, grid.nx.max(grid.ny).div_ceil(max.max(1)))
    }

    /// Per block (row-major), `f` of the indices of its cells.
    pub fn each<T>(&self, mut f: impl FnMut(&[usize]) -> T) -> Vec<T> {
        let g = self.grid;
        let mut out = Vec::with_capacity(self.nx * self.ny);
        let mut ids = Vec::with_capacity(self.b * self.b);
        for by in 0..self.ny {
            for bx in 0..self.nx {
                ids.clear();
                for iy in by * self.b..((by + 1) * self.b).min(g.ny) {
                    ids.extend((bx * self.b..((bx + 1) * self.b).min(g.nx)).map(|ix| iy * g.nx + ix));
                }
                out.push(f(&ids));
            }
        }
        out
    }

    /// The size of a block (m), and the centre of block (0, 0) in P.
    pub fn size_and_origin(&self) -> (f64, Vector2<f64>) {
        let g = self.grid;
        let half = (self.b as f64 - 1.0) / 2.0 * g.cell;
        (g.cell * self.b as f64, Vector2::new(g.x0 + half, g.y0 + half))
    }
}

/// Coverage of the planned area by the pad's true footprint, on a 1 mm grid in P.
#[derive(Debug, Clone)]
pub struct Coverage {
    planned: Vec<bool>,
    swept: Vec<bool>,
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    cell: f64,
    stamp_radius: f64,
}

impl Coverage {
    /// `spacing`: pad sample spacing (each contact point marks a disk of about that size);
    /// `pad_radius`: for the polyline's planned band.
    pub fn new(pattern: &Pattern, spacing: f64, pad_radius: f64) -> Coverage {
        let cell = 1e-3;
        let area = pattern.planned_area();
        // Bounding box of the path, grown by the pad radius.
        let (mut lo, mut hi) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
        let l = pattern.length();
        let n = ((l / 1e-3).ceil() as usize).max(2);
        for k in 0..=n {
            let p = pattern.point(l * k as f64 / n as f64);
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        lo -= Vector2::repeat(pad_radius + 2.0 * cell);
        hi += Vector2::repeat(pad_radius + 2.0 * cell);
        let nx = ((hi.x - lo.x) / cell).ceil() as usize + 1;
        let ny = ((hi.y - lo.y) / cell).ceil() as usize + 1;
        let mut c = Coverage {
            planned: vec![false; nx * ny],
            swept: vec![false; nx * ny],
            x0: lo.x,
            y0: lo.y,
            nx,
            ny,
            cell,
            stamp_radius: 0.6 * spacing,
        };
        match area {
            PlannedArea::Band => {
                let mut planned = std::mem::take(&mut c.planned);
                for k in 0..=n {
                    c.disk(&mut planned, pattern.point(l * k as f64 / n as f64), pad_radius);
                }
                c.planned = planned;
            }
            _ => {
                for iy in 0..ny {
                    for ix in 0..nx {
                        let p = Vector2::new(c.x0 + ix as f64 * cell, c.y0 + iy as f64 * cell);
                        c.planned[iy * nx + ix] = area.contains(&p).unwrap_or(false);
                    }
                }
            }
        }
        c
    }

    fn disk(&self, grid: &mut [bool], centre: Vector2<f64>, r: f64) {
        self.grid().each_in_disk(centre, r, |i| grid[i] = true);
    }

    /// The grid's geometry (cells of 1 mm over the path's bounding box, grown by the pad).
    pub fn grid(&self) -> Grid {
        Grid { x0: self.x0, y0: self.y0, nx: self.nx, ny: self.ny, cell: self.cell }
    }

    /// Which cells are in the planned area (row-major, `grid().nx` per row).
    pub fn planned(&self) -> &[bool] {
        &self.planned
    }

    /// The radius of the disk each contact point marks (m).
    pub fn stamp_radius(&self) -> f64 {
        self.stamp_radius
    }

    /// Marks the footprint: the pad's contact points, projected onto P.
    pub fn stamp(&mut self, plane: &Plane, points: &[Point3<f64>]) {
        let mut swept = std::mem::take(&mut self.swept);
        for p in points {
            self.disk(&mut swept, plane.project(&p.coords), self.stamp_radius);
        }
        self.swept = swept;
    }

    pub fn percent(&self) -> f64 {
        let planned = self.planned.iter().filter(|b| **b).count();
        let hit = self.planned.iter().zip(self.swept.iter()).filter(|(p, s)| **p && **s).count();
        if planned == 0 {
            0.0
        } else {
            100.0 * hit as f64 / planned as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_of_one_stamped_line_is_its_band_of_the_rectangle() {
        use cabwipe_path_tracker::pattern::PatternParams;
        use cabwipe_path_tracker::PlaneParams;
        let pattern = Pattern::build(&PatternParams::Raster { width: 0.18, height: 0.18, spacing: 0.06 }).unwrap();
        let plane =
            Plane::new(&PlaneParams { origin: [0.0; 3], x_axis: [1.0, 0.0, 0.0], y_axis: [0.0, 1.0, 0.0] }).unwrap();
        // Contact points spaced 1 mm along the first line only, each marking a 6 mm disk.
        let mut c = Coverage::new(&pattern, 0.01, 0.05);
        let y0 = pattern.point(0.0).y;
        let pts: Vec<Point3<f64>> = (0..=180).map(|k| Point3::new(-0.09 + k as f64 * 1e-3, y0, 0.0)).collect();
        c.stamp(&plane, &pts);
        // The band y ∈ [y0, y0 + 6 mm] of the 0.18 × 0.18 rectangle: 3.3 % (grid: ±1 cell).
        let want = 100.0 * 0.006 / 0.18;
        assert!((c.percent() - want).abs() < 100.0 * 0.0015 / 0.18, "{} vs {want}", c.percent());
    }
}
