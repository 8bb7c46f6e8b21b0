//! `cabwipe kin`: one JSON object with the chain's joint names, the point's position, the tip
//! rotation and the point Jacobian.

use anyhow::{bail, Context, Result};
use cabwipe_kinematics::Chain;
use nalgebra::Vector3;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct KinArgs {
    /// URDF file.
    #[arg(long)]
    urdf: PathBuf,
    /// Base link of the chain.
    #[arg(long)]
    base: String,
    /// Tip link of the chain.
    #[arg(long)]
    tip: String,
    /// A point fixed on the tip link, in tip-link coordinates (m): x,y,z.
    #[arg(long, allow_hyphen_values = true, default_value = "0,0,0")]
    point: String,
    /// Joint positions (rad or m), comma-separated, in chain order.
    #[arg(long, allow_hyphen_values = true)]
    q: String,
}

/// Parses a comma-separated list of finite numbers; `what` names the argument in errors.
pub fn parse_list(s: &str, what: &str) -> Result<Vec<f64>> {
    if s.trim().is_empty() {
        return Ok(Vec::new());
    }
    s.split(',')
        .enumerate()
        .map(|(i, v)| {
            let x: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("{what}: value {} (`{}`) is not a number", i + 1, v.trim()))?;
            if !x.is_finite() {
                bail!("{what}: value {} (`{}`) is not finite", i + 1, v.trim());
            }
            Ok(x)
        })
        .collect()
}

pub fn run(a: &KinArgs) -> Result<ExitCode> {
    let chain = Chain::from_urdf_file(&a.urdf, &a.base, &a.tip)?;
    let q = parse_list(&a.q, "--q")?;
    if q.len() != chain.dof() {
        bail!(
            "--q has {} values but the chain {} → {} in {} has {} joints ({})",
            q.len(),
            a.base,
            a.tip,
            a.urdf.display(),
            chain.dof(),
            chain.joint_names().collect::<Vec<_>>().join(", ")
        );
    }
    let point = parse_list(&a.point, "--point")?;
    let point: [f64; 3] =
        point.try_into().map_err(|v: Vec<f64>| anyhow::anyhow!("--point needs 3 values x,y,z, got {}", v.len()))?;
    let mut ws = chain.workspace();
    let tip = chain.forward(&q, &mut ws).context("forward kinematics")?;
    let mut jac = chain.jacobian_buffer();
    let p = chain.jacobian(&ws, &Vector3::from(point), &mut jac).context("jacobian")?;
    let r = tip.rotation.to_rotation_matrix();
    let out = serde_json::json!({
        "urdf": a.urdf.display().to_string(),
        "base": a.base,
        "tip": a.tip,
        "joint_names": chain.joint_names().collect::<Vec<_>>(),
        "q": q,
        "point": point,
        "position": [p.x, p.y, p.z],
        "rotation": (0..3).map(|i| (0..3).map(|k| r[(i, k)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "jacobian": (0..6).map(|i| (0..chain.dof()).map(|k| jac[(i, k)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(ExitCode::SUCCESS)
}
