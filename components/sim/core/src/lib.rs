//! The simulated plant used when no robot is attached: the arm from its URDF behind joint
//! velocity servos, the F/T sensor and the tool with its compliant pad, and a surface the
//! controller knows nothing about. Only the `sim` backends of `sensor` and `actuator_bridge` talk
//! to it; the controller stages never read its ground truth ([`Truth`]).
//!
//! - **Servos**: first-order lag `τ q̈ = q̇_cmd − q̇` (integrated exactly per step), clamped to the
//!   URDF velocity limits; hard position stops at the URDF limits, each hit counted.
//! - **Pad**: a disk of `radius` on the tool, `thickness` deep, its face sampled by `points`
//!   points (sunflower pattern, equal areas). Each point is a spring–damper column against the
//!   surface (a Winkler foundation) with regularised Coulomb friction, so a tilted pad produces a
//!   restoring torque about the contact point and a moving pad drags. A column compressed past
//!   the pad's thickness bottoms out on the rigid holder (100× stiffer).
//! - **Sensor truth**: the wrench the contact and the tool's weight exert at F, in F. Bias and
//!   noise are the sensor stage's business (its `sim` backend).
//! - Integrated at `physics_rate_hz` (1 kHz or finer) whatever the control rate.

pub mod effects;
mod params;
pub mod profile;
pub mod surface;

pub use params::{PadParams, SimParams};

use cabwipe_interfaces::{Header, JointState, RawWrench, MAX_JOINTS};
use cabwipe_kinematics::tool::ToolParams;
use cabwipe_kinematics::{Chain, ChainWorkspace, JointLimits};
use nalgebra::{Isometry3, Point3, Vector3};
use surface::Surface;

/// Ground truth only a simulation knows, updated every physics step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Truth {
    /// Sum of the normal contact forces (N).
    pub normal_force: f64,
    /// Centre of pressure on the surface, in G (zero when out of contact).
    pub contact_point: Vector3<f64>,
    /// Outward surface normal at the centre of pressure (or below the pad's centre), in G.
    pub surface_normal: Vector3<f64>,
    /// Tool axis (S z) in G.
    pub tool_axis: Vector3<f64>,
    /// Pad sample points in contact.
    pub points_in_contact: u32,
    /// Physics steps in which a joint reached a hard position stop.
    pub limit_hits: u64,
    /// Largest |q̇| / limit seen (1.0 = at the limit).
    pub max_velocity_ratio: f64,
    /// Times the robot's own watchdog stopped the servos for want of set-points.
    pub robot_watchdog_stops: u64,
}

impl Truth {
    /// Angle between the tool axis and the inward surface normal (rad).
    pub fn alignment_error(&self) -> f64 {
        (-self.tool_axis.dot(&self.surface_normal)).clamp(-1.0, 1.0).acos()
    }
}

/// The plant.
#[derive(Debug, Clone)]
pub struct Plant {
    chain: Chain,
    ws: ChainWorkspace,
    limits: Vec<JointLimits>,
    n_t_s: Isometry3<f64>,
    n_t_f: Isometry3<f64>,
    tool: ToolParams,
    gravity: Vector3<f64>,
    surface: Surface,
    pad: PadParams,
    /// Sample points' (x, y) on the face, in S.
    samples: Vec<(f64, f64)>,
    prev_face: Vec<Point3<f64>>,
    prev_pen: Vec<f64>,
    contact_points: Vec<Point3<f64>>,
    first_step: bool,
    q: Vec<f64>,
    qdot: Vec<f64>,
    qdot_cmd: Vec<f64>,
    t_ns: u64,
    dt_ns: u64,
    dt: f64,
    servo_alpha: f64,
    command_timeout_ns: u64,
    last_command_ns: u64,
    wrench_f: [f64; 6],
    truth: Truth,
    seq: u64,
    real: Real,
}

/// The realistic plant's state (all of it idle with the `ideal` profile).
#[derive(Debug, Clone)]
struct Real {
    effects: profile::Effects,
    /// Series-elastic joints: the motors' (θ, θ̇); `q`, `qdot` are then the links'.
    elastic: Option<Vec<effects::ElasticJoint>>,
    theta: Vec<f64>,
    theta_dot: Vec<f64>,
    /// The contact's torque on each joint (from the last contact computation).
    tau_ext: Vec<f64>,
    jac: nalgebra::Matrix6xX<f64>,
    encoder: Option<effects::Encoder>,
    path: Option<effects::CommandPath>,
    target: Vec<f64>,
    ft: Option<effects::FtSensor>,
    sensed: [f64; 6],
    relax: Vec<effects::Relaxing>,
}

