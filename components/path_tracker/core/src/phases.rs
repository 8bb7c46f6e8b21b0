//! The tracker's phases, one method each: approach, paused (force limit), wiping (eq. 10–15)
//! and retract, over one contact state as the tracker reads it.

use super::*;

impl PathTracker {
    /// The contact state in the terms every phase uses.
    pub(super) fn read(&self, c: &ContactState) -> Reading {
        let p_s = Vector3::from(c.position_g);
        let [qx, qy, qz, qw] = c.orientation_g;
        let r_gs = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz));
        Reading {
            p_s,
            sx: r_gs * Vector3::x(),
            sy: r_gs * Vector3::y(),
            x: self.plane.project(&p_s),
            fz: c.wrench_s[2],
            tared: c.flags & CONTACT_FLAG_TARED != 0,
            now: c.header.source_stamp_ns,
            axis: r_gs * Vector3::z(),
        }
    }

    /// Approach: hold still while the sensor is tared, move over the pattern's start, descend
    /// along the tool axis until contact has settled; then wipe from the closest θ.
    pub(super) fn approach(&mut self, r: &Reading, c: &mut Command) {
        let start = *self.approach_start.get_or_insert(r.p_s);
        self.approach_axis.get_or_insert(r.axis);
        if r.tared && r.fz <= self.p.contact_force {
            self.contact_count += 1;
        } else {
            self.contact_count = 0;
            self.settled_from = None;
        }
        let settling = self.contact_count >= self.p.contact_samples
            && r.now.saturating_sub(*self.settled_from.get_or_insert(r.now)) as f64 * 1e-9 < self.p.settle_s;
        if settling {
            // On the spot, force-controlled along z and in tilt (the IK's wiping selection).
            c.selection = WIPING_SELECTION;
        } else if self.contact_count >= self.p.contact_samples {
            self.phase = PHASE_WIPING;
            self.theta = self.pattern.closest_local(&r.x, 0.0, 0.0, self.window);
            self.last_contact_ns = r.now;
        } else if (r.p_s - start).norm() > self.p.approach_max_travel {
            self.fault = FAULT_NO_SURFACE;
            self.phase = PHASE_ABORTED;
        } else if r.tared {
            // First move over the pattern's start (in P, at the transfer speed), then
            // advance along the tool axis, still steering towards the start.
            let p0 = self.pattern.point(0.0);
            let offset = p0 - r.x;
            if !self.descending && offset.norm() <= self.p.start_tolerance {
                self.descending = true;
            }
            let (speed, vz) = if self.descending {
                (self.p.approach_speed, self.p.approach_speed)
            } else {
                (self.p.transfer_speed, 0.0)
            };
            let mut v = offset * self.p.kp.max(1.0);
            if v.norm() > speed {
                v *= speed / v.norm();
            }
            let ab = lift_to_tangent_plane(&self.plane, &r.sx, &r.sy, &v);
            c.twist = [ab.x, ab.y, vz, 0.0, 0.0, 0.0];
        }
        // Not yet tared: hold still while the sensor bias is estimated.
    }

    /// Force limit: back off along the tool axis until the force is back in range, then carry
    /// on wiping from the same θ̂.
    pub(super) fn paused(&mut self, r: &Reading, c: &mut Command) {
        if -r.fz <= self.p.resume_force {
            self.phase = PHASE_WIPING;
        } else {
            c.twist = [0.0, 0.0, -self.p.retract_speed, 0.0, 0.0, 0.0];
            self.last_contact_ns = r.now;
        }
    }

    /// Wiping (eq. 10–15), with the safety faults checked first.
    pub(super) fn wiping(&mut self, r: &Reading, c: &mut Command) {
        self.theta = self.pattern.closest_local(&r.x, self.theta, self.window, self.window);
        let (p_hat, tangent) = self.pattern.eval(self.theta);
        c.closest = p_hat;
        if r.fz <= 0.25 * self.p.contact_force {
            self.last_contact_ns = r.now;
        }
        let tilt = self.approach_axis.map_or(0.0, |a| a.dot(&r.axis).clamp(-1.0, 1.0).acos().to_degrees());
        let (mark, since) = *self.progress.get_or_insert((self.theta, r.now));
        if self.theta >= mark + self.p.stall_distance {
            self.progress = Some((self.theta, r.now));
        }
        let stalled = self.progress.is_some_and(|(m, t)| m == mark && t == since)
            && r.now.saturating_sub(since) as f64 * 1e-9 > self.p.stall_timeout_s;
        if stalled {
            self.abort(FAULT_STALLED);
        } else if -r.fz > self.p.max_force {
            self.phase = PHASE_PAUSED;
            self.pauses += 1;
            c.twist = [0.0, 0.0, -self.p.retract_speed, 0.0, 0.0, 0.0];
        } else if (r.x - p_hat).norm() > self.p.max_tracking_error {
            self.abort(FAULT_TRACKING_ERROR);
        } else if r.now.saturating_sub(self.last_contact_ns) as f64 * 1e-9 > self.p.contact_loss_timeout_s {
            self.abort(FAULT_CONTACT_LOST);
        } else if tilt > self.p.max_tilt_deg {
            self.abort(FAULT_TILT);
        } else if self.theta >= self.pattern.length() - self.p.end_tolerance {
            self.phase = PHASE_RETRACT;
        } else {
            let v_p = tangent * self.p.kd + (p_hat - r.x) * self.p.kp;
            let ab = lift_to_tangent_plane(&self.plane, &r.sx, &r.sy, &v_p);
            let n = ab.norm();
            let ab = if n > 1e-12 { ab * (self.p.cv / n) } else { Vector2::zeros() };
            let wz = self.heading_rate(&r.sx, &r.sy);
            c.twist = [ab.x, ab.y, 0.0, 0.0, 0.0, wz];
            c.selection = WIPING_SELECTION;
        }
    }

    /// Retract along the tool axis, then done (or aborted, with the fault kept).
    pub(super) fn retract(&mut self, r: &Reading, c: &mut Command) {
        let start = *self.retract_start.get_or_insert(r.p_s);
        if (r.p_s - start).norm() >= self.p.retract_distance {
            self.phase = if self.fault != 0 { PHASE_ABORTED } else { PHASE_DONE };
        } else {
            c.twist = [0.0, 0.0, -self.p.retract_speed, 0.0, 0.0, 0.0];
        }
    }
}

/// One contact state as the tracker reads it: the contact point in G and on P, S's axes in G,
/// the normal force, whether the sensor is tared, the sample's time.
pub(super) struct Reading {
    pub(super) p_s: Vector3<f64>,
    pub(super) sx: Vector3<f64>,
    pub(super) sy: Vector3<f64>,
    pub(super) x: Vector2<f64>,
    pub(super) fz: f64,
    pub(super) tared: bool,
    pub(super) now: u64,
    pub(super) axis: Vector3<f64>,
}

/// What the phases ask of the arm this step, and the pattern point the error is measured to.
pub(super) struct Command {
    pub(super) twist: [f64; 6],
    pub(super) selection: [f64; 6],
    pub(super) closest: Vector2<f64>,
}
