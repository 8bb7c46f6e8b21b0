//! `cabwipe component frame_transform`: the frame transform (eq. 5–9) as a process. A wrench
//! waits for the joint state of its own sample; each contact state goes out once.

use anyhow::Result;
use cabwipe_frame_transform::{FrameTransform, FrameTransformParams};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_kinematics::tool::ToolParams;
use cabwipe_kinematics::Chain;
use cabwipe_node::kit::{drain_fresh, serve, Ctx};
use cabwipe_node::resume::Resume;
use cabwipe_node::stats::InputTally;
use cabwipe_node::transport::{In, Out};
use cabwipe_runtime::{periods, Wake};

/// `weight_check`: the start-up sign check's tolerance, when it runs (the manifest decides).
pub fn run(
    k: &mut Ctx,
    chain: Chain,
    tool: &ToolParams,
    params: &FrameTransformParams,
    weight_check: Option<f64>,
) -> Result<()> {
    let generation = k.generation;
    let rate = k.rate;
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    let js_in = In::<JointState>::open(ports, JOINT_STATE)?;
    let w_in = In::<RawWrench>::open(ports, RAW_WRENCH)?;
    let out = Out::<ContactState>::open(ports, CONTACT_STATE)?;
    let mut ft = FrameTransform::new(chain, tool, params, generation);
    if let Some(tol) = weight_check {
        ft = ft.with_weight_check(tol);
    }
    if let Some(Resume::FrameTransform(r)) = k.resume.take() {
        ft.resume(&r);
    }
    // A wrench waits for the joint state of its own sample (both come from one plant
    // sample in a simulation) — or for the next wrench, whichever is first.
    let mut pending: Option<RawWrench> = None;
    let (mut fresh_js, mut fresh_w) = (InputTally::default(), InputTally::default());
    let mut latest_js: Option<JointState> = None;
    let emit = |ft: &mut FrameTransform, w: &RawWrench| -> Result<()> {
        let c = ft.step(w);
        if let Some(why) = ft.sign_fault.take() {
            anyhow::bail!("{why}");
        }
        match c {
            Some(c) => out.send(c),
            None => skips.skip(&w.header),
        }
    };
    skips.ready()?;
    // Kept across wake-ups: the loop allocates nothing in steady state.
    let mut ws = Vec::new();
    let r = serve(graph, &[(js_in.wakeup(), None), (w_in.wakeup(), Some(periods(rate, 5.0)))], None, |wake| {
        match wake {
            Wake::Data(0) => {
                drain_fresh(&js_in, &mut fresh_js, |js| {
                    ft.on_joint_state(&js);
                    latest_js = Some(js);
                })?;
                if let (Some(w), Some(js)) = (pending, latest_js) {
                    if js.header.source_seq >= w.header.source_seq {
                        pending = None;
                        emit(&mut ft, &w)?;
                    }
                }
            }
            Wake::Data(1) => {
                drain_fresh(&w_in, &mut fresh_w, |w| ws.push(w))?;
                for w in ws.drain(..) {
                    if let Some(old) = pending.take() {
                        emit(&mut ft, &old)?;
                    }
                    if latest_js.is_some_and(|js| js.header.source_seq >= w.header.source_seq) {
                        emit(&mut ft, &w)?;
                    } else {
                        pending = Some(w);
                    }
                }
            }
            _ => {}
        }
        stats.tick(&[&fresh_w, &fresh_js], ft.rejected)?;
        Ok(true)
    });
    stats.finish(&[&fresh_w, &fresh_js], ft.rejected);
    r?;
    Ok(())
}
