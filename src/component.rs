//! `cabwipe component <stage>`: each built-in component as its own process, started by
//! `cabwipe launch`. This file is the table of components: it loads the manifest, opens the
//! component's ports and account (the kit's `Ctx`), builds the component's own section of the
//! manifest (`SensorConfig`, `PlantConfig`, `TapsConfig`, `GatewayConfig`, …) and hands both to
//! its process crate under `components/`, which waits, steps and publishes until SIGINT/SIGTERM.

use crate::manifest::Manifest;
use crate::resume::Resume;
use crate::skips::Skips;
use crate::stats::StatsOut;
pub use crate::topology::Component;
use crate::transport::{Ports, Transport};
use anyhow::{Context, Result};
pub use cabwipe_node::kit::ComponentArgs;
use cabwipe_node::kit::Ctx;
use cabwipe_recording::{realtime_ns, RecordingInfo};
use cabwipe_runtime::Graph;
use cabwipe_sensor_process::SensorConfig;
use cabwipe_sim_process::PlantConfig;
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
    let stats = StatsOut::open(&node, graph, a.stage.name(), a.generation)?;
    let transport = match &a.uds_dir {
        Some(d) => Transport::UnixSockets(d.clone()),
        None if m.wakeup() == crate::manifest::WakeupMode::Inbox => Transport::Iceoryx2Inbox,
        None => Transport::Iceoryx2,
    };
    let spin = std::time::Duration::from_secs_f64(m.raw.launch.spin_us * 1e-6);
    let inbox = crate::transport::open_inbox(graph, &transport, a.stage, spin)?;
    let remap =
        a.stage.inputs().into_iter().map(|(s, _)| (s, m.input_service(a.stage, s))).filter(|(s, to)| s != to).collect();
    let ports = Ports { node: &node, graph, transport: &transport, me: a.stage.name(), inbox: inbox.as_ref(), remap };
    let skips = Skips::open(&ports, a.generation)?;
    let resume = a.resume.as_deref().map(|t| Resume::decode(t, a.stage)).transpose()?;
    let r = &m.raw;
    let mut k = Ctx { ports, stats, skips, resume, rate: r.run.rate_hz, generation: a.generation, args: a };
    match a.stage {
        Component::Sensor => {
            let c = SensorConfig {
                sensor: &r.sensor,
                seed: a.seed.unwrap_or(r.run.seed),
                dir: m.path.parent().unwrap_or(std::path::Path::new(".")),
                n_t_f: r.tool.n_t_f(),
                ur_emulated: m.emulated().ur_sensor,
                ur_bridge_address: r.actuator_bridge.ur_rtde.as_ref().map(|b| b.address.clone()),
            };
            cabwipe_sensor_process::run(&mut k, &c)?;
            return Ok(ExitCode::SUCCESS);
        }
        Component::FrameTransform => {
            let check = cabwipe_config::hardware::weight_check(r);
            cabwipe_frame_transform_process::run(&mut k, m.chain.clone(), &r.tool, &r.frame_transform, check)?
        }
        Component::Admittance => cabwipe_admittance_process::run(&mut k, &r.admittance)?,
        Component::PathTracker => cabwipe_path_tracker_process::run(&mut k, &r.path_tracker)?,
        Component::IkSolver => {
            cabwipe_ik_solver_process::run(&mut k, m.chain.clone(), &r.tool, &m.posture, &r.ik_solver)?
        }
        Component::ActuatorBridge => cabwipe_actuator_bridge_process::run(&mut k, &r.actuator_bridge, &m.chain)?,
        Component::Sim => cabwipe_sim_process::run(&mut k, &plant_config(m, a.seed.unwrap_or(r.run.seed)))?,
        #[cfg(feature = "gateway")]
        Component::Gateway => cabwipe_gateway::run(&mut k, gateway_config(m)?)?,
        #[cfg(not(feature = "gateway"))]
        Component::Gateway => {
            anyhow::bail!("this cabwipe was built without the gateway between hosts (cargo feature `gateway`)")
        }
        Component::Recorder => {
            let out = a.out.as_deref().context("the recorder needs --out FILE.mcap")?;
            let urdf_text = m.urdf_text()?;
            let info = RecordingInfo {
                manifest_text: m.text.clone(),
                urdf_text: urdf_text.clone(),
                run: run_info(m, a.seed.unwrap_or(r.run.seed), a.lockstep, graph),
            };
            cabwipe_recorder::run(graph, k.ports.node, out, info, taps_config(m, urdf_text))?
        }
    }
    if matches!(a.stage, Component::Sim | Component::Recorder) {
        // Their CPU time, for the graph's total.
        k.stats.finish(&[], 0);
    }
    Ok(ExitCode::SUCCESS)
}

