//! `cabwipe component ik_solver`: the inverse kinematics (eq. 1–2) as a process: the two twists
//! of one contact state paired by its sequence number, solved against the latest joint state.

use anyhow::Result;
use cabwipe_ik_solver::{IkParams, IkSolver};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_kinematics::tool::ToolParams;
use cabwipe_kinematics::Chain;
use cabwipe_node::kit::{drain_fresh, serve, Ctx};
use cabwipe_node::stats::InputTally;
use cabwipe_node::transport::{In, Out};
use cabwipe_runtime::{periods, Wake};

mod pending;
pub use pending::Pending;

pub fn run(k: &mut Ctx, chain: Chain, tool: &ToolParams, posture: &[f64], params: &IkParams) -> Result<()> {
    let generation = k.generation;
    let rate = k.rate;
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    // The joint state is polled, not waited on: it is published at the tick, before the
    // sensor sample that leads to the twists, so it is always there when the pair is —
    // one wake-up (and one notification by the bridge) less per cycle.
    let js_in = In::<JointState>::open_polled(ports, JOINT_STATE)?;
    let f_in = In::<ForceTwist>::open(ports, FORCE_TWIST)?;
    let m_in = In::<MotionTwist>::open(ports, MOTION_TWIST)?;
    let out = Out::<JointVelocityCommand>::open(ports, JOINT_COMMAND)?;
    let mut ik = IkSolver::new(chain, tool, posture, params, generation).map_err(anyhow::Error::msg)?;
    // The two twists of one contact state are paired by its sequence number; when the
    // graph falls behind, only the newest complete pair is solved (older ones are stale).
    // Every wake-up drains all three inputs before pairing, so that what is solved
    // depends on what has arrived, not on the order the wait set reports the wake-ups
    // in (which is what lets a replay reproduce the run exactly; the replayer publishes
    // the joint state, then the force twist, then the motion twist).
    let mut js: Option<JointState> = None;
    let (mut fresh_js, mut fresh_f, mut fresh_m) =
        (InputTally::default(), InputTally::default(), InputTally::default());
    // Up to 64 of each kept, and a drain's worth above that before they are trimmed.
    let mut forces: Pending<ForceTwist> = Pending::with_capacity(128);
    let mut motions: Pending<MotionTwist> = Pending::with_capacity(128);
    skips.ready()?;
    let r = serve(graph, &[(f_in.wakeup(), Some(periods(rate, 5.0))), (m_in.wakeup(), None)], None, |w| {
        if !matches!(w, Wake::Data(_)) {
            stats.tick(&[&fresh_f, &fresh_m, &fresh_js], ik.rejected)?;
            return Ok(true);
        }
        // Twists first, the joint state last: a joint state published before a
        // twist that is seen here is seen too.
        drain_fresh(&m_in, &mut fresh_m, |x| {
            motions.insert(x.contact_seq, x);
        })?;
        drain_fresh(&f_in, &mut fresh_f, |x| {
            forces.insert(x.contact_seq, x);
        })?;
        drain_fresh(&js_in, &mut fresh_js, |x| js = Some(x))?;
        let newest = forces.keys_newest_first().find(|k| motions.get(*k).is_some());
        if let (Some(j), Some(k)) = (js, newest) {
            if let (Some(f), Some(mo)) = (forces.get(k), motions.get(k)) {
                match ik.step(&j, f, mo) {
                    Some(c) => out.send(c)?,
                    None => skips.skip(&f.header)?,
                }
            }
            forces.drop_through(k);
            motions.drop_through(k);
        }
        // Bound the queues if one input stops.
        forces.keep_newest(64);
        motions.keep_newest(64);
        stats.tick(&[&fresh_f, &fresh_m, &fresh_js], ik.rejected)?;
        Ok(true)
    });
    stats.finish(&[&fresh_f, &fresh_m, &fresh_js], ik.rejected);
    r?;
    Ok(())
}
