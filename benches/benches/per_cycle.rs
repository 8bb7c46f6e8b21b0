//! The per-cycle computations, one at a time: forward kinematics, Jacobian, one IK step (7- and
//! 6-DoF), the closest-point search on a raster, one physics step of the sim's contact model.
use cabwipe_ik_solver::{IkParams, IkSolver};
use cabwipe_interfaces::{ForceTwist, JointState, MotionTwist};
use cabwipe_kinematics::tool::{PoseParams, ToolParams};
use cabwipe_kinematics::Chain;
use cabwipe_path_tracker::pattern::{Pattern, PatternParams};
use cabwipe_sim::surface::SurfaceParams;
use cabwipe_sim::{PadParams, Plant, SimParams};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Vector2, Vector3};
use std::hint::black_box;
use std::path::PathBuf;

fn robots() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../robots")
}

fn tool() -> ToolParams {
    ToolParams {
        sensor: PoseParams { xyz: [0.0, 0.0, 0.02], rpy: [0.0; 3] },
        contact: PoseParams { xyz: [0.0, 0.0, 0.11], rpy: [0.0; 3] },
        mass: 0.3,
        com: [0.0, 0.0, 0.05],
    }
}

fn js(q: &[f64]) -> JointState {
    let mut s = JointState { count: q.len() as u32, ..Default::default() };
    s.position[..q.len()].copy_from_slice(q);
    s
}

fn kinematics(c: &mut Criterion) {
    let chain = Chain::from_urdf_file(&robots().join("baxter.urdf"), "base", "left_gripper").unwrap();
    let q = [-0.2155, -1.3807, -0.2503, 1.8792, 0.053, 1.0793, 0.0];
    let mut ws = chain.workspace();
    let mut jac = chain.jacobian_buffer();
    c.bench_function("fk_baxter_7dof", |b| b.iter(|| chain.forward(black_box(&q), &mut ws)));
    chain.forward(&q, &mut ws);
    let p = Vector3::new(0.0, 0.0, 0.11);
    c.bench_function("jacobian_baxter_7dof", |b| b.iter(|| chain.jacobian(&ws, black_box(&p), &mut jac)));
}

fn ik(c: &mut Criterion) {
    let force = ForceTwist { twist: [0.0, 0.0, 0.003, 0.01, -0.02, 0.0], ..Default::default() };
    let motion = MotionTwist {
        twist: [0.02, 0.001, 0.0, 0.0, 0.0, 0.001],
        selection: [1.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        ..Default::default()
    };
    for (name, urdf, base, tip, q) in [
        (
            "ik_step_baxter_7dof",
            "baxter.urdf",
            "base",
            "left_gripper",
            vec![-0.2155, -1.3807, -0.2503, 1.8792, 0.053, 1.0793, 0.0],
        ),
        ("ik_step_ur5_6dof", "ur5.urdf", "base_link", "tool0", vec![0.0, -1.4, 1.6, -1.77, -1.57, 0.0]),
    ] {
        let chain = Chain::from_urdf_file(&robots().join(urdf), base, tip).unwrap();
        let mut solver = IkSolver::new(chain, &tool(), &q, &IkParams::default(), 0).unwrap();
        let state = js(&q);
        c.bench_function(name, |b| b.iter(|| solver.step(black_box(&state), &force, &motion)));
    }
}

fn closest_point(c: &mut Criterion) {
    let p = Pattern::build(&PatternParams::Raster { width: 0.18, height: 0.18, spacing: 0.03 }).unwrap();
    let x = Vector2::new(0.031, -0.088);
    c.bench_function("closest_point_raster_3cm", |b| b.iter(|| p.closest_local(black_box(&x), 0.12, 0.0075, 0.0075)));
}

fn contact_model(c: &mut Criterion) {
    let chain = Chain::from_urdf_file(&robots().join("baxter.urdf"), "base", "left_gripper").unwrap();
    let q0 = [-0.2155, -1.3807, -0.2503, 1.8792, 0.053, 1.0793, 0.0];
    let params = SimParams {
        physics_rate_hz: 1000.0,
        servo_time_constant: 0.02,
        surface: SurfaceParams::CabFront {
            // 5 mm above the pad's uncompressed face at the home pose: every step is in contact.
            pose: PoseParams { xyz: [0.555, 0.45, 0.19], rpy: [0.0; 3] },
            nose_radius: 0.6,
            side_width: 0.1,
            side_slope: 1.2,
        },
        bumps: Vec::new(),
        wet_patches: Vec::new(),
        pad: PadParams {
            radius: 0.05,
            thickness: 0.04,
            stiffness: 1000.0,
            damping: 20.0,
            friction: 0.3,
            friction_velocity: 2e-3,
            face_offset: 0.01,
            points: 91,
            relaxation: None,
            relaxation_time: None,
            static_friction: None,
            stribeck_velocity: None,
            patches: None,
            ripple: None,
            ripple_hz: None,
        },
        tool: Default::default(),
        gravity: [0.0, 0.0, -9.81],
        command_timeout_s: 1e9,
        profile: Default::default(),
        joints: Default::default(),
        encoder: Default::default(),
        servo: Default::default(),
        ft: Default::default(),
    };
    // The arm holds still with the pad pressed into the surface.
    let mut plant = Plant::new(chain, &tool(), &params, &q0).unwrap();
    plant.set_command(&[0.0; 7]);
    plant.advance_to(1_000_000);
    assert!(plant.truth().points_in_contact > 45, "the benchmark must step a pad in contact");
    let mut t = 1_000_000u64;
    c.bench_function("sim_physics_step_91_pad_points", |b| {
        b.iter(|| {
            t += 1_000_000;
            plant.advance_to(black_box(t));
        })
    });
}

/// One recorder write: a ContactState encoded as CDR and appended to the open zstd chunk (the
/// chunk is closed every 1000 writes, as the recorder closes one every 250 ms at 1 kHz x 4).
fn recorder_write(c: &mut Criterion) {
    use cabwipe_recording::{RecordingInfo, Sink, Writer};
    let path = std::env::temp_dir().join(format!("cabwipe-bench-{}.mcap", std::process::id()));
    let mut w = Writer::create(&path, &RecordingInfo::default()).unwrap();
    let ch = w.channel::<cabwipe_interfaces::ContactState>("/contact/state").unwrap();
    let mut m = cabwipe_interfaces::ContactState { wrench_s: [0.1, -0.2, -9.9, 0.01, 0.02, 0.0], ..Default::default() };
    let mut n = 0u64;
    c.bench_function("recorder_write_contact_state", |b| {
        b.iter(|| {
            m.header.seq = n;
            m.wrench_s[2] = -10.0 + (n % 97) as f64 * 1e-3;
            w.write(ch, black_box(&m), n).unwrap();
            n += 1;
            if n.is_multiple_of(1000) {
                w.flush().unwrap();
            }
        })
    });
    drop(w);
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, kinematics, ik, closest_point, contact_model, recorder_write);
criterion_main!(benches);
