//! The calibration poses, planned offline from the manifest's start pose `q0`:
//!
//! 1. **Lift**: the flange raised by `lift` (against gravity) with its orientation kept — damped
//!    least squares on the chain's Jacobian, within the joint limits — so the tool leaves the
//!    surface it starts above.
//! 2. **Wrist poses**: candidates offset the last three joints (the wrist of the arms cabwipe
//!    drives) by up to ±1 rad from the lifted pose, within their limits; kept only if the sensor's
//!    and the contact point's heights stay `clearance` above the start pose's contact point, all
//!    along the straight joint-space path from the lifted pose (how the arm is moved there).
//! 3. **Spread**: of those, the `n` whose gravity directions in F are farthest apart (greedy
//!    farthest-point selection from the lifted pose's), visited in nearest-neighbour order; a move
//!    between two poses whose straight path would dip goes through the lifted pose, and the
//!    lifted pose is sampled again at the end (the sensor's drift).
//!
//! The plan is refused before anything moves if its gravity directions cannot determine the tool
//! ([`crate::ident::check_conditioning`]).

use crate::ident::{check_conditioning, gravity_in_f};
use cabwipe_kinematics::tool::ToolParams;
use cabwipe_kinematics::Chain;
use nalgebra::{DMatrix, DVector, Isometry3, Vector3};

/// What `cabwipe calibrate tool` asks of the plan.
#[derive(Debug, Clone, Copy)]
pub struct PlanParams {
    /// Static poses to sample (the lifted pose is the first; it is sampled again at the end).
    pub poses: usize,
    /// How far the flange is raised first (m).
    pub lift: f64,
    /// How far above the start pose's contact point the tool stays (m).
    pub clearance: f64,
}

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams { poses: 12, lift: 0.10, clearance: 0.02 }
    }
}

/// One stop of the arm: where, and whether the wrench is sampled there.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    pub q: Vec<f64>,
    /// The pose's number among the sampled ones (0 = the lifted pose), if sampled.
    pub pose: Option<usize>,
}

#[derive(Debug, Clone)]
pub struct Plan {
    pub stops: Vec<Stop>,
    /// Gravity in F of each sampled pose, by pose number.
    pub gravity_f: Vec<Vector3<f64>>,
    /// Condition numbers (force, torque) the plan's poses give.
    pub condition: (f64, f64),
}

/// Offsets of a wrist joint from the lifted pose (rad), before its limits.
const OFFSETS: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];
/// How far inside a joint limit a planned pose stays (rad or m).
const LIMIT_MARGIN: f64 = 0.05;
/// Points checked along a straight joint-space move.
const PATH_STEPS: usize = 20;

