//! The realistic plant's settings: `[sim] profile = "ideal" | "baxter" | "prototype"` gives every
//! effect of [`crate::effects`] its default for that robot, and the manifest's `[sim.joints]`,
//! `[sim.encoder]`, `[sim.servo]`, `[sim.ft]` and the pad's keys override them one by one.
//! `ideal` (the default) turns every effect off: the plant of the earlier releases, bit for bit.
//! Where each profile's numbers come from is in ARCHITECTURE.md ("The realistic plant").

use serde::Deserialize;

/// Which robot the plant's defaults describe.
#[derive(Debug, Clone, Copy, Default, Deserialize, schemars::JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// Stiff joints, exact encoders, instant commands, an elastic pad with Coulomb friction.
    #[default]
    Ideal,
    /// Rethink Baxter: series-elastic joints, 14-bit encoders, joint commands at the paper's
    /// 100 Hz over ROS, a sponge.
    Baxter,
    /// The paper's prototype: AX-12A servos on a Dynamixel bus, a brush.
    Prototype,
}

/// `[sim.joints]`: series-elastic joints (one value for all joints, or one per joint).
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointsParams {
    /// Spring stiffness (N·m/rad); 0 or absent in `ideal`: rigid joints.
    pub stiffness: Option<Vec<f64>>,
    /// Damping across the spring (N·m·s/rad).
    pub damping: Option<Vec<f64>>,
    /// Each link's effective inertia about its joint (kg·m²).
    pub inertia: Option<Vec<f64>>,
}

/// `[sim.encoder]`.
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EncoderParams {
    /// Radians per count (0: exact).
    pub resolution: Option<f64>,
    /// White noise on each reading (rad).
    pub noise_std: Option<f64>,
}

/// `[sim.servo]`: how a joint command reaches the motors.
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    /// Transport delay of a command (s).
    pub delay_s: Option<f64>,
    /// The robot's servo rate (Hz; 0: every physics step).
    pub rate_hz: Option<f64>,
    /// Uniform jitter of each servo tick (± s).
    pub jitter_s: Option<f64>,
    /// Joint acceleration limit of the servos (rad/s²; 0: none).
    pub max_acceleration: Option<f64>,
}

/// `[sim.ft]`: the F/T sensor's own dynamics.
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FtParams {
    /// First-order bandwidth (Hz; 0: instant).
    pub bandwidth_hz: Option<f64>,
    /// Bias drift per axis (N/s, N·m/s).
    pub drift_rate: Option<[f64; 6]>,
    /// Random walk of the bias (N/√s on forces, a hundredth of it on torques).
    pub drift_walk: Option<f64>,
}

/// `[sim.pad.patches]`: wet and dry patches.
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PatchParams {
    /// Cell size (m).
    pub size: f64,
    /// Share of wet cells.
    pub fraction: f64,
    /// Friction in a wet cell, as a share of the dry one.
    pub factor: f64,
}

/// Every effect's value, resolved from the profile and the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Effects {
    /// Per joint (k, d, I); `None`: rigid joints.
    pub joints: Option<Vec<(f64, f64, f64)>>,
    pub encoder_resolution: f64,
    pub encoder_noise: f64,
    pub delay_s: f64,
    pub servo_rate_hz: f64,
    pub jitter_s: f64,
    pub max_acceleration: f64,
    pub ft_bandwidth_hz: f64,
    pub ft_drift_rate: [f64; 6],
    pub ft_drift_walk: f64,
    /// Maxwell branch of the pad: stiffness as a share of the static one, and its time (s).
    pub relaxation: f64,
    pub relaxation_time: f64,
    /// Static friction coefficient (≥ the kinetic `pad.friction`) and the Stribeck speed (m/s).
    pub static_friction: Option<f64>,
    pub stribeck_velocity: f64,
    pub patches: Option<PatchParams>,
    /// A rotating brush's ripple of the normal force: share and frequency (Hz).
    pub ripple: f64,
    pub ripple_hz: f64,
}

fn per_joint(v: &[f64], n: usize) -> Option<Vec<f64>> {
    match v.len() {
        1 => Some(vec![v[0]; n]),
        l if l == n => Some(v.to_vec()),
        _ => None,
    }
}