impl Real {
    fn new(e: profile::Effects, chain: &Chain, q0: &[f64], points: usize, seed: u64) -> Real {
        let n = q0.len();
        let elastic = e.joints.as_ref().map(|j| {
            j.iter()
                .map(|&(stiffness, damping, inertia)| effects::ElasticJoint { stiffness, damping, inertia })
                .collect()
        });
        let encoder = (e.encoder_resolution > 0.0 || e.encoder_noise > 0.0)
            .then(|| effects::Encoder::new(e.encoder_resolution, e.encoder_noise, seed));
        let path = (e.delay_s > 0.0 || e.servo_rate_hz > 0.0)
            .then(|| effects::CommandPath::new(n, e.delay_s, e.servo_rate_hz, e.jitter_s, seed));
        let moving = e.ft_bandwidth_hz > 0.0 || e.ft_drift_walk > 0.0 || e.ft_drift_rate.iter().any(|r| *r != 0.0);
        let ft = moving.then(|| effects::FtSensor::new(e.ft_bandwidth_hz, e.ft_drift_rate, e.ft_drift_walk, seed));
        Real {
            elastic,
            theta: q0.to_vec(),
            theta_dot: vec![0.0; n],
            tau_ext: vec![0.0; n],
            jac: chain.jacobian_buffer(),
            encoder,
            path,
            target: vec![0.0; n],
            ft,
            sensed: [0.0; 6],
            relax: vec![effects::Relaxing::default(); points],
            effects: e,
        }
    }
}

impl Plant {
    pub fn new(chain: Chain, tool: &ToolParams, p: &SimParams, q0: &[f64]) -> Result<Plant, String> {
        let n = chain.dof();
        if q0.len() != n {
            return Err(format!("q0 has {} values, the chain {n} joints", q0.len()));
        }
        let limits: Vec<JointLimits> = chain.limits().copied().collect();
        for (i, (q, l)) in q0.iter().zip(limits.iter()).enumerate() {
            if *q < l.lower || *q > l.upper {
                return Err(format!("q0[{i}] = {q} is outside the joint limits [{}, {}]", l.lower, l.upper));
            }
        }
        let dt_ns = (1e9 / p.physics_rate_hz).round() as u64;
        let dt = dt_ns as f64 * 1e-9;
        let np = p.pad.points as usize;
        let samples = p.pad.layout();
        let mut tool = tool.clone();
        if let Some(m) = p.tool.mass {
            tool.mass = m;
        }
        if let Some(c) = p.tool.com {
            tool.com = c;
        }
        let effects = p.effects(n).map_err(|(f, why)| format!("sim.{f}: {why}"))?;
        let real = Real::new(effects, &chain, q0, np, 1);
        let mut plant = Plant {
            ws: chain.workspace(),
            chain,
            limits,
            n_t_s: tool.n_t_s(),
            n_t_f: tool.n_t_f(),
            tool,
            gravity: Vector3::from(p.gravity),
            surface: p.surface(),
            pad: p.pad.clone(),
            samples,
            prev_face: vec![Point3::origin(); np],
            prev_pen: vec![0.0; np],
            contact_points: Vec::with_capacity(np),
            first_step: true,
            q: q0.to_vec(),
            qdot: vec![0.0; n],
            qdot_cmd: vec![0.0; n],
            t_ns: 0,
            dt_ns,
            dt,
            servo_alpha: 1.0 - (-dt / p.servo_time_constant).exp(),
            command_timeout_ns: (p.command_timeout_s * 1e9) as u64,
            last_command_ns: 0,
            wrench_f: [0.0; 6],
            truth: Truth::default(),
            seq: 0,
            real,
        };
        plant.contact();
        plant.real.sensed = plant.wrench_f;
        Ok(plant)
    }

    /// The same plant with its realistic effects' noise drawn from `seed` (encoders, servo
    /// jitter, sensor drift); the ideal plant has none.
    pub fn seeded(mut self, seed: u64) -> Plant {
        let e = self.real.effects.clone();
        self.real = Real::new(e, &self.chain, &self.q, self.samples.len(), seed);
        self.contact();
        self.real.sensed = self.wrench_f;
        self
    }

    pub fn dof(&self) -> usize {
        self.chain.dof()
    }
    pub fn time_ns(&self) -> u64 {
        self.t_ns
    }
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    pub fn truth(&self) -> &Truth {
        &self.truth
    }
    pub fn surface(&self) -> &Surface {
        &self.surface
    }
    /// Where the pad's sample points touch the surface now (G): the true footprint.
    pub fn contact_points(&self) -> &[Point3<f64>] {
        &self.contact_points
    }
    /// Spacing of the pad's sample points (m): each stands for a patch about this wide.
    pub fn sample_spacing(&self) -> f64 {
        self.pad.sample_spacing()
    }

    /// The servos' own command timeout (s; `None`: off) — for a host whose emulated robot
    /// controller keeps its own (the emulated Baxter's 0.2 s).
    pub fn set_command_timeout(&mut self, s: Option<f64>) {
        self.command_timeout_ns = s.map_or(u64::MAX, |s| (s * 1e9) as u64);
    }

