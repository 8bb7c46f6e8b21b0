//! `cabwipe kin`: one JSON object with the chain's joint names, the point's position, the tip
//! rotation and the point Jacobian.

use anyhow::{bail, Context, Result};
use cabwipe_kinematics::Chain;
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

pub use cabwipe_config::sets::number_list as parse_list;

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
    let mut out = cabwipe_kinematics::point_report(&chain, &q, point).context("forward kinematics")?;
    (out.urdf, out.base, out.tip) = (a.urdf.display().to_string(), a.base.clone(), a.tip.clone());
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(ExitCode::SUCCESS)
}
