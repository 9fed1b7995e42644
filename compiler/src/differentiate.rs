//! The `differentiate` stage: each kernel's Jacobian, ∂residual\[row\]/∂input for every input
//! that is an unknown or its rate (the sides' q, q̇, w, ẇ, the element's own unknowns and
//! those of other instances it reads), by forward symbolic differentiation on the kernel's DAG
//! ([`crate::dag::Dag::tangent`]: one directional derivative per input, its seed 1). Entries
//! that fold to a constant zero are not kept, so the Jacobian's pattern is what the equations
//! touch. Output kernels have no Jacobian.

use std::collections::HashMap;

use crate::dae::{Dae, Input, Kernel, Lowered, Row};
use crate::dag::{ExprId, VarId};

/// The lowered model with every kernel's Jacobian.
pub fn differentiate(lowered: Lowered) -> Dae {
    let mut dae = lowered.0;
    for kernel in &mut dae.kernels {
        jacobian(kernel);
    }
    dae
}

fn jacobian(kernel: &mut Kernel) {
    if matches!(
        kernel.residual.first(),
        Some((Row::Output(_) | Row::Root(_), _))
    ) {
        return; // outputs and roots have no Jacobian
    }
    let outputs: Vec<ExprId> = kernel.residual.iter().map(|r| r.1).collect();
    let one = kernel.dag.constant(1.0);
    for (index, input) in kernel.inputs.clone().into_iter().enumerate() {
        if !matches!(
            input,
            Input::Side { .. } | Input::Own { .. } | Input::Other { .. }
        ) {
            continue;
        }
        let seeds = HashMap::from([(VarId::from_index(index), one)]);
        let d = kernel.dag.tangent(&outputs, &seeds);
        for (row, e) in d.into_iter().enumerate() {
            if kernel.dag.as_const(e) != Some(0.0) {
                kernel.jacobian.push((row, index, e));
            }
        }
    }
}