    /// New servo set-points (chain order); missing or non-finite entries stop that joint.
    pub fn set_command(&mut self, v: &[f64]) {
        self.last_command_ns = self.t_ns;
        for (i, c) in self.qdot_cmd.iter_mut().enumerate() {
            *c = v.get(i).copied().filter(|x| x.is_finite()).unwrap_or(0.0);
        }
        if let Some(p) = &mut self.real.path {
            p.send(self.t_ns, &self.qdot_cmd);
        }
    }

    /// Integrates until `t_ns` (in whole physics steps).
    pub fn advance_to(&mut self, t_ns: u64) {
        while self.t_ns + self.dt_ns <= t_ns {
            self.physics_step();
        }
    }

    fn physics_step(&mut self) {
        if self.t_ns.saturating_sub(self.last_command_ns) > self.command_timeout_ns
            && self.qdot_cmd.iter().any(|v| *v != 0.0)
        {
            self.qdot_cmd.iter_mut().for_each(|v| *v = 0.0);
            if let Some(p) = &mut self.real.path {
                p.stop();
            }
            self.truth.robot_watchdog_stops += 1;
        }
        // What the servos hold now: the command itself, or what the command path delivered.
        match &mut self.real.path {
            Some(p) => self.real.target.copy_from_slice(p.at(self.t_ns)),
            None => self.real.target.copy_from_slice(&self.qdot_cmd),
        }
        let max_dv = self.real.effects.max_acceleration * self.dt;
        for i in 0..self.q.len() {
            let l = self.limits[i];
            let elastic = self.real.elastic.as_ref().map(|e| e[i]);
            // The motor: the joint itself on a rigid arm, the spring's motor side on an SEA.
            let (m, md) = match elastic {
                None => (&mut self.q[i], &mut self.qdot[i]),
                Some(_) => (&mut self.real.theta[i], &mut self.real.theta_dot[i]),
            };
            let mut dv = (self.real.target[i] - *md) * self.servo_alpha;
            if max_dv > 0.0 {
                dv = dv.clamp(-max_dv, max_dv);
            }
            *md += dv;
            *md = md.clamp(-l.velocity, l.velocity);
            if l.velocity.is_finite() {
                self.truth.max_velocity_ratio = self.truth.max_velocity_ratio.max(md.abs() / l.velocity);
            }
            let next = *m + *md * self.dt;
            if next > l.upper || next < l.lower {
                self.truth.limit_hits += 1;
                *m = next.clamp(l.lower, l.upper);
                *md = 0.0;
            } else {
                *m = next;
            }
            // The link, pulled by the spring.
            if let Some(j) = elastic {
                let motor = (self.real.theta[i], self.real.theta_dot[i]);
                let (q, qd) = j.step(motor, (self.q[i], self.qdot[i]), self.real.tau_ext[i], self.dt);
                if q > l.upper || q < l.lower {
                    self.truth.limit_hits += 1;
                    self.q[i] = q.clamp(l.lower, l.upper);
                    self.qdot[i] = 0.0;
                } else {
                    (self.q[i], self.qdot[i]) = (q, qd);
                }
            }
        }
        self.t_ns += self.dt_ns;
        self.contact();
        if let Some(ft) = &mut self.real.ft {
            self.real.sensed = ft.step(&self.wrench_f, self.dt);
        }
    }