/// The plant's share of the manifest.
pub(crate) fn plant_config(m: &Manifest, seed: u64) -> PlantConfig<'_> {
    let (r, e) = (&m.raw, m.emulated());
    PlantConfig {
        chain: &m.chain,
        tool: &r.tool,
        sim: &r.sim,
        q0: &r.robot.q0,
        sensor: &r.sensor,
        bridge: &r.actuator_bridge,
        rate_hz: r.run.rate_hz,
        seed,
        ur: e.ur().then_some(e.ur_arm),
    }
}

/// The taps' share of the manifest (the recorder, the live view and the gateway's ROS 2 views
/// tap the graph), with the robot's URDF as read by the caller.
pub(crate) fn taps_config(m: &Manifest, urdf_text: String) -> cabwipe_node::taps::TapsConfig {
    cabwipe_node::taps::TapsConfig {
        urdf_text,
        urdf_path: m.urdf_path(),
        joint_names: m.chain.joint_names().map(String::from).collect(),
        tip: m.raw.robot.tip.clone(),
        n_t_f: m.raw.tool.n_t_f(),
        n_t_s: m.raw.tool.n_t_s(),
        rate_hz: m.raw.run.rate_hz,
        user_outputs: m.nodes.iter().flat_map(|u| &u.spec.outputs).map(|o| (o.service.clone(), o.ty.clone())).collect(),
        coverage: Some(coverage_config(m)),
    }
}

/// The live coverage maps' share of the manifest: P, the pattern, the pad, the force.
fn coverage_config(m: &Manifest) -> cabwipe_node::coverage_view::CoverageConfig {
    let r = &m.raw;
    cabwipe_node::coverage_view::CoverageConfig {
        base: r.robot.base.clone(),
        plane: r.path_tracker.plane.clone(),
        pattern: r.path_tracker.pattern.clone(),
        pad: cabwipe_report::coverage::pad(m),
        spacing: r.sim.pad.sample_spacing(),
        set_point: r.admittance.fz,
        band: 0.3,
    }
}

/// The run's description, stored in the `cabwipe` metadata record.
fn run_info(m: &Manifest, seed: u64, lockstep: bool, graph: &Graph) -> BTreeMap<String, String> {
    let mut run = BTreeMap::new();
    run.insert("format".into(), "cabwipe recording 1".into());
    run.insert("cabwipe_version".into(), env!("CARGO_PKG_VERSION").into());
    run.insert("name".into(), m.raw.run.name.clone());
    run.insert("rate_hz".into(), m.raw.run.rate_hz.to_string());
    run.insert("seed".into(), seed.to_string());
    run.insert("mode".into(), if lockstep { "lockstep" } else { "realtime" }.into());
    run.insert(
        "manifest_file".into(),
        m.path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
    );
    run.insert("urdf_file".into(), m.raw.robot.urdf.display().to_string());
    // Where the user nodes' programs were found from (their paths are relative to the manifest).
    run.insert("manifest_dir".into(), m.path.parent().map(|d| d.display().to_string()).unwrap_or_default());
    run.insert("base".into(), m.raw.robot.base.clone());
    run.insert("tip".into(), m.raw.robot.tip.clone());
    run.insert("joints".into(), m.chain.joint_names().collect::<Vec<_>>().join(","));
    run.insert("graph".into(), graph.prefix().into());
    run.insert("started_realtime_ns".into(), realtime_ns().to_string());
    run
}

/// The gateway's share of the manifest: this host's share of the `[hosts]` graph (`launch
/// --host` names the host), and the ROS 2 views if this host serves them.
#[cfg(feature = "gateway")]
fn gateway_config(m: &Manifest) -> Result<cabwipe_gateway::GatewayConfig> {
    use cabwipe_graph::names::HOST_ENV;
    let host = std::env::var(HOST_ENV).map_err(|_| anyhow::anyhow!("gateway: {HOST_ENV} names no host"))?;
    let planned = crate::launch::plan(m)?;
    let share = crate::hosts::share(m, &planned, &host)?;
    let g = &m.raw.gateway;
    let views = (g.keys == "rmw_zenoh" && crate::hosts::ros2_host(m).as_deref() == Some(host.as_str()))
        .then(|| -> Result<_> {
            Ok(cabwipe_gateway::ViewsConfig {
                // The ROS 2 views are the standard ones; the coverage maps stay off the wire.
                taps: cabwipe_node::taps::TapsConfig { coverage: None, ..taps_config(m, m.urdf_text()?) },
                graph_name: crate::hosts::graph_name(m),
                domain: g.ros2_domain,
            })
        })
        .transpose()?;
    Ok(cabwipe_gateway::GatewayConfig { share, gateway: g.clone(), views })
}
