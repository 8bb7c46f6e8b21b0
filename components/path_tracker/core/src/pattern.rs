//! Planar patterns p(θ) in the plane P, parametrised by arc length θ ∈ [0, L] so that
//! |dp/dθ| = 1 everywhere (the paper's requirement for eq. 10).

use cabwipe_params::{positive, within};

/// Largest extent of a pattern in P (m): far beyond any arm's reach.
pub const MAX_SIZE: f64 = 5.0;
/// Smallest pitch, turn spacing or segment (m).
pub const MIN_FEATURE: f64 = 1e-3;
/// Longest pattern (m of arc length): 14 hours of wiping at 2 cm/s.
pub const MAX_LENGTH: f64 = 1000.0;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A pattern as the manifest gives it (`[path_tracker.pattern]`; written back by `cabwipe
/// report --rewipe`).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, Serialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PatternParams {
    /// Archimedean spiral about the plane's origin, from `inner_radius` out to `outer_radius`,
    /// `pitch` between turns, counter-clockwise.
    Spiral {
        /// Distance between turns (m).
        pitch: f64,
        /// Radius where the spiral ends (m).
        outer_radius: f64,
        /// Radius where it starts (m; default: at the origin).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        inner_radius: Option<f64>,
    },
    /// Raster scan: straight lines of length `width` along P's x axis, stacked along P's y axis
    /// `spacing` apart, joined by semicircular turns of diameter `spacing`, covering `height`.
    /// Centred on the plane's origin.
    Raster {
        /// Length of each line along P's x axis (m).
        width: f64,
        /// Extent covered along P's y axis (m).
        height: f64,
        /// Distance between lines (m), the diameter of the turns.
        spacing: f64,
    },
    /// Polyline through `points` (P coordinates, m) with corners rounded to `corner_radius`.
    Polyline {
        /// Corners in P (m), in the order wiped.
        points: Vec<[f64; 2]>,
        /// Radius of the arcs that round each corner (m).
        corner_radius: f64,
    },
}

