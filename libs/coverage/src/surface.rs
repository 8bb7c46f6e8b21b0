//! The surface as the run measured it: a height field over P from points with their slopes.
//!
//! Points are gathered into bins of [`BIN`] (the mean position, height and slope of each). The
//! field is then fitted on nodes [`NODE`] apart by moving least squares: at each node a
//! quadratic h(u, v) fitted to the bins nearby, their heights and their slopes, Gaussian-weighted
//! with width [`SIGMA`] (exact on planes, spheres and cylinders to far below a millimetre, and
//! it bridges the gap between two raster lines with the curvature their slopes imply). Where
//! the bins within reach of that width do not determine the quadratic well (its height's
//! variance more than [`MAX_INFLATION`] times a plain mean's: beyond the outermost line, where
//! one line says nothing of the curvature across it, or between lines far apart) a wider one
//! ([`SIGMA_FAR`]) reaches the lines further in, and the node is marked as not measured; a
//! node with nothing within either has no height. Between nodes, bilinear interpolation.

use nalgebra::{Matrix6, Vector2, Vector6};
use std::collections::HashMap;

/// Bin size (m): the path is sampled far more densely than this (0.2 mm per cycle at the
/// paper's 2 cm/s and 100 Hz).
pub const BIN: f64 = 2e-3;
/// Spacing of the fitted field's nodes (m).
pub const NODE: f64 = 4e-3;
/// Width of the fit's Gaussian (m); bins up to 3.5 σ away are used.
pub const SIGMA: f64 = 0.01;
/// The most a measured node's height variance may exceed a plain weighted mean's: on the
/// data it is 1–2, at the end of a line or midway between lines 5 cm apart in the hundreds.
/// (Over the Table I runs, 5, 20 and 100 give the same surface error; 1000 admits nodes a few
/// millimetres off.)
pub const MAX_INFLATION: f64 = 20.0;
/// The wider width where nothing is within 3.5 [`SIGMA`] (m); bins up to 3 σ away.
pub const SIGMA_FAR: f64 = 0.025;

#[derive(Debug, Clone, Copy, Default)]
struct Bin {
    n: f64,
    uv: Vector2<f64>,
    h: f64,
    grad: Vector2<f64>,
}

impl Bin {
    fn mean(&self) -> (Vector2<f64>, f64, Vector2<f64>) {
        (self.uv / self.n, self.h / self.n, self.grad / self.n)
    }
}

/// Measured surface points, gathered bin by bin.
#[derive(Debug, Clone, Default)]
pub struct SurfaceEstimate {
    bins: HashMap<(i64, i64), Bin>,
}

fn key(uv: &Vector2<f64>, size: f64) -> (i64, i64) {
    ((uv.x / size).floor() as i64, (uv.y / size).floor() as i64)
}

impl SurfaceEstimate {
    /// A surface point at `uv` in P, `h` above it, where the surface's slope is `grad`.
    pub fn push(&mut self, uv: Vector2<f64>, h: f64, grad: Vector2<f64>) {
        let b = self.bins.entry(key(&uv, BIN)).or_default();
        b.n += 1.0;
        b.uv += uv;
        b.h += h;
        b.grad += grad;
    }

    pub fn is_empty(&self) -> bool {
        self.bins.is_empty()
    }

    /// The measured points' bounding box in P and their range of heights: `(lo, hi)` of
    /// (u, v, h), `None` when there are none.
    pub fn extent(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut it = self.bins.values().map(|b| b.mean()).map(|(uv, h, _)| [uv.x, uv.y, h]);
        let first = it.next()?;
        Some(it.fold((first, first), |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        }))
    }

    /// The height field over the points' bounding box grown by `margin` (m).
    pub fn fit(&self, margin: f64) -> HeightField {
        let Some((lo, hi)) = self.extent() else {
            return HeightField::default();
        };
        let (x0, y0) = (lo[0] - margin, lo[1] - margin);
        let nx = ((hi[0] + margin - x0) / NODE).ceil() as usize + 1;
        let ny = ((hi[1] + margin - y0) / NODE).ceil() as usize + 1;
        let near = Grouped::new(self, SIGMA);
        let far = Grouped::new(self, SIGMA_FAR);
        let (mut h, mut measured) = (Vec::with_capacity(nx * ny), Vec::with_capacity(nx * ny));
        for iy in 0..ny {
            for ix in 0..nx {
                let p = Vector2::new(x0 + ix as f64 * NODE, y0 + iy as f64 * NODE);
                let v = near.fit(&p, SIGMA, 3.5, true);
                measured.push(v.is_some());
                h.push(v.or_else(|| far.fit(&p, SIGMA_FAR, 3.0, false)).unwrap_or(f64::NAN));
            }
        }
        HeightField { x0, y0, nx, ny, h, measured }
    }
}

