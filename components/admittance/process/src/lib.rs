//! `cabwipe component admittance`: the admittance law (eq. 3–4) as a process, one contact state
//! in, one force twist out.

use anyhow::Result;
use cabwipe_admittance::{Admittance, AdmittanceParams};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_node::kit::{one_input, Ctx, Outcome};
use cabwipe_node::transport::{In, Out};

pub fn run(k: &mut Ctx, params: &AdmittanceParams) -> Result<()> {
    let generation = k.generation;
    let rate = k.rate;
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    let input = In::<ContactState>::open(ports, CONTACT_STATE)?;
    let out = Out::<ForceTwist>::open(ports, FORCE_TWIST)?;
    let mut st = Admittance::new(params, generation);
    one_input(graph, &input, rate, stats, skips, |c| {
        Ok(match st.step(&c) {
            Some(o) => {
                out.send(o)?;
                Outcome::Published
            }
            None => Outcome::Rejected,
        })
    })?;
    Ok(())
}