impl PatternParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        match self {
            PatternParams::Spiral { pitch, outer_radius, inner_radius } => {
                within("pitch", *pitch, MIN_FEATURE, MAX_SIZE, "m")?;
                positive("outer_radius", *outer_radius)?;
                within("outer_radius", *outer_radius, MIN_FEATURE, MAX_SIZE, "m")?;
                let r0 = inner_radius.unwrap_or(0.0);
                if let Some(r) = inner_radius {
                    if !(*r >= 0.0 && r < outer_radius) {
                        return Err(("inner_radius", format!("must be in [0, outer_radius), got {r}")));
                    }
                }
                let length = std::f64::consts::PI * (outer_radius.powi(2) - r0 * r0) / pitch;
                if length > MAX_LENGTH {
                    return Err(("pitch", format!("the spiral would be {length:.0} m long (at most {MAX_LENGTH} m)")));
                }
            }
            PatternParams::Raster { width, height, spacing } => {
                within("width", *width, MIN_FEATURE, MAX_SIZE, "m")?;
                within("height", *height, MIN_FEATURE, MAX_SIZE, "m")?;
                within("spacing", *spacing, MIN_FEATURE, MAX_SIZE, "m")?;
                if spacing > height {
                    return Err(("spacing", format!("{spacing} is larger than height {height}: only one line")));
                }
                let length = (height / spacing + 1.0) * (width + spacing * std::f64::consts::FRAC_PI_2);
                if length > MAX_LENGTH {
                    return Err((
                        "spacing",
                        format!("the raster would be {length:.0} m long (at most {MAX_LENGTH} m)"),
                    ));
                }
            }
            PatternParams::Polyline { points, corner_radius } => {
                if points.len() < 2 {
                    return Err(("points", "needs at least 2 points".into()));
                }
                if !points.iter().flatten().all(|v| v.is_finite() && v.abs() <= MAX_SIZE) {
                    return Err(("points", format!("coordinates must be finite and within ±{MAX_SIZE} m")));
                }
                if points.len() > 10_000 {
                    return Err(("points", format!("{} points; at most 10000", points.len())));
                }
                if !(*corner_radius >= 0.0 && *corner_radius <= MAX_SIZE) {
                    return Err(("corner_radius", format!("must be zero or positive, got {corner_radius}")));
                }
                if points.windows(2).any(|w| (Vector2::from(w[1]) - Vector2::from(w[0])).norm() < 1e-9) {
                    return Err(("points", "two consecutive points coincide".into()));
                }
                Pattern::build(self).map_err(|e| ("corner_radius", e))?;
            }
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment {
    Line {
        a: Vector2<f64>,
        dir: Vector2<f64>,
        len: f64,
    },
    /// Arc about `c` of radius `r`, from angle `a0`, sweeping `sweep` (signed, rad).
    Arc {
        c: Vector2<f64>,
        r: f64,
        a0: f64,
        sweep: f64,
    },
}

impl Segment {
    fn len(&self) -> f64 {
        match *self {
            Segment::Line { len, .. } => len,
            Segment::Arc { r, sweep, .. } => r * sweep.abs(),
        }
    }
    fn eval(&self, s: f64) -> (Vector2<f64>, Vector2<f64>) {
        match *self {
            Segment::Line { a, dir, .. } => (a + dir * s, dir),
            Segment::Arc { c, r, a0, sweep } => {
                let sign = sweep.signum();
                let a = a0 + sign * s / r;
                let (sa, ca) = a.sin_cos();
                (c + Vector2::new(ca, sa) * r, Vector2::new(-sa, ca) * sign)
            }
        }
    }
}

/// Archimedean spiral r = b·φ, b = pitch / 2π, between two radii.
#[derive(Debug, Clone, PartialEq)]
pub struct Spiral {
    b: f64,
    phi0: f64,
    phi1: f64,
    s0: f64,
    len: f64,
}

impl Spiral {
    fn new(pitch: f64, inner: f64, outer: f64) -> Self {
        let b = pitch / (2.0 * PI);
        let (phi0, phi1) = (inner / b, outer / b);
        let s0 = Self::arc(b, phi0);
        Spiral { b, phi0, phi1, s0, len: Self::arc(b, phi1) - s0 }
    }
    /// Arc length from φ = 0: ∫ b √(1 + φ²) dφ = (b/2) (φ√(1+φ²) + asinh φ).
    fn arc(b: f64, phi: f64) -> f64 {
        0.5 * b * (phi * (1.0 + phi * phi).sqrt() + phi.asinh())
    }
    fn phi_at(&self, s: f64) -> f64 {
        // Newton on arc(φ) = s0 + s; arc is convex and increasing, so this converges from any
        // start at or above the root; start from the upper bound of the monotone bracket.
        let target = self.s0 + s;
        let mut phi = (2.0 * target / self.b).sqrt().max(self.phi0).min(self.phi1 * 1.5 + 1.0);
        for _ in 0..50 {
            let f = Self::arc(self.b, phi) - target;
            let df = self.b * (1.0 + phi * phi).sqrt();
            let step = f / df;
            phi -= step;
            if step.abs() < 1e-15 * (1.0 + phi.abs()) {
                break;
            }
        }
        phi
    }
    fn eval(&self, s: f64) -> (Vector2<f64>, Vector2<f64>) {
        let phi = self.phi_at(s);
        let r = self.b * phi;
        let (sp, cp) = phi.sin_cos();
        let d = Vector2::new(self.b * cp - r * sp, self.b * sp + r * cp);
        (Vector2::new(r * cp, r * sp), d / d.norm())
    }
}

/// A pattern ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub enum Pattern {
    Spiral(Spiral),
    Segments { segs: Vec<Segment>, starts: Vec<f64>, len: f64, min_feature: f64 },
}