impl Profile {
    /// The profile's values for a chain of `n` joints.
    pub fn defaults(self, n: usize) -> Effects {
        let ideal = Effects {
            joints: None,
            encoder_resolution: 0.0,
            encoder_noise: 0.0,
            delay_s: 0.0,
            servo_rate_hz: 0.0,
            jitter_s: 0.0,
            max_acceleration: 0.0,
            ft_bandwidth_hz: 0.0,
            ft_drift_rate: [0.0; 6],
            ft_drift_walk: 0.0,
            relaxation: 0.0,
            relaxation_time: 0.0,
            static_friction: None,
            stribeck_velocity: 0.0,
            patches: None,
            ripple: 0.0,
            ripple_hz: 0.0,
        };
        match self {
            Profile::Ideal => ideal,
            Profile::Baxter => {
                // Shoulder and elbow springs stiffer than the wrist's; inertias of the links
                // beyond each joint at the wiping pose (from the URDF's inertials, rounded).
                let k: [f64; 7] = [250.0, 250.0, 250.0, 250.0, 70.0, 70.0, 70.0];
                let inertia: [f64; 7] = [2.5, 1.8, 0.6, 0.45, 0.08, 0.05, 0.02];
                let joints = (0..n)
                    .map(|i| {
                        let (k, m) = (k[i.min(6)], inertia[i.min(6)]);
                        // ζ = 0.5: the SEA's own damping plus the motor loop's.
                        (k, 2.0 * 0.5 * (k * m).sqrt(), m)
                    })
                    .collect();
                Effects {
                    joints: Some(joints),
                    encoder_resolution: 2.0 * std::f64::consts::PI / 16384.0,
                    encoder_noise: 1e-4,
                    delay_s: 0.004,
                    servo_rate_hz: 100.0,
                    jitter_s: 0.002,
                    max_acceleration: 6.0,
                    ft_bandwidth_hz: 100.0,
                    ft_drift_rate: [0.002, -0.002, 0.004, 0.0, 0.0, 0.0],
                    ft_drift_walk: 0.005,
                    relaxation: 0.2,
                    relaxation_time: 0.3,
                    static_friction: Some(0.45),
                    stribeck_velocity: 0.004,
                    patches: Some(PatchParams { size: 0.04, fraction: 0.3, factor: 0.4 }),
                    ripple: 0.0,
                    ripple_hz: 0.0,
                }
            }
            Profile::Prototype => Effects {
                // Plastic gears and the AX-12's compliance margins: a soft joint.
                joints: Some((0..n).map(|_| (40.0, 2.0 * 0.4 * (40.0f64 * 0.01).sqrt(), 0.01)).collect()),
                encoder_resolution: 300f64.to_radians() / 1024.0,
                encoder_noise: 0.0,
                delay_s: 0.002,
                servo_rate_hz: 100.0,
                jitter_s: 0.001,
                max_acceleration: 20.0,
                ft_bandwidth_hz: 100.0,
                ft_drift_rate: [0.001, 0.001, -0.002, 0.0, 0.0, 0.0],
                ft_drift_walk: 0.003,
                relaxation: 0.2,
                relaxation_time: 0.1,
                static_friction: Some(0.5),
                stribeck_velocity: 0.003,
                patches: Some(PatchParams { size: 0.03, fraction: 0.3, factor: 0.5 }),
                ripple: 0.4,
                ripple_hz: 4.0,
            },
        }
    }
}