    /// Contact forces of the pad at the current configuration.
    fn contact(&mut self) {
        let Some(t_gn) = self.chain.forward(&self.q, &mut self.ws) else { return };
        let t_gs = t_gn * self.n_t_s;
        let t_gf = t_gn * self.n_t_f;
        let p_f = Point3::from(t_gf.translation.vector);
        let z = t_gs.rotation * Vector3::z();
        let np = self.samples.len() as f64;
        let (k, c) = (self.pad.stiffness / np, self.pad.damping / np);
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        let mut fn_sum = 0.0;
        let mut cop = Vector3::zeros();
        let mut in_contact = 0;
        self.contact_points.clear();
        for (j, &(x, y)) in self.samples.iter().enumerate() {
            let face = t_gs * Point3::new(x, y, self.pad.face_offset);
            let (d, n) = self.surface.query(&face);
            let pen = (-d).max(0.0);
            let pen_rate = if self.first_step { 0.0 } else { (pen - self.prev_pen[j]) / self.dt };
            let vel = if self.first_step { Vector3::zeros() } else { (face - self.prev_face[j]) / self.dt };
            self.prev_face[j] = face;
            self.prev_pen[j] = pen;
            if pen <= 0.0 {
                self.real.relax[j].release();
                continue;
            }
            in_contact += 1;
            let e = &self.real.effects;
            let (wet_k, wet_mu) = self.surface.wetness(&face);
            let (kw, cw) = (k * wet_k, c * wet_k);
            let mut f_n = if e.relaxation > 0.0 {
                self.real.relax[j].force(kw, kw * e.relaxation, e.relaxation_time, pen, self.dt) + cw * pen_rate
            } else {
                kw * pen + cw * pen_rate
            };
            if e.ripple > 0.0 {
                f_n *= 1.0 + e.ripple * (2.0 * std::f64::consts::PI * e.ripple_hz * self.t_ns as f64 * 1e-9).sin();
            }
            if pen > self.pad.thickness {
                f_n += 100.0 * k * (pen - self.pad.thickness);
            }
            let f_n = f_n.max(0.0);
            let v_t = vel - n * vel.dot(&n);
            let point = face + n * pen;
            // Coulomb unless stick-slip or patches are on.
            let mu = if e.static_friction.is_some() || e.patches.is_some() {
                let mu_s = e.static_friction.unwrap_or(self.pad.friction);
                let patch = e.patches.map_or(1.0, |p| {
                    effects::Patches { size: p.size, fraction: p.fraction, factor: p.factor, seed: 0 }
                        .scale(point.x, point.y)
                });
                effects::stribeck(self.pad.friction, mu_s, e.stribeck_velocity, v_t.norm()) * patch
            } else {
                self.pad.friction
            };
            let mu = mu * wet_mu;
            let f_t = -v_t * (mu * f_n / (v_t.norm_squared() + self.pad.friction_velocity.powi(2)).sqrt());
            self.contact_points.push(point);
            let f = n * f_n + f_t;
            force += f;
            torque += (point - p_f).cross(&f);
            fn_sum += f_n;
            cop += point.coords * f_n;
        }
        self.first_step = false;
        let centre = t_gs * Point3::new(0.0, 0.0, self.pad.face_offset);
        let (contact_point, normal) = if fn_sum > 1e-9 {
            let cp = cop / fn_sum;
            (cp, self.surface.query(&Point3::from(cp)).1)
        } else {
            (Vector3::zeros(), self.surface.query(&centre).1)
        };
        self.truth.normal_force = fn_sum;
        self.truth.contact_point = contact_point;
        self.truth.surface_normal = normal;
        self.truth.tool_axis = z;
        self.truth.points_in_contact = in_contact;
        if self.real.elastic.is_some() {
            // The contact's torque on each joint: τ = Jᵀ (f, τ) at F's origin.
            let jac = &mut self.real.jac;
            if self.chain.jacobian(&self.ws, &self.n_t_f.translation.vector, jac).is_some() {
                for (i, t) in self.real.tau_ext.iter_mut().enumerate() {
                    let c = jac.column(i);
                    *t = c[0] * force.x
                        + c[1] * force.y
                        + c[2] * force.z
                        + c[3] * torque.x
                        + c[4] * torque.y
                        + c[5] * torque.z;
                }
            }
        }
        let rinv = t_gf.rotation.inverse();
        let f_f = rinv * force;
        let t_f = rinv * torque;
        let w = self.tool.weight_wrench_f(&t_gf.rotation, &self.gravity);
        self.wrench_f = [f_f.x + w[0], f_f.y + w[1], f_f.z + w[2], t_f.x + w[3], t_f.y + w[4], t_f.z + w[5]];
    }

    /// The noise-free wrench at F (contact + tool weight), stamped with the plant's time.
    /// With the realistic sensor ([`effects::FtSensor`]) what its element reads: its own
    /// bandwidth and drifting bias (the sensor stage adds its noise and fixed bias).
    pub fn true_wrench(&mut self) -> RawWrench {
        let h = Header { seq: self.seq, source_seq: self.seq, source_stamp_ns: self.t_ns, ..Default::default() };
        self.seq += 1;
        let wrench = if self.real.ft.is_some() { self.real.sensed } else { self.wrench_f };
        RawWrench { header: h, wrench }
    }

    /// The joint encoders (with [`effects::Encoder`]: quantized and noisy, velocities from the
    /// readings' differences).
    pub fn joint_state(&mut self) -> JointState {
        let n = self.dof().min(MAX_JOINTS);
        let mut js = JointState { stamp_ns: self.t_ns, count: n as u32, ..Default::default() };
        js.header.source_stamp_ns = self.t_ns;
        match &mut self.real.encoder {
            Some(e) => {
                e.read(&self.q[..n], &self.qdot[..n], self.t_ns, &mut js.position[..n], &mut js.velocity[..n]);
            }
            None => {
                js.position[..n].copy_from_slice(&self.q[..n]);
                js.velocity[..n].copy_from_slice(&self.qdot[..n]);
            }
        }
        js
    }
}

#[cfg(test)]
mod tests;