/// The bins, looked up by cells of one width σ (a fit's neighbours are a few cells away).
struct Grouped<'a> {
    size: f64,
    cells: HashMap<(i64, i64), Vec<&'a Bin>>,
}

impl<'a> Grouped<'a> {
    fn new(s: &'a SurfaceEstimate, size: f64) -> Grouped<'a> {
        let mut cells: HashMap<(i64, i64), Vec<&Bin>> = HashMap::new();
        for b in s.bins.values() {
            cells.entry(key(&b.mean().0, size)).or_default().push(b);
        }
        Grouped { size, cells }
    }

    /// The quadratic moving-least-squares height at `p` from the bins within `reach` σ;
    /// `determined`: only where the bins determine the whole quadratic (not at the end of a
    /// single line, where the curvature across it is unknown).
    fn fit(&self, p: &Vector2<f64>, sigma: f64, reach: f64, determined: bool) -> Option<f64> {
        let (kx, ky) = key(p, self.size);
        let cells = (reach * sigma / self.size).ceil() as i64;
        let mut a = Matrix6::<f64>::zeros();
        let mut b = Vector6::<f64>::zeros();
        let mut total = 0.0;
        // Unknowns: h, σ·∂h/∂u, σ·∂h/∂v, σ²·(½∂²h/∂u², ∂²h/∂u∂v, ½∂²h/∂v²) at p (scaled by σ so
        // heights and slopes weigh alike).
        let mut add = |row: Vector6<f64>, rhs: f64, w: f64| {
            a += row * row.transpose() * w;
            b += row * (rhs * w);
        };
        for ix in kx - cells..=kx + cells {
            for iy in ky - cells..=ky + cells {
                for bin in self.cells.get(&(ix, iy)).into_iter().flatten() {
                    let (c, h, g) = bin.mean();
                    let d = (c - p) / sigma;
                    let r2 = d.norm_squared();
                    if r2 > reach * reach {
                        continue;
                    }
                    let w = (-r2 / 2.0).exp();
                    total += w;
                    add(Vector6::new(1.0, d.x, d.y, d.x * d.x, d.x * d.y, d.y * d.y), h, w);
                    add(Vector6::new(0.0, 1.0, 0.0, 2.0 * d.x, d.y, 0.0), sigma * g.x, w);
                    add(Vector6::new(0.0, 0.0, 1.0, 0.0, d.x, 2.0 * d.y), sigma * g.y, w);
                }
            }
        }
        if total < 1e-9 {
            return None;
        }
        // A ridge on the curvatures: where the data cannot tell one (a single line), it is taken
        // as zero rather than anything; extrapolating, a stronger one keeps a curvature the data
        // barely show from growing into centimetres at the rim.
        for k in 3..6 {
            a[(k, k)] += if determined { 1e-6 } else { 1e-2 } * total;
        }
        let ch = a.cholesky()?;
        if determined {
            // The variance of the fitted height against that of a plain weighted mean of the
            // bins: large where the bins leave the quadratic free (a line's end, its far side).
            let inflation = ch.solve(&Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0))[0] * total;
            if inflation.is_nan() || inflation > MAX_INFLATION {
                return None;
            }
        }
        Some(ch.solve(&b)[0]).filter(|h| h.is_finite())
    }
}

/// A height field over P on a regular grid of nodes ([`NODE`] apart), NaN where unknown.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeightField {
    pub x0: f64,
    pub y0: f64,
    pub nx: usize,
    pub ny: usize,
    pub h: Vec<f64>,
    /// Whether the node's height is fitted from measured points around it (not extrapolated
    /// beyond them with the wider width): the surface the run measured.
    pub measured: Vec<bool>,
}

impl HeightField {
    /// The height at `uv` (bilinear between the four nodes around it), `None` outside the
    /// field or next to a node without a height.
    pub fn height(&self, uv: &Vector2<f64>) -> Option<f64> {
        let fx = (uv.x - self.x0) / NODE;
        let fy = (uv.y - self.y0) / NODE;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
        if ix + 1 >= self.nx || iy + 1 >= self.ny {
            return None;
        }
        let (tx, ty) = (fx - ix as f64, fy - iy as f64);
        let at = |x: usize, y: usize| self.h[y * self.nx + x];
        let v = (1.0 - ty) * ((1.0 - tx) * at(ix, iy) + tx * at(ix + 1, iy))
            + ty * ((1.0 - tx) * at(ix, iy + 1) + tx * at(ix + 1, iy + 1));
        v.is_finite().then_some(v)
    }

    /// The node (i, j)'s position in P and height (NaN where unknown).
    pub fn node(&self, ix: usize, iy: usize) -> (Vector2<f64>, f64) {
        (Vector2::new(self.x0 + ix as f64 * NODE, self.y0 + iy as f64 * NODE), self.h[iy * self.nx + ix])
    }
}
