//! What `cabwipe sim` prints: the per-cycle trace (`--csv`) and the summary table — this run,
//! the paper's law on the same plant, the paper's Table I row, and the simulation's truths.

use crate::CycleRecord;
use cabwipe_config::manifest::Manifest;
use cabwipe_metrics::Metrics;
use std::fmt::Write as _;
use std::io::Write;

/// The trace's columns (SI; the S-frame wrench, the contact point in G).
pub const TRACE_HEADER: &str =
    "t,phase,theta,tracking_error,px,py,closest_x,closest_y,fx,fy,fz,tx,ty,tz,x,y,z,true_normal_force,alignment_deg";

/// One cycle of the trace, as a CSV line.
pub fn write_trace_row(w: &mut impl Write, r: &CycleRecord) -> std::io::Result<()> {
    let (s, c) = (&r.status, &r.contact);
    writeln!(
        w,
        "{:.4},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.5},{:.5},{:.5},{:.6},{:.6},{:.6},{:.4},{:.3}",
        r.t,
        cabwipe_interfaces::phase_name(r.phase),
        s.theta_hat,
        s.tracking_error,
        s.projected[0],
        s.projected[1],
        s.closest[0],
        s.closest[1],
        c.wrench_s[0],
        c.wrench_s[1],
        c.wrench_s[2],
        c.wrench_s[3],
        c.wrench_s[4],
        c.wrench_s[5],
        c.position_g[0],
        c.position_g[1],
        c.position_g[2],
        r.true_normal_force,
        r.alignment_error_deg
    )
}

/// The run's summary as text: the outcome, the Table I rows side by side, the truths.
pub fn summary_table(m: &Manifest, seed: u64, s: &Metrics, paper_law: Option<&Metrics>) -> String {
    let r = &m.raw;
    let mut o = String::new();
    let outcome = if s.completed {
        "pattern completed".to_string()
    } else if s.fault != "none" {
        format!("NOT completed: abandoned, {}", s.fault)
    } else {
        "NOT completed".to_string()
    };
    let _ = writeln!(o, "{} (seed {seed}): {outcome}", r.run.name);
    let _ = writeln!(
        o,
        "  final phase {}, {:.1} s simulated ({} cycles at {} Hz), {:.1} s in contact\n",
        s.final_phase, s.duration_s, s.steps, r.run.rate_hz, s.contact_duration_s
    );
    let _ = writeln!(
        o,
        "  {:<22} {:>8} {:>8} {:>9} {:>8} {:>11}",
        "", "μ_ε mm", "s_ε mm", "μ_fz N", "s_fz N", "alignment °"
    );
    let mut row = |name: &str, s: &Metrics| {
        let _ = writeln!(
            o,
            "  {:<22} {:>8.2} {:>8.2} {:>9.2} {:>8.2} {:>11.2}{}",
            name,
            s.tracking_error_mm.mean,
            s.tracking_error_mm.std,
            s.force_z_n.mean,
            s.force_z_n.std,
            s.alignment_error_deg.mean,
            if s.completed { "" } else { "   (not completed)" }
        );
    };
    let law = format!("{:?} law", r.admittance.law).to_lowercase();
    row(&format!("this run ({law})"), s);
    if let Some(p) = paper_law {
        row("paper's law", p);
    }
    if let Some(p) = &r.run.reference {
        let _ = writeln!(
            o,
            "  {:<22} {:>8.2} {:>8.2} {:>9.2} {:>8.2}",
            "paper Table I", p.tracking_error_mean_mm, p.tracking_error_std_mm, p.force_z_mean_n, p.force_z_std_n
        );
    }
    let _ = writeln!(
        o,
        "  (F_z set-point {:.1} N; plant profile {}{})\n",
        r.admittance.fz,
        format!("{:?}", r.sim.profile).to_lowercase(),
        if paper_law.is_some() { ", both laws on it with the same seed" } else { "" }
    );
    let _ = writeln!(o, "  simulation truth:");
    let _ = writeln!(o, "    tracking error max     {:>7.2} mm", s.tracking_error_mm.max);
    let _ = writeln!(
        o,
        "    alignment error        {:>7.2}° mean, {:.2}° max",
        s.alignment_error_deg.mean, s.alignment_error_deg.max
    );
    let _ = writeln!(
        o,
        "    true normal force      {:>7.2} N mean, {:.2} N std",
        s.true_normal_force_n.mean, s.true_normal_force_n.std
    );
    let _ = writeln!(o, "    coverage               {:>7.1} % of the planned area", s.coverage_pct);
    let _ = writeln!(
        o,
        "    joint limit hits       {:>7}   (max |q̇|/limit {:.2})",
        s.joint_limit_hits, s.max_joint_velocity_ratio
    );
    let _ = writeln!(
        o,
        "    rejected inputs        {:>7}   commands limited by the solver: {}",
        s.rejected_inputs, s.limited_commands
    );
    let _ = writeln!(o, "    force-limit pauses     {:>7}", s.force_limit_pauses);
    o
}
