//! From a [`Dae`] to the [`Layout`] that assembles it: each instance's index tables (where its
//! kernel's inputs come from, where its outputs go) and the Jacobian's pattern, the union of
//! every instance's blocks.

use mbd_contract::{CscPattern, InstanceLayout, Layout, Src};

use super::{Dae, Input, LowerError, Part, Row, Side, SideRef};

/// One instance's tables before the pattern is known: its kernel, inputs, rows, output
/// columns, roots, Jacobian cells (row, column, whether by a rate) and acceleration rows.
type Draft = (
    usize,
    Vec<Src>,
    Vec<Option<usize>>,
    Vec<usize>,
    Vec<usize>,
    Vec<Option<(usize, usize, bool)>>,
    Vec<usize>,
);

/// The layout of a lowered model.
pub fn layout(dae: &Dae) -> Result<Layout, LowerError> {
    let n = dae.n_unknowns();
    let eta = dae.eta();
    let mut entries = Vec::new();
    let mut draft = Vec::new();
    for inst in &dae.instances {
        let k = &dae[inst.kernel];
        let side_src = |side: Side, part: Part, c: usize| match inst[side] {
            SideRef::Body(b) => {
                let q = dae.bodies[b.index()].q;
                match part {
                    Part::Q => Src::Y(q + c),
                    Part::QDot => Src::Yp(q + c),
                    Part::V => Src::Y(q + 7 + c),
                    Part::A => Src::Yp(q + 7 + c),
                }
            }
            SideRef::Frame(f) => match part {
                Part::Q => Src::Frame(21 * f.index() + c),
                Part::QDot | Part::V => Src::Frame(21 * f.index() + 7 + c),
                Part::A => Src::Frame(21 * f.index() + 14 + c),
            },
        };
        let inputs: Vec<Src> = k
            .inputs
            .iter()
            .map(|i| match *i {
                Input::Side { side, part, k } => side_src(side, part, k),
                Input::Own { k, rate: false } => Src::Y(inst.own[k]),
                Input::Own { k, rate: true } => Src::Yp(inst.own[k]),
                Input::Other { instance, k } => Src::Y(dae[instance].own[k]),
                Input::Data(d) => Src::Data(inst.data[d]),
                Input::Param(p) => Src::Param(p),
                Input::Time => Src::Time,
                Input::Signal { signal, order } => Src::Signal(3 * signal + order),
            })
            .collect();
        let side_row = |side: Side, offset: usize| match inst[side] {
            SideRef::Body(b) => Some(dae.bodies[b.index()].q + offset),
            SideRef::Frame(_) => None,
        };
        let mut output_cols = Vec::new();
        let mut roots = Vec::new();
        let rows: Vec<Option<usize>> = k
            .residual
            .iter()
            .map(|(row, _)| match *row {
                Row::Kin { side, k } => side_row(side, k),
                Row::Dyn { side, k } => side_row(side, 7 + k),
                Row::Position(c) => Some(dae.mu + inst.constraint + c),
                Row::Velocity(c) => Some(eta + inst.constraint + c),
                Row::State(x) => Some(inst.own[2 * k.constraints() + x]),
                Row::Output(c) => {
                    output_cols.push(inst.output + c);
                    None
                }
                Row::Root(c) => {
                    roots.push(inst.root + c);
                    None
                }
            })
            .collect();
        let cells: Vec<Option<(usize, usize, bool)>> = k
            .jacobian
            .iter()
            .map(|&(row, input, _)| {
                let r = rows[row]?;
                match inputs[input] {
                    Src::Y(c) => Some((r, c, false)),
                    Src::Yp(c) => Some((r, c, true)),
                    _ => None,
                }
            })
            .collect();
        entries.extend(cells.iter().flatten().map(|&(r, c, _)| (r, c)));
        let accel = k.accel.iter().map(|(c, _)| inst.constraint + c).collect();
        draft.push((
            inst.kernel.index(),
            inputs,
            rows,
            output_cols,
            roots,
            cells,
            accel,
        ));
    }
    let pattern = CscPattern::from_entries(n, entries)
        .map_err(|e| LowerError::Internal(format!("the Jacobian pattern: {e}")))?;
    let instances = draft
        .into_iter()
        .map(
            |(kernel, inputs, rows, output_cols, roots, cells, accel): Draft| InstanceLayout {
                kernel,
                inputs: inputs.into(),
                rows: rows.into(),
                output_cols: output_cols.into(),
                roots: roots.into(),
                jac: cells
                    .into_iter()
                    .map(|c| {
                        c.and_then(|(r, col, rate)| pattern.find(r, col).map(|slot| (slot, rate)))
                    })
                    .collect(),
                accel: accel.into(),
            },
        )
        .collect();
    Ok(Layout {
        description: dae.description.clone(),
        differential: dae.differential.clone().into(),
        data: dae.data.outputs.len(),
        instances,
        pattern,
        initial: dae.bodies.iter().map(|b| b.initial).collect(),
        constraints: dae.constraints,
        mu: dae.mu,
        states: dae.states.clone(),
        unbalances: dae.unbalances.clone().into(),
        checks: dae.checks.clone().into(),
        data_owners: dae.data_owners.clone().into(),
        instance_owners: dae.instance_owners.clone().into(),
    })
}