impl Pattern {
    /// Builds the pattern; errors (as text) only for geometry that cannot be built, such as a
    /// polyline corner radius too large for its segments.
    pub fn build(p: &PatternParams) -> Result<Pattern, String> {
        match p {
            PatternParams::Spiral { pitch, outer_radius, inner_radius } => {
                Ok(Pattern::Spiral(Spiral::new(*pitch, inner_radius.unwrap_or(pitch / 2.0), *outer_radius)))
            }
            PatternParams::Raster { width, height, spacing } => {
                let n = (height / spacing + 1e-9).floor() as usize + 1;
                let (x0, x1) = (-width / 2.0, width / 2.0);
                let y0 = -((n - 1) as f64) * spacing / 2.0;
                let r = spacing / 2.0;
                let mut segs = Vec::new();
                for k in 0..n {
                    let y = y0 + k as f64 * spacing;
                    let fwd = k % 2 == 0;
                    let (xa, dir) = if fwd { (x0, 1.0) } else { (x1, -1.0) };
                    segs.push(Segment::Line { a: Vector2::new(xa, y), dir: Vector2::new(dir, 0.0), len: *width });
                    if k + 1 < n {
                        // Semicircle at the end of the line, turning towards +y.
                        let xe = if fwd { x1 } else { x0 };
                        let c = Vector2::new(xe, y + r);
                        let (a0, sweep) = if fwd { (-PI / 2.0, PI) } else { (-PI / 2.0, -PI) };
                        segs.push(Segment::Arc { c, r, a0, sweep });
                    }
                }
                Ok(Self::from_segments(segs, spacing.min(*width)))
            }
            PatternParams::Polyline { points, corner_radius } => {
                let pts: Vec<Vector2<f64>> = points.iter().map(|p| Vector2::from(*p)).collect();
                let mut segs = Vec::new();
                let mut cur = pts[0];
                let mut min_feature = f64::INFINITY;
                for i in 1..pts.len() {
                    let d_in = (pts[i] - pts[i - 1]).normalize();
                    let seg_len = (pts[i] - pts[i - 1]).norm();
                    min_feature = min_feature.min(seg_len);
                    if i + 1 == pts.len() {
                        let len = (pts[i] - cur).norm();
                        if len > 1e-12 {
                            segs.push(Segment::Line { a: cur, dir: d_in, len });
                        }
                        break;
                    }
                    let d_out = (pts[i + 1] - pts[i]).normalize();
                    let cross = d_in.x * d_out.y - d_in.y * d_out.x;
                    let turn = cross.atan2(d_in.dot(&d_out));
                    if turn.abs() < 1e-9 || *corner_radius == 0.0 {
                        if turn.abs() > 1e-9 {
                            return Err(format!(
                                "corner at point {} is sharp: a corner_radius > 0 is needed for a well-defined dp/dθ",
                                i + 1
                            ));
                        }
                        continue;
                    }
                    if turn.abs() > PI - 1e-6 {
                        return Err(format!("the polyline reverses at point {}", i + 1));
                    }
                    let t = corner_radius * (turn.abs() / 2.0).tan();
                    let start = pts[i] - d_in * t;
                    let avail_in = (start - cur).dot(&d_in);
                    let next_len = (pts[i + 1] - pts[i]).norm();
                    let out_need = if i + 2 == pts.len() { t } else { t * 1.0 };
                    if avail_in < -1e-12 || out_need > next_len + 1e-12 {
                        return Err(format!(
                            "corner_radius {corner_radius} is too large for the corner at point {}",
                            i + 1
                        ));
                    }
                    if avail_in > 1e-12 {
                        segs.push(Segment::Line { a: cur, dir: d_in, len: avail_in });
                    }
                    let normal = Vector2::new(-d_in.y, d_in.x) * turn.signum();
                    let c = start + normal * *corner_radius;
                    let a0 = (start.y - c.y).atan2(start.x - c.x);
                    segs.push(Segment::Arc { c, r: *corner_radius, a0, sweep: turn });
                    cur = pts[i] + d_out * t;
                    min_feature = min_feature.min(*corner_radius * 2.0);
                }
                Ok(Self::from_segments(segs, min_feature))
            }
        }
    }

    fn from_segments(segs: Vec<Segment>, min_feature: f64) -> Pattern {
        let mut starts = Vec::with_capacity(segs.len());
        let mut acc = 0.0;
        for s in &segs {
            starts.push(acc);
            acc += s.len();
        }
        Pattern::Segments { segs, starts, len: acc, min_feature }
    }

    /// Total arc length L (m).
    pub fn length(&self) -> f64 {
        match self {
            Pattern::Spiral(s) => s.len,
            Pattern::Segments { len, .. } => *len,
        }
    }

    /// The smallest geometric feature (raster spacing, spiral pitch, corner diameter): the
    /// closest-point search window is kept well below it so it never jumps to a neighbouring
    /// line.
    pub fn min_feature(&self) -> f64 {
        match self {
            Pattern::Spiral(s) => s.b * 2.0 * PI,
            Pattern::Segments { min_feature, .. } => *min_feature,
        }
    }

