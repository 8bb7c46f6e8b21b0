//! One cycle's geometry: where the surface is under the pad, and which of the pad's face points
//! press into it — the plant's own contact model (each face point a spring of k / N along the
//! normal) run backwards from the measured force.

use crate::surface::HeightField;
use crate::{Frame, Pad, Sample};
use nalgebra::{Vector2, Vector3};

/// A point of the surface in P: where, how high, and its slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    pub uv: Vector2<f64>,
    pub h: f64,
    pub grad: Vector2<f64>,
}

/// The surface point under the pad's centre if its compression were even: the uncompressed
/// face less |f_z| / k along S z, the tool axis as the normal. `None` where the surface is too
/// steep for a height field over P.
pub fn even_point(s: &Sample, pad: &Pad, frame: &Frame) -> Option<SurfacePoint> {
    let z = s.rotation * Vector3::z();
    let (grad, _) = frame.slope(&-z)?;
    let c = s.position_g + z * (pad.face_offset - s.pressing() / pad.stiffness);
    let (uv, h) = frame.to_p(&c);
    Some(SurfacePoint { uv, h, grad })
}

/// The pad's footprint on the surface `first` (the first pass's estimate): the surface is that
/// estimate moved along P's normal by the one offset at which the face points pressing into it
/// carry the measured force. Pushes the pressing points' positions in P onto `points` and
/// returns the surface point under the pad's centre on the moved surface.
pub fn footprint(
    s: &Sample,
    pad: &Pad,
    frame: &Frame,
    first: &HeightField,
    points: &mut Vec<Vector2<f64>>,
) -> Option<SurfacePoint> {
    let even = even_point(s, pad, frame)?;
    let z = s.rotation * Vector3::z();
    let (_, cos) = frame.slope(&-z)?;
    let height = |uv: &Vector2<f64>| first.height(uv).unwrap_or_else(|| even.h + even.grad.dot(&(uv - even.uv)));
    // Each face point's gap to the first surface along P's normal (positive: it presses in).
    let face: Vec<(Vector2<f64>, f64)> = pad
        .layout
        .iter()
        .map(|&(x, y)| {
            let (uv, w) = frame.to_p(&(s.position_g + s.rotation * Vector3::new(x, y, pad.face_offset)));
            (uv, height(&uv) - w)
        })
        .collect();
    let t = offset(face.iter().map(|f| f.1).collect(), s.pressing() * face.len() as f64 / (pad.stiffness * cos))?;
    points.extend(face.iter().filter(|f| f.1 + t > 0.0).map(|f| f.0));
    let (uv0, _) = frame.to_p(&(s.position_g + z * pad.face_offset));
    Some(SurfacePoint { uv: uv0, h: height(&uv0) + t, grad: even.grad })
}

/// The footprint of a cycle pressing too lightly to count as touching ([`Sample::touching`])
/// while wiping: the face points within the compression that threshold stands for
/// (`CONTACT_SHARE`·|set-point| / k) of the surface `field` — the pad skimming the surface with
/// next to no force, as over a patch where the contact gave way, not lifted off it. Pushes those
/// points' positions in P onto `points`; none where the field does not reach or the surface is
/// too steep.
pub fn light(s: &Sample, pad: &Pad, frame: &Frame, field: &HeightField, points: &mut Vec<Vector2<f64>>) {
    let z = s.rotation * Vector3::z();
    if frame.slope(&-z).is_none() {
        return;
    }
    let reach = crate::CONTACT_SHARE * s.set_point.abs() / pad.stiffness;
    for &(x, y) in &pad.layout {
        let (uv, w) = frame.to_p(&(s.position_g + s.rotation * Vector3::new(x, y, pad.face_offset)));
        if field.height(&uv).is_some_and(|h| h - w > -reach) {
            points.push(uv);
        }
    }
}

/// The offset t with Σ max(0, gapᵢ + t) = `total` (> 0): the deepest points press first.
fn offset(mut gaps: Vec<f64>, total: f64) -> Option<f64> {
    if total.is_nan() || total <= 0.0 || gaps.is_empty() {
        return None;
    }
    gaps.sort_by(|a, b| b.total_cmp(a));
    let mut sum = 0.0;
    for m in 1..=gaps.len() {
        sum += gaps[m - 1];
        let t = (total - sum) / m as f64;
        if gaps[m - 1] + t > 0.0 && (m == gaps.len() || gaps[m] + t <= 0.0) {
            return Some(t);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    #[test]
    fn offset_carries_the_total_on_the_points_that_press() {
        // Gaps 3, 1, −2: with t = 1 the first two press by 4 and 2 (total 6); the third not.
        let t = super::offset(vec![1.0, -2.0, 3.0], 6.0).unwrap();
        assert!((t - 1.0).abs() < 1e-12);
        // A total only the deepest point can carry alone.
        assert!((super::offset(vec![1.0, -2.0, 3.0], 1.0).unwrap() + 2.0).abs() < 1e-12);
        assert!(super::offset(vec![0.0; 3], 0.0).is_none());
    }
}