pub fn plan(
    chain: &Chain,
    tool: &ToolParams,
    q0: &[f64],
    gravity_g: &Vector3<f64>,
    p: &PlanParams,
) -> Result<Plan, String> {
    let up = -gravity_g.normalize();
    let height = |q: &[f64]| -> f64 {
        let t = chain.tip_pose(q).expect("joint count checked");
        let (f, s) = (t * tool.n_t_f(), t * tool.n_t_s());
        f.translation.vector.dot(&up).min(s.translation.vector.dot(&up))
    };
    let floor = {
        let s = chain.tip_pose(q0).ok_or("q0 does not match the chain")? * tool.n_t_s();
        s.translation.vector.dot(&up) + p.clearance
    };
    let lifted = lift(chain, q0, &(up * p.lift))?;
    let clear = |a: &[f64], b: &[f64]| {
        (0..=PATH_STEPS).all(|k| {
            let t = k as f64 / PATH_STEPS as f64;
            let q: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect();
            height(&q) >= floor
        })
    };
    if height(&lifted) < floor {
        return Err(format!(
            "lifted by {} m the tool is still less than {} m above its start point: raise `lift`",
            p.lift, p.clearance
        ));
    }
    let limits: Vec<_> = chain.limits().copied().collect();
    let n = chain.dof();
    let wrist: Vec<usize> = (n.saturating_sub(3)..n).collect();
    let mut candidates = vec![lifted.clone()];
    let mut idx = vec![0usize; wrist.len()];
    loop {
        let mut q = lifted.clone();
        for (k, &j) in wrist.iter().enumerate() {
            let l = &limits[j];
            q[j] = (lifted[j] + OFFSETS[idx[k]]).clamp(l.lower + LIMIT_MARGIN, l.upper - LIMIT_MARGIN);
        }
        if q != lifted && !candidates.contains(&q) && clear(&lifted, &q) {
            candidates.push(q);
        }
        // The next offset combination (an odometer over the wrist joints).
        let mut k = 0;
        while k < idx.len() && idx[k] == OFFSETS.len() - 1 {
            idx[k] = 0;
            k += 1;
        }
        if k == idx.len() {
            break;
        }
        idx[k] += 1;
    }
    let r_gf = |q: &[f64]| (chain.tip_pose(q).expect("joint count checked") * tool.n_t_f()).rotation;
    let dirs: Vec<Vector3<f64>> = candidates.iter().map(|q| gravity_in_f(&r_gf(q), gravity_g)).collect();
    // Farthest-point selection of the gravity directions, from the lifted pose's.
    let mut chosen = vec![0usize];
    while chosen.len() < p.poses.min(candidates.len()) {
        let next = (0..candidates.len())
            .filter(|i| !chosen.contains(i))
            .max_by(|&a, &b| {
                let d = |i: usize| chosen.iter().map(|&c| dirs[i].angle(&dirs[c])).fold(f64::INFINITY, f64::min);
                d(a).total_cmp(&d(b))
            })
            .expect("candidates left");
        chosen.push(next);
    }
    let stops = route(&candidates, &chosen, &clear);
    // Gravity in F by pose number (the lifted pose's again last), and the poses' order in time
    // (for the drift's column; the durations between them do not change the conditioning much).
    let mut gravity: Vec<Vector3<f64>> = chosen.iter().map(|&i| dirs[i]).collect();
    gravity.push(dirs[0]);
    let mut order = vec![0.0; gravity.len()];
    for (k, pose) in stops.iter().filter_map(|s| s.pose).enumerate() {
        order[pose] = k as f64;
    }
    let condition = check_conditioning(&gravity, &order).map_err(|e| format!("the planned poses: {e}"))?;
    Ok(Plan { stops, gravity_f: gravity, condition })
}

/// The chosen poses in nearest-neighbour order from the lifted pose (candidate 0), through the
/// lifted pose where a direct move would dip.
fn route(candidates: &[Vec<f64>], chosen: &[usize], clear: &dyn Fn(&[f64], &[f64]) -> bool) -> Vec<Stop> {
    let dist = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
    let mut left: Vec<(usize, usize)> = chosen.iter().copied().enumerate().skip(1).collect();
    let lifted = &candidates[0];
    let mut stops = vec![Stop { q: lifted.clone(), pose: Some(0) }];
    let mut at = lifted.clone();
    while !left.is_empty() {
        let k = (0..left.len())
            .min_by(|&a, &b| dist(&at, &candidates[left[a].1]).total_cmp(&dist(&at, &candidates[left[b].1])))
            .expect("poses left");
        let (pose, i) = left.remove(k);
        let q = candidates[i].clone();
        if !clear(&at, &q) {
            stops.push(Stop { q: lifted.clone(), pose: None });
        }
        stops.push(Stop { q: q.clone(), pose: Some(pose) });
        at = q;
    }
    // The lifted pose sampled again, last: the sensor's drift over the calibration.
    if !clear(&at, lifted) {
        stops.push(Stop { q: lifted.clone(), pose: None });
    }
    stops.push(Stop { q: lifted.clone(), pose: Some(chosen.len()) });
    stops
}

