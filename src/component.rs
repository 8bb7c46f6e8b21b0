//! `cabwipe component <stage>`: each built-in stage as its own process. A thin wrapper: open the
//! stage's inputs and outputs in the graph named by `CABWIPE_GRAPH`, sleep in a wait set until an
//! input arrives (or its deadline passes), run the stage's step function, publish. SIGINT/SIGTERM
//! end the loop; ports are released on the way out. Started by `cabwipe launch`.

use crate::manifest::Manifest;
use crate::resume::Resume;
use crate::skips::Skips;
use crate::stats::{InputTally, StatsOut};
pub use crate::topology::Component;
use crate::transport::{In, Out, Ports, Transport};
use anyhow::{bail, Context, Result};
use cabwipe_admittance::Admittance;
use cabwipe_frame_transform::FrameTransform;
use cabwipe_ik_solver::IkSolver;
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
pub use cabwipe_node::kit::ComponentArgs;
pub(crate) use cabwipe_node::kit::{drain_fresh, one_input, serve, Outcome};
use cabwipe_path_tracker::PathTracker;
pub(crate) use cabwipe_runtime::Wake;
use cabwipe_runtime::{monotonic_ns, periods, Graph};
use cabwipe_sensor::SimSensor;
use std::collections::BTreeMap;
use std::process::ExitCode;

pub fn run(a: &ComponentArgs) -> Result<ExitCode> {
    let m = Manifest::load(&a.manifest)?;
    let graph = Graph::from_env()?;
    // The last process of a graph (e.g. when the launcher was killed) removes its shared files,
    // also when the stage fails or panics.
    let _release = cabwipe_runtime::ReleaseOnDrop(graph.clone());
    run_stage(a, &m, &graph)
}

