//! `cabwipe component path_tracker`: the pattern tracker (eq. 10–15) as a process, one contact
//! state in, a motion twist and a tracking status out.

use anyhow::Result;
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_node::kit::{one_input, Ctx, Outcome};
use cabwipe_node::resume::Resume;
use cabwipe_node::transport::{In, Out};
use cabwipe_path_tracker::{PathTracker, PathTrackerParams};

pub fn run(k: &mut Ctx, params: &PathTrackerParams) -> Result<()> {
    let generation = k.generation;
    let rate = k.rate;
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    let input = In::<ContactState>::open(ports, CONTACT_STATE)?;
    let motion = Out::<MotionTwist>::open(ports, MOTION_TWIST)?;
    let status = Out::<TrackingStatus>::open(ports, TRACKING_STATUS)?;
    let mut st = PathTracker::new(params, generation).map_err(anyhow::Error::msg)?;
    if let Some(Resume::PathTracker(r)) = k.resume.take() {
        st.resume(&r);
    }
    one_input(graph, &input, rate, stats, skips, |c| {
        let before = st.rejected;
        Ok(match st.step(&c) {
            Some((m, st_msg)) => {
                motion.send(m)?;
                status.send(st_msg)?;
                Outcome::Published
            }
            None if st.rejected > before => Outcome::Rejected,
            None => Outcome::Nothing,
        })
    })?;
    Ok(())
}