/// The manifest's `[sim]` effect tables over the profile's defaults; `Err((field, why))`.
pub fn resolve(
    profile: Profile,
    n: usize,
    joints: &JointsParams,
    encoder: &EncoderParams,
    servo: &ServoParams,
    ft: &FtParams,
    pad: &crate::PadParams,
) -> Result<Effects, (&'static str, String)> {
    let mut e = profile.defaults(n);
    if joints.stiffness.is_some() || joints.damping.is_some() || joints.inertia.is_some() {
        let base = e.joints.clone().unwrap_or_else(|| vec![(0.0, 0.0, 1.0); n]);
        let pick = |v: &Option<Vec<f64>>, field: &'static str| {
            v.as_ref()
                .map(|v| {
                    per_joint(v, n).ok_or((field, format!("needs 1 or {n} values (one per joint), got {}", v.len())))
                })
                .transpose()
        };
        let k = pick(&joints.stiffness, "joints.stiffness")?;
        let d = pick(&joints.damping, "joints.damping")?;
        let m = pick(&joints.inertia, "joints.inertia")?;
        let mut out = Vec::with_capacity(n);
        for (i, b) in base.iter().enumerate() {
            let ki = k.as_ref().map_or(b.0, |v| v[i]);
            let mi = m.as_ref().map_or(b.2, |v| v[i]);
            let di = d.as_ref().map_or(b.1, |v| v[i]);
            if !(ki >= 0.0 && ki.is_finite() && di >= 0.0 && di.is_finite() && mi > 0.0 && mi.is_finite()) {
                return Err(("joints", format!("joint {}: stiffness and damping ≥ 0, inertia > 0, all finite", i + 1)));
            }
            out.push((ki, di, mi));
        }
        // Zero stiffness everywhere is the rigid arm.
        e.joints = if out.iter().all(|j| j.0 == 0.0) { None } else { Some(out) };
    }
    if let Some(j) = &e.joints {
        if j.iter().any(|(k, _, _)| *k == 0.0) {
            return Err(("joints.stiffness", "a series-elastic joint needs a stiffness above 0".into()));
        }
    }
    let set = |v: Option<f64>, into: &mut f64, field: &'static str| -> Result<(), (&'static str, String)> {
        if let Some(x) = v {
            if !(x >= 0.0 && x.is_finite()) {
                return Err((field, format!("must be zero or positive, got {x}")));
            }
            *into = x;
        }
        Ok(())
    };
    set(encoder.resolution, &mut e.encoder_resolution, "encoder.resolution")?;
    set(encoder.noise_std, &mut e.encoder_noise, "encoder.noise_std")?;
    set(servo.delay_s, &mut e.delay_s, "servo.delay_s")?;
    set(servo.rate_hz, &mut e.servo_rate_hz, "servo.rate_hz")?;
    set(servo.jitter_s, &mut e.jitter_s, "servo.jitter_s")?;
    set(servo.max_acceleration, &mut e.max_acceleration, "servo.max_acceleration")?;
    set(ft.bandwidth_hz, &mut e.ft_bandwidth_hz, "ft.bandwidth_hz")?;
    set(ft.drift_walk, &mut e.ft_drift_walk, "ft.drift_walk")?;
    if let Some(r) = ft.drift_rate {
        if !r.iter().all(|x| x.is_finite()) {
            return Err(("ft.drift_rate", "must be finite".into()));
        }
        e.ft_drift_rate = r;
    }
    set(pad.relaxation, &mut e.relaxation, "pad.relaxation")?;
    set(pad.relaxation_time, &mut e.relaxation_time, "pad.relaxation_time")?;
    set(pad.stribeck_velocity, &mut e.stribeck_velocity, "pad.stribeck_velocity")?;
    set(pad.ripple, &mut e.ripple, "pad.ripple")?;
    set(pad.ripple_hz, &mut e.ripple_hz, "pad.ripple_hz")?;
    if e.ripple >= 1.0 {
        return Err(("pad.ripple", format!("a share of the force below 1, got {}", e.ripple)));
    }
    if let Some(s) = pad.static_friction {
        if !(s >= pad.friction && s.is_finite()) {
            return Err((
                "pad.static_friction",
                format!("must be at least the kinetic pad.friction ({})", pad.friction),
            ));
        }
        e.static_friction = Some(s);
    }
    if let Some(p) = pad.patches {
        if !(p.size > 0.0 && (0.0..=1.0).contains(&p.fraction) && p.factor >= 0.0 && p.factor.is_finite()) {
            return Err(("pad.patches", "size > 0, fraction in [0, 1], factor ≥ 0".into()));
        }
        e.patches = Some(p);
    }
    if e.jitter_s > 0.0 && e.servo_rate_hz > 0.0 && e.jitter_s > 0.5 / e.servo_rate_hz {
        return Err(("servo.jitter_s", format!("at most half a servo period ({} s)", 0.5 / e.servo_rate_hz)));
    }
    if e.relaxation > 0.0 && e.relaxation_time <= 0.0 {
        return Err(("pad.relaxation_time", "a relaxing pad needs a relaxation time above 0".into()));
    }
    Ok(e)
}