    /// p(θ) and dp/dθ (unit) at arc length θ, clamped to [0, L].
    pub fn eval(&self, theta: f64) -> (Vector2<f64>, Vector2<f64>) {
        let th = theta.clamp(0.0, self.length());
        match self {
            Pattern::Spiral(s) => s.eval(th),
            Pattern::Segments { segs, starts, .. } => {
                let i = match starts.binary_search_by(|s| s.partial_cmp(&th).unwrap_or(std::cmp::Ordering::Less)) {
                    Ok(i) => i,
                    Err(i) => i.saturating_sub(1),
                };
                segs[i].eval(th - starts[i])
            }
        }
    }

    pub fn point(&self, theta: f64) -> Vector2<f64> {
        self.eval(theta).0
    }

    /// Local closest-point search (eq. 12) within `[θ_prev − back, θ_prev + ahead]`: dense
    /// sampling to find the basin, then golden-section refinement. Never looks outside the window,
    /// so it follows the path locally instead of jumping to a neighbouring raster line.
    pub fn closest_local(&self, x: &Vector2<f64>, theta_prev: f64, back: f64, ahead: f64) -> f64 {
        let lo = (theta_prev - back).max(0.0);
        let hi = (theta_prev + ahead).min(self.length());
        if hi <= lo {
            return lo;
        }
        let step = (self.min_feature() / 40.0).clamp(1e-4, 2e-3);
        let n = ((hi - lo) / step).ceil().max(2.0) as usize;
        let h = (hi - lo) / n as f64;
        let d2 = |t: f64| (self.point(t) - x).norm_squared();
        let (mut best_t, mut best) = (lo, f64::INFINITY);
        for k in 0..=n {
            let t = lo + h * k as f64;
            let d = d2(t);
            if d < best {
                best = d;
                best_t = t;
            }
        }
        // Golden-section on the bracketing interval.
        let (mut a, mut b) = ((best_t - h).max(lo), (best_t + h).min(hi));
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let mut c = b - g * (b - a);
        let mut d = a + g * (b - a);
        let (mut fc, mut fd) = (d2(c), d2(d));
        for _ in 0..60 {
            if (b - a) < 1e-10 {
                break;
            }
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = d2(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = d2(d);
            }
        }
        let t = 0.5 * (a + b);
        if d2(t) <= best {
            t
        } else {
            best_t
        }
    }

    /// The area the pattern is meant to wipe, in P: the raster's rectangle from the first to
    /// the last line, the spiral's disk, or (polyline) a band around the path itself.
    pub fn planned_area(&self) -> PlannedArea {
        match self {
            Pattern::Spiral(s) => PlannedArea::Disk { radius: s.b * s.phi1 },
            Pattern::Segments { segs, .. } if self.is_raster() => {
                let (p0, _) = self.eval(0.0);
                let (p1, _) = self.eval(self.length());
                let w = match segs[0] {
                    Segment::Line { len, .. } => len,
                    Segment::Arc { .. } => 0.0,
                };
                PlannedArea::Rect { x0: -w / 2.0, x1: w / 2.0, y0: p0.y.min(p1.y), y1: p0.y.max(p1.y) }
            }
            Pattern::Segments { .. } => PlannedArea::Band,
        }
    }

    fn is_raster(&self) -> bool {
        match self {
            Pattern::Segments { segs, .. } => {
                segs.len() >= 3
                    && segs.iter().step_by(2).all(|s| matches!(s, Segment::Line { dir, .. } if dir.y == 0.0))
                    && segs
                        .iter()
                        .skip(1)
                        .step_by(2)
                        .all(|s| matches!(s, Segment::Arc { sweep, .. } if (sweep.abs() - PI).abs() < 1e-12))
            }
            Pattern::Spiral(_) => false,
        }
    }
}

/// See [`Pattern::planned_area`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlannedArea {
    Disk {
        radius: f64,
    },
    Rect {
        x0: f64,
        x1: f64,
        y0: f64,
        y1: f64,
    },
    /// The band swept by the pad along the reference path.
    Band,
}

impl PlannedArea {
    /// Membership test (`None` for a band, which is computed by sweeping the reference path).
    pub fn contains(&self, x: &Vector2<f64>) -> Option<bool> {
        match *self {
            PlannedArea::Disk { radius } => Some(x.norm() <= radius),
            PlannedArea::Rect { x0, x1, y0, y1 } => Some(x.x >= x0 && x.x <= x1 && x.y >= y0 && x.y <= y1),
            PlannedArea::Band => None,
        }
    }
}