/// `q0` moved so that the flange translates by `dp` (in G) with its orientation kept: damped
/// least squares on the flange's Jacobian, within the joint limits.
pub fn lift(chain: &Chain, q0: &[f64], dp: &Vector3<f64>) -> Result<Vec<f64>, String> {
    let mut ws = chain.workspace();
    let start = chain.forward(q0, &mut ws).ok_or("q0 does not match the chain")?;
    let goal = Isometry3::from_parts((start.translation.vector + dp).into(), start.rotation);
    let limits: Vec<_> = chain.limits().copied().collect();
    let mut jac = chain.jacobian_buffer();
    let mut q = q0.to_vec();
    for _ in 0..200 {
        let t = chain.forward(&q, &mut ws).expect("joint count checked");
        let e_p = goal.translation.vector - t.translation.vector;
        let e_r = (goal.rotation * t.rotation.inverse()).scaled_axis();
        if e_p.norm() < 1e-5 && e_r.norm() < 1e-4 {
            return Ok(q);
        }
        chain.jacobian(&ws, &Vector3::zeros(), &mut jac).expect("sized by the chain");
        let e = DVector::from_iterator(6, e_p.iter().chain(e_r.iter()).copied());
        let j = DMatrix::from_column_slice(6, q.len(), jac.as_slice());
        let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * 1e-4;
        let dq = j.transpose() * jjt.lu().solve(&e).ok_or("singular Jacobian while lifting")?;
        let scale = (0.1 / dq.amax()).min(1.0);
        for (i, l) in limits.iter().enumerate() {
            q[i] = (q[i] + scale * dq[i]).clamp(l.lower + LIMIT_MARGIN, l.upper - LIMIT_MARGIN);
        }
    }
    Err(format!(
        "cannot raise the flange by {:.3} m from the start pose with its orientation kept, within the joint limits",
        dp.norm()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn baxter() -> (Chain, ToolParams, Vec<f64>) {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/baxter.urdf");
        let chain = Chain::from_urdf_file(&urdf, "base", "left_gripper").unwrap();
        let tool: ToolParams =
            toml::from_str("sensor = { xyz = [0.0, 0.0, 0.02] }\ncontact = { xyz = [0.0, 0.0, 0.11] }\nmass = 0.3")
                .unwrap();
        (chain, tool, vec![-0.2155, -1.3807, -0.2503, 1.8792, 0.053, 1.0793, 0.0])
    }

    #[test]
    fn the_lift_raises_the_flange_and_keeps_its_orientation() {
        let (chain, _, q0) = baxter();
        let q = lift(&chain, &q0, &Vector3::new(0.0, 0.0, 0.1)).unwrap();
        let (a, b) = (chain.tip_pose(&q0).unwrap(), chain.tip_pose(&q).unwrap());
        let d = b.translation.vector - a.translation.vector;
        assert!((d - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-4, "{d}");
        assert!(a.rotation.angle_to(&b.rotation) < 1e-3);
    }

    #[test]
    fn the_plan_stays_within_the_limits_above_the_start_and_spreads_gravity() {
        let (chain, tool, q0) = baxter();
        let g = Vector3::new(0.0, 0.0, -9.81);
        let p = PlanParams::default();
        let plan = plan(&chain, &tool, &q0, &g, &p).unwrap();
        let sampled: Vec<&Stop> = plan.stops.iter().filter(|s| s.pose.is_some()).collect();
        assert_eq!(sampled.len(), p.poses + 1);
        assert_eq!(sampled[0].q, sampled[p.poses].q, "the lifted pose first and last");
        let start_s = (chain.tip_pose(&q0).unwrap() * tool.n_t_s()).translation.z;
        let limits: Vec<_> = chain.limits().copied().collect();
        // Every stop and every point between consecutive stops: within the limits, the sensor
        // and the contact point above the start's contact point by the clearance.
        for w in plan.stops.windows(2) {
            for k in 0..=50 {
                let t = k as f64 / 50.0;
                let q: Vec<f64> = w[0].q.iter().zip(&w[1].q).map(|(a, b)| a + t * (b - a)).collect();
                for (x, l) in q.iter().zip(&limits) {
                    assert!(*x >= l.lower && *x <= l.upper);
                }
                let tip = chain.tip_pose(&q).unwrap();
                for frame in [tool.n_t_f(), tool.n_t_s()] {
                    assert!((tip * frame).translation.z >= start_s + p.clearance - 1e-3, "{q:?}");
                }
            }
        }
        // The gravity directions in F spread well beyond one cone: their mean resultant is short.
        let mean: Vector3<f64> =
            plan.gravity_f.iter().map(|g| g.normalize()).sum::<Vector3<f64>>() / plan.gravity_f.len() as f64;
        assert!(mean.norm() < 0.8, "{mean}");
        assert!(plan.condition.0 < 10.0 && plan.condition.1 < 10.0, "{:?}", plan.condition);
    }
}