fn run_stage(a: &ComponentArgs, m: &Manifest, graph: &Graph) -> Result<ExitCode> {
    let node = graph.node(a.stage.name())?;
    let mut stats = StatsOut::open(&node, graph, a.stage.name(), a.generation)?;
    let transport = match &a.uds_dir {
        Some(d) => Transport::UnixSockets(d.clone()),
        None if m.raw.launch.wakeup == crate::manifest::WakeupMode::Inbox => Transport::Iceoryx2Inbox,
        None => Transport::Iceoryx2,
    };
    let spin = std::time::Duration::from_secs_f64(m.raw.launch.spin_us * 1e-6);
    let inbox = crate::transport::open_inbox(graph, &transport, a.stage, spin)?;
    let remap =
        a.stage.inputs().into_iter().map(|(s, _)| (s, m.input_service(a.stage, s))).filter(|(s, to)| s != to).collect();
    let ports = Ports { node: &node, graph, transport: &transport, me: a.stage.name(), inbox: inbox.as_ref(), remap };
    let skips = Skips::open(&ports, a.generation)?;
    let resume = a.resume.as_deref().map(|t| Resume::decode(t, a.stage)).transpose()?;
    let rate = m.raw.run.rate_hz;
    let r = &m.raw;
    match a.stage {
        Component::Sensor => {
            if r.sensor.backend == "netft" {
                crate::netft_sensor::run(m, graph, &ports, a, &mut stats, &skips)?;
                return Ok(ExitCode::SUCCESS);
            }
            if r.sensor.backend == "ur_rtde" {
                crate::ur_sensor::run(m, graph, &ports, a, &mut stats, &skips)?;
                return Ok(ExitCode::SUCCESS);
            }
            let input = In::<RawWrench>::open(&ports, SIM_TRUE_WRENCH)?;
            let out = Out::<RawWrench>::open(&ports, RAW_WRENCH)?;
            if r.sensor.backend == "replay" {
                // The graph's sample clock (sim/wrench) paces the recorded stream.
                let file = m
                    .path
                    .parent()
                    .unwrap_or(std::path::Path::new("."))
                    .join(r.sensor.replay_file.as_deref().unwrap_or(std::path::Path::new("")));
                let rec = cabwipe_recording::Recording::open(&file)?;
                let samples: Vec<[f64; 6]> = rec
                    .topic::<RawWrench>(&cabwipe_recording::topic_of(RAW_WRENCH))?
                    .iter()
                    .map(|s| s.msg.wrench)
                    .collect();
                if samples.is_empty() {
                    bail!(
                        "{}: the recording has no {} messages to replay",
                        file.display(),
                        cabwipe_recording::topic_of(RAW_WRENCH)
                    );
                }
                let mut s = cabwipe_sensor::ReplaySensor::new(&r.sensor, samples, a.generation, rate);
                if let Some(Resume::Sensor(r)) = resume {
                    s.resume(&r);
                }
                let mut told = false;
                one_input(graph, &input, rate, &mut stats, &skips, |t| {
                    Ok(match s.step(&t, monotonic_ns()) {
                        Some(Ok(w)) => {
                            out.send(w)?;
                            Outcome::Published
                        }
                        Some(Err(_)) => Outcome::Rejected,
                        None => {
                            if !told {
                                eprintln!("sensor: {} exhausted; no more samples", file.display());
                                told = true;
                            }
                            Outcome::Nothing
                        }
                    })
                })?;
                return Ok(ExitCode::SUCCESS);
            }
            // A restarted sensor draws fresh noise rather than replaying its predecessor's.
            let seed = a.seed.unwrap_or(r.run.seed).wrapping_add(a.generation as u64 * 0x9e37_79b9);
            let mut s = SimSensor::new(&r.sensor, seed, a.generation, rate);
            // `cabwipe bench --payload-bytes`: a large frame beside each sample.
            let mut payload = crate::payload::PayloadOut::open(&node, graph, a.uds_dir.as_deref())?;
            one_input(graph, &input, rate, &mut stats, &skips, |t| {
                // Rejected samples are counted and never published.
                Ok(match s.step(&t, monotonic_ns()) {
                    Ok(w) => {
                        out.send(w)?;
                        if let Some(p) = payload.as_mut() {
                            p.send(w.header.seq)?;
                        }
                        Outcome::Published
                    }
                    Err(_) => Outcome::Rejected,
                })
            })?;
        }
        Component::FrameTransform => {
            let js_in = In::<JointState>::open(&ports, JOINT_STATE)?;
            let w_in = In::<RawWrench>::open(&ports, RAW_WRENCH)?;
            let out = Out::<ContactState>::open(&ports, CONTACT_STATE)?;
            let mut ft = FrameTransform::new(m.chain.clone(), &r.tool, &r.frame_transform, a.generation);
            if let Some(Resume::FrameTransform(r)) = resume {
                ft.resume(&r);
            }
            // A wrench waits for the joint state of its own sample (both come from one plant
            // sample in a simulation) — or for the next wrench, whichever is first.
            let mut pending: Option<RawWrench> = None;
            let (mut fresh_js, mut fresh_w) = (InputTally::default(), InputTally::default());
            let mut latest_js: Option<JointState> = None;
            let emit = |ft: &mut FrameTransform, w: &RawWrench| -> Result<()> {
                match ft.step(w) {
                    Some(c) => out.send(c),
                    None => skips.skip(&w.header),
                }
            };
            skips.ready()?;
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
                        let mut ws = Vec::new();
                        drain_fresh(&w_in, &mut fresh_w, |w| ws.push(w))?;
                        for w in ws {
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
        }
        Component::Admittance => {
            let input = In::<ContactState>::open(&ports, CONTACT_STATE)?;
            let out = Out::<ForceTwist>::open(&ports, FORCE_TWIST)?;
            let mut st = Admittance::new(&r.admittance, a.generation);
            one_input(graph, &input, rate, &mut stats, &skips, |c| {
                Ok(match st.step(&c) {
                    Some(o) => {
                        out.send(o)?;
                        Outcome::Published
                    }
                    None => Outcome::Rejected,
                })
            })?;
        }
        Component::PathTracker => {
            let input = In::<ContactState>::open(&ports, CONTACT_STATE)?;
            let motion = Out::<MotionTwist>::open(&ports, MOTION_TWIST)?;
            let status = Out::<TrackingStatus>::open(&ports, TRACKING_STATUS)?;
            let mut st = PathTracker::new(&r.path_tracker, a.generation).map_err(anyhow::Error::msg)?;
            if let Some(Resume::PathTracker(r)) = resume {
                st.resume(&r);
            }
            one_input(graph, &input, rate, &mut stats, &skips, |c| {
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
        }
        Component::IkSolver => {
            // The joint state is polled, not waited on: it is published at the tick, before the
            // sensor sample that leads to the twists, so it is always there when the pair is —
            // one wake-up (and one notification by the bridge) less per cycle.
            let js_in = In::<JointState>::open_polled(&ports, JOINT_STATE)?;
            let f_in = In::<ForceTwist>::open(&ports, FORCE_TWIST)?;
            let m_in = In::<MotionTwist>::open(&ports, MOTION_TWIST)?;
            let out = Out::<JointVelocityCommand>::open(&ports, JOINT_COMMAND)?;
            let mut ik = IkSolver::new(m.chain.clone(), &r.tool, &m.posture, &r.ik_solver, a.generation)
                .map_err(anyhow::Error::msg)?;
            // The two twists of one contact state are paired by its sequence number; when the
            // graph falls behind, only the newest complete pair is solved (older ones are stale).
            // Every wake-up drains all three inputs before pairing, so that what is solved
            // depends on what has arrived, not on the order the wait set reports the wake-ups
            // in (which is what lets a replay reproduce the run exactly; the replayer publishes
            // the joint state, then the force twist, then the motion twist).
            let mut js: Option<JointState> = None;
            let (mut fresh_js, mut fresh_f, mut fresh_m) =
                (InputTally::default(), InputTally::default(), InputTally::default());
            let mut forces: BTreeMap<u64, ForceTwist> = BTreeMap::new();
            let mut motions: BTreeMap<u64, MotionTwist> = BTreeMap::new();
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
                let newest = forces.keys().rev().find(|k| motions.contains_key(k)).copied();
                if let (Some(j), Some(k)) = (js, newest) {
                    if let (Some(f), Some(mo)) = (forces.get(&k), motions.get(&k)) {
                        match ik.step(&j, f, mo) {
                            Some(c) => out.send(c)?,
                            None => skips.skip(&f.header)?,
                        }
                    }
                    forces.retain(|s, _| *s > k);
                    motions.retain(|s, _| *s > k);
                }
                // Bound the queues if one input stops.
                while forces.len() > 64 {
                    forces.pop_first();
                }
                while motions.len() > 64 {
                    motions.pop_first();
                }
                stats.tick(&[&fresh_f, &fresh_m, &fresh_js], ik.rejected)?;
                Ok(true)
            });
            stats.finish(&[&fresh_f, &fresh_m, &fresh_js], ik.rejected);
            r?;
        }
        Component::ActuatorBridge => crate::bridge::run(m, graph, &ports, a, &mut stats, &skips)?,
        Component::Sim => crate::plant::run(m, graph, &ports, a, &stats)?,
        Component::Gateway => crate::gateway::run(m, graph, &ports, a, &mut stats)?,
        Component::Recorder => {
            let out = a.out.as_deref().context("the recorder needs --out FILE.mcap")?;
            crate::record::run(m, graph, &node, out, a.seed.unwrap_or(r.run.seed), a.lockstep)?
        }
    }
    if matches!(a.stage, Component::Sim | Component::Recorder) {
        // Their CPU time, for the graph's total.
        stats.finish(&[], 0);
    }
    Ok(ExitCode::SUCCESS)
}
