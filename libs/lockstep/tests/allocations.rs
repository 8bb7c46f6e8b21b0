//! No stage's step allocates in steady state: a counting global allocator (this thread's
//! allocations only, so the harness's other threads do not count) read at every hand-over of a
//! lockstep cycle (`Lockstep::probe`), over the shipped Table I experiments, while wiping.
//! An allocation per cycle is a call into the allocator on the control path, whose time has no
//! bound; the process graph runs these same step functions.

use cabwipe_config::manifest::Manifest;
use cabwipe_interfaces::PHASE_WIPING;
use cabwipe_lockstep::Lockstep;
use std::path::Path;

#[global_allocator]
static A: cabwipe_runtime::allocations::Counting = cabwipe_runtime::allocations::Counting;

use cabwipe_runtime::allocations::count as allocations;

/// The stages between two hand-overs of `Lockstep::hops`.
const STAGES: [&str; 6] = ["sensor", "frame_transform", "admittance", "path_tracker", "ik_solver", "actuator_bridge"];

/// Allocations per stage over `cycles` cycles of wiping, after `warm_up` cycles of it; and
/// those of whole cycles (the plant and the metrics included).
fn count(manifest: &str, warm_up: u64, cycles: u64) -> ([u64; 6], u64, u64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch").join(manifest);
    let m = Manifest::load(&path).unwrap();
    let mut ls = Lockstep::new(&m, m.raw.run.seed).unwrap();
    ls.probe = Some(allocations);
    let mut wiping = 0;
    let (mut per_stage, mut whole, mut counted) = ([0u64; 6], 0u64, 0u64);
    while counted < cycles && !ls.finished() {
        let before = allocations();
        let rec = ls.step();
        let after = allocations();
        let Some(rec) = rec else { continue };
        if rec.phase != PHASE_WIPING {
            continue;
        }
        wiping += 1;
        if wiping <= warm_up {
            continue;
        }
        counted += 1;
        whole += after - before;
        for (k, n) in per_stage.iter_mut().enumerate() {
            *n += ls.hops[k + 1] - ls.hops[k];
        }
    }
    (per_stage, whole, counted)
}

#[test]
fn no_stage_allocates_while_wiping() {
    for manifest in ["baxter_spiral.toml", "baxter_raster_3cm.toml", "prototype_raster_1p5cm.toml"] {
        let (per_stage, whole, counted) = count(manifest, 200, 1500);
        assert_eq!(counted, 1500, "{manifest}: the run stopped wiping early");
        let named: Vec<(&str, u64)> = STAGES.iter().copied().zip(per_stage).collect();
        assert!(per_stage.iter().all(|n| *n == 0), "{manifest}: allocations in {counted} cycles: {named:?}");
        assert_eq!(whole, 0, "{manifest}: {whole} allocations in {counted} whole cycles (plant, metrics)");
    }
}

/// The probe sees an allocation where there is one (the test can fail).
#[test]
fn the_counter_sees_an_allocation() {
    let before = allocations();
    let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
    assert_eq!(allocations() - before, 1, "{v:?}");
}
