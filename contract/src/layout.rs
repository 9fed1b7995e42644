//! The index tables that assemble a model from its element kernels: where each kernel input
//! comes from, where each output goes, and the Jacobian's pattern.
//!
//! The model is `F(t, y, y') = Σ_instances scatter(kernel(gather(t, y, y', data, params,
//! frames)))`: each instance gathers its inputs ([`Src`]), its kernel computes its residual
//! contributions, which are added into global rows; the Jacobian `∂F/∂y + c_j ∂F/∂y'` is
//! assembled the same way from the kernels' derivative outputs, each entry scaled by `c_j`
//! when it is a derivative with respect to a rate.

use std::fmt;
use std::ops::Range;

use crate::rules::Check;
use crate::{CscPattern, Description, List, PatternError, Text};

/// Where a kernel input's value comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Src {
    /// Unknown `i`.
    Y(usize),
    /// The rate of unknown `i`.
    Yp(usize),
    /// Per-instance data slot `i`.
    Data(usize),
    /// Param `i`.
    Param(usize),
    /// Time.
    Time,
    /// Frame value `i` (21 per frame: q, q̇, q̈).
    Frame(usize),
    /// Signal value `i` (3 per signal of [`crate::description::Description::signals`]: its
    /// value, rate and second rate at the evaluation's time).
    Signal(usize),
}

impl Src {
    /// Whether the value stays the same between evaluations (data and params change only
    /// when a param is set).
    pub fn is_constant(self) -> bool {
        matches!(self, Src::Data(_) | Src::Param(_))
    }
}

/// One element instance: its kernel and index tables.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceLayout {
    /// Which kernel.
    pub kernel: usize,
    /// Where each input comes from.
    pub inputs: List<Src>,
    /// The global row of each residual output (`None`: not a residual row — a frame's row,
    /// or an output column).
    pub rows: List<Option<usize>>,
    /// For output kernels: the output column of each residual output.
    pub output_cols: List<usize>,
    /// For root kernels: the root function ([`crate::description::Description::roots`]) of
    /// each residual output.
    pub roots: List<usize>,
    /// For each Jacobian output: its value slot in the pattern and whether it is a
    /// derivative with respect to a rate (scaled by `c_j`).
    pub jac: List<Option<(usize, bool)>>,
    /// The global constraint index of each acceleration-level output.
    pub accel: List<usize>,
}

/// Everything about a model except its kernels' formulas. A compiled model holds one as
/// static data; the interpreter builds the same value.
///
/// Unknowns, in order: 14 per body ([`crate::description::BodyUnknowns`]), the bearings'
/// loop unknowns (each bearing's transfer-function states, then its control signal), then μ
/// and η of every scalar constraint.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// What the model is: names, params with their defaults, bodies, outputs.
    pub description: Description,
    /// Which unknowns are differential.
    pub differential: List<bool>,
    /// Number of per-instance data slots.
    pub data: usize,
    /// The instances.
    pub instances: List<InstanceLayout>,
    /// The Jacobian's pattern.
    pub pattern: CscPattern,
    /// For each body of the description: the data slot of its initial q and w (14 values).
    pub initial: List<usize>,
    /// Number of scalar constraints.
    pub constraints: usize,
    /// Index of μ_0 (η_0 is `mu + constraints`).
    pub mu: usize,
    /// The elements' own unknowns: the bearings' loop unknowns, bearing by bearing (its
    /// transfer-function states, differential, initially zero, each one's residual row
    /// ẋ − (A x + B u), linear in ẋ with coefficient one; then its control signal,
    /// [`crate::description::Bearing::control`]: algebraic, its row u − y_c(x_c, e), linear in
    /// u with coefficient one and free of every other algebraic unknown of the range; then,
    /// with a power loss, its hold, [`crate::description::Bearing::hold`]: algebraic, its row
    /// (1 − σ(t))(h − i_c) + σ(t) ḣ, with coefficient one on h until the power loss; with a
    /// voltage limit, its coils' currents, differential, initially zero, each row
    /// di/dt − (1 − σ(t))(V − R i)/L with coefficient one on di/dt), then
    /// the touchdown bearings' race speeds (differential, initially zero, each row
    /// ω̇ − M/I with coefficient one on ω̇). The algebraic unknowns of the range are exactly
    /// the control signals and the holds (checked by [`Layout::validate`]).
    pub states: Range<usize>,
    /// The instance of each unbalance of the description, in its order (what
    /// `Model::switch_unbalances` in the runtime leaves out).
    pub unbalances: List<usize>,
    /// The ruled values that depend on params ([`crate::rules`]), checked whenever a param
    /// is set.
    pub checks: List<Check>,
    /// The first data slot of each item's data, and the item as messages name it ("mount
    /// `base` (line 30)"), in slot order: who owns a data value that is not finite.
    pub data_owners: List<(usize, Text)>,
    /// The first instance of each item's instances, and the item, in instance order: who
    /// computes a residual that is not finite.
    pub instance_owners: List<(usize, Text)>,
}

/// Why a model's data is refused: a value breaks a [`Check`], or a value derived from the
/// params is not finite.
#[derive(Clone, Debug, PartialEq)]
pub struct Refusal {
    /// What is wrong, located in the model's text where possible.
    pub message: String,
    /// The params the offending value depends on (indices into the description's params;
    /// empty when not known).
    pub params: Vec<usize>,
}

/// A [`Layout`] whose tables do not fit together (a bug of whatever made it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LayoutError {
    /// The Jacobian's pattern is not a valid CSC pattern.
    Pattern(PatternError),
    /// A table's length is not what the model's size asks.
    Length {
        /// The table.
        table: &'static str,
        /// The length it must have.
        expected: usize,
        /// Its length.
        found: usize,
    },
    /// The kernels' data and frame programs do not have the layout's numbers of params,
    /// data slots, frames or signals.
    Programs {
        /// What does not fit: `params`, `data slots`, `frames`, `signals`.
        what: &'static str,
        /// The layout's number.
        layout: usize,
        /// The kernels' number.
        kernels: usize,
    },
    /// An instance whose tables do not have its kernel's numbers of inputs or outputs, or
    /// whose kernel does not exist.
    Shape {
        /// The instance.
        instance: usize,
        /// Its kernel.
        kernel: usize,
        /// What does not fit: `inputs`, `rows`, `Jacobian`, `acceleration rows`; `None` for a
        /// kernel that does not exist.
        what: Option<&'static str>,
    },
    /// An unknown whose differential flag is not what the layout's tables make it: a
    /// bearing's loop state flagged algebraic, or an algebraic unknown among the loop
    /// unknowns that is no bearing's control signal.
    Flag {
        /// The unknown.
        unknown: usize,
        /// The flag it must have.
        differential: bool,
    },
    /// An index in a table is out of its range.
    OutOfRange {
        /// The table.
        table: &'static str,
        /// The index.
        index: usize,
        /// The number of things it indexes.
        bound: usize,
    },
}

impl fmt::Display for LayoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LayoutError::Pattern(e) => write!(f, "the Jacobian's pattern: {e}"),
            LayoutError::Length {
                table,
                expected,
                found,
            } => write!(
                f,
                "the layout's {table} has {found} entries, not {expected}"
            ),
            LayoutError::OutOfRange {
                table,
                index,
                bound,
            } => write!(f, "the layout's {table} has index {index}, beyond {bound}"),
            LayoutError::Flag {
                unknown,
                differential,
            } => write!(
                f,
                "the layout's unknown {unknown} must be {}",
                if *differential {
                    "differential"
                } else {
                    "algebraic"
                }
            ),
            LayoutError::Programs {
                what,
                layout,
                kernels,
            } => write!(
                f,
                "the layout has {layout} {what}, the kernels' programs {kernels}"
            ),
            LayoutError::Shape {
                instance,
                kernel,
                what: Some(what),
            } => write!(
                f,
                "the layout's instance {instance} does not fit kernel {kernel}: its {what}"
            ),
            LayoutError::Shape {
                instance,
                kernel,
                what: None,
            } => write!(
                f,
                "the layout's instance {instance} has kernel {kernel}, which the kernels lack"
            ),
        }
    }
}

impl std::error::Error for LayoutError {}

impl From<PatternError> for LayoutError {
    fn from(e: PatternError) -> Self {
        LayoutError::Pattern(e)
    }
}

/// `Ok` when `index < bound`.
fn within(table: &'static str, index: usize, bound: usize) -> Result<(), LayoutError> {
    if index < bound {
        Ok(())
    } else {
        Err(LayoutError::OutOfRange {
            table,
            index,
            bound,
        })
    }
}

/// The item owning `index` in a list of (first index, item) in order of the first index.
fn owner(owners: &[(usize, Text)], index: usize) -> Option<&str> {
    let after = owners.partition_point(|(first, _)| *first <= index);
    Some(&owners[after.checked_sub(1)?].1)
}

/// `Ok` when `found == expected`.
fn length(table: &'static str, found: usize, expected: usize) -> Result<(), LayoutError> {
    if found == expected {
        Ok(())
    } else {
        Err(LayoutError::Length {
            table,
            expected,
            found,
        })
    }
}

impl Layout {
    /// Checks that every instance has its kernel's numbers of inputs and outputs, and the
    /// data and frame programs the layout's numbers of params, data slots and frames, as
    /// `kernels` evaluate them; returns the most outputs of any instance's kernel.
    pub fn fits(&self, kernels: &impl crate::Kernels) -> Result<usize, LayoutError> {
        let programs = kernels.programs();
        let d = &self.description;
        for (what, layout, kernels) in [
            ("params", d.params.len(), programs.params),
            ("data slots", self.data, programs.data),
            ("frames", d.frames.len(), programs.frames),
            ("signals", d.signals.len(), programs.signals),
        ] {
            if layout != kernels {
                return Err(LayoutError::Programs {
                    what,
                    layout,
                    kernels,
                });
            }
        }
        let mut most = 0;
        for (instance, inst) in self.instances.iter().enumerate() {
            let misfit = |what| LayoutError::Shape {
                instance,
                kernel: inst.kernel,
                what,
            };
            let shape = kernels.shape(inst.kernel).ok_or(misfit(None))?;
            let checks = [
                ("inputs", inst.inputs.len(), shape.inputs),
                ("rows", inst.rows.len(), shape.residual),
                ("Jacobian", inst.jac.len(), shape.jacobian),
                ("acceleration rows", inst.accel.len(), shape.accel),
            ];
            if let Some((what, _, _)) = checks.iter().find(|(_, a, b)| a != b) {
                return Err(misfit(Some(what)));
            }
            most = most.max(shape.outputs());
        }
        Ok(most)
    }

    /// Number of unknowns.
    pub fn n_unknowns(&self) -> usize {
        self.description.unknowns.len()
    }

    /// Checks that every index of every table is in range, so that assembling the model
    /// cannot index out of bounds.
    pub fn validate(&self) -> Result<(), LayoutError> {
        let d = &self.description;
        let n = self.n_unknowns();
        self.pattern.validate()?;
        length("pattern's rows", self.pattern.n_rows(), n)?;
        length("pattern's columns", self.pattern.n_cols(), n)?;
        length("differential flags", self.differential.len(), n)?;
        length("initial values", self.initial.len(), d.bodies.len())?;
        for (body, &slot) in d.bodies.iter().zip(self.initial.iter()) {
            within("body unknowns", body.unknowns.q + 13, n)?;
            within("initial values", slot + 13, self.data)?;
        }
        within("multipliers", self.mu + 2 * self.constraints, n + 1)?;
        within("states", self.states.end, n + 1)?;
        self.validate_loops()?;
        length("unbalances", self.unbalances.len(), d.unbalances.len())?;
        for (&k, unbalance) in self.unbalances.iter().zip(d.unbalances.iter()) {
            within("unbalances", k, self.instances.len())?;
            within("unbalances' bodies", unbalance.body.index(), d.bodies.len())?;
        }
        for (table, owners, bound) in [
            ("data owners", &self.data_owners, self.data),
            // The last item may own no instance (its first index is the number of instances).
            (
                "instance owners",
                &self.instance_owners,
                self.instances.len() + 1,
            ),
        ] {
            for (first, _) in owners.iter() {
                within(table, *first, bound)?;
            }
            for pair in owners.windows(2) {
                // In order: each first index at most the next one.
                within(table, pair[0].0, pair[1].0 + 1)?;
            }
        }
        for check in self.checks.iter() {
            within("checks", check.slots().end, self.data + 1)?;
            for &p in check.params.iter() {
                within("checks' params", p, d.params.len())?;
            }
        }
        for signal in d.signals.iter() {
            within(
                "signals' data",
                signal.data + signal.law.slots(),
                self.data + 1,
            )?;
        }
        let frames = 21 * d.frames.len();
        for inst in self.instances.iter() {
            for &src in inst.inputs.iter() {
                match src {
                    Src::Y(i) | Src::Yp(i) => within("inputs", i, n)?,
                    Src::Data(i) => within("inputs", i, self.data)?,
                    Src::Param(i) => within("inputs", i, d.params.len())?,
                    Src::Frame(i) => within("inputs", i, frames)?,
                    Src::Signal(i) => within("inputs", i, 3 * d.signals.len())?,
                    Src::Time => {}
                }
            }
            for &row in inst.rows.iter().flatten() {
                within("rows", row, n)?;
            }
            if !inst.output_cols.is_empty() {
                length("output columns", inst.output_cols.len(), inst.rows.len())?;
            }
            for &col in inst.output_cols.iter() {
                within("output columns", col, d.outputs.len())?;
            }
            if !inst.roots.is_empty() {
                length("roots", inst.roots.len(), inst.rows.len())?;
                if !inst.output_cols.is_empty() || inst.rows.iter().any(Option::is_some) {
                    return Err(LayoutError::Length {
                        table: "a root kernel's rows and output columns",
                        expected: 0,
                        found: inst.output_cols.len() + inst.rows.iter().flatten().count(),
                    });
                }
            }
            for &root in inst.roots.iter() {
                within("roots", root, d.roots.len())?;
            }
            for &(slot, _) in inst.jac.iter().flatten() {
                within("Jacobian slots", slot, self.pattern.nnz())?;
            }
            for &c in inst.accel.iter() {
                within("acceleration rows", c, self.constraints)?;
            }
        }
        Ok(())
    }

    /// Checks the bearings' loop unknowns against [`Layout::states`]: every bearing's states
    /// and control signal in the range, the states differential, and the algebraic unknowns
    /// of the range exactly the control signals (so that the initial values may set each
    /// control signal from its own row alone).
    fn validate_loops(&self) -> Result<(), LayoutError> {
        let states = self.states.clone();
        let flag = |unknown: usize, differential: bool| {
            if self.differential[unknown] == differential {
                Ok(())
            } else {
                Err(LayoutError::Flag {
                    unknown,
                    differential,
                })
            }
        };
        let inside = |i: usize| {
            if states.contains(&i) {
                Ok(())
            } else {
                Err(LayoutError::OutOfRange {
                    table: "bearings' loop unknowns",
                    index: i,
                    bound: states.end,
                })
            }
        };
        for bearing in self.description.bearings.iter() {
            for i in bearing.states.iter().flat_map(|r| r.clone()) {
                inside(i)?;
                flag(i, true)?;
            }
            inside(bearing.control)?;
            flag(bearing.control, false)?;
            if let Some(hold) = bearing.hold {
                inside(hold)?;
                flag(hold, false)?;
            }
            for i in bearing.coils.clone() {
                inside(i)?;
                flag(i, true)?;
            }
        }
        for race in self.description.touchdowns.iter().filter_map(|t| t.race) {
            inside(race)?;
            flag(race, true)?;
        }
        let mut controls: Vec<usize> = self
            .description
            .bearings
            .iter()
            .flat_map(|b| std::iter::once(b.control).chain(b.hold))
            .collect();
        controls.sort_unstable();
        let algebraic: Vec<usize> = states.filter(|&i| !self.differential[i]).collect();
        if algebraic != controls {
            return match algebraic
                .iter()
                .find(|i| controls.binary_search(i).is_err())
            {
                Some(&i) => flag(i, true),
                // Every algebraic unknown is a control signal, so two bearings share one.
                None => Err(LayoutError::Length {
                    table: "bearings' control signals",
                    expected: controls.len(),
                    found: algebraic.len(),
                }),
            };
        }
        Ok(())
    }

    /// The item whose elaboration made instance `k`, as messages name it ("mount `base` (line
    /// 30)").
    pub fn instance_owner(&self, k: usize) -> Option<&str> {
        owner(&self.instance_owners, k)
    }

    /// The item that owns data slot `slot`, as messages name it ("signal `heave` (line 3)").
    pub fn data_owner(&self, slot: usize) -> Option<&str> {
        owner(&self.data_owners, slot)
    }

    /// Why `data` (the data program's values for some params) is not a valid model, if it is
    /// not: the first check it breaks, else the first data slot that is not finite.
    pub fn refusal(&self, data: &[f64]) -> Option<Refusal> {
        if let Some((check, message)) = self
            .checks
            .iter()
            .find_map(|c| c.breach(data).map(|m| (c, m)))
        {
            return Some(Refusal {
                message,
                params: check.params.to_vec(),
            });
        }
        let slot = data.iter().position(|x| !x.is_finite())?;
        let what = "a value derived from the params is not finite";
        let message = match self.data_owner(slot) {
            Some(item) => format!("{item}: {what} (data slot {slot})"),
            None => format!("{what} (data slot {slot})"),
        };
        Some(Refusal {
            message,
            params: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::description::{Attachment, Bearing, BearingLaw, FrameId, Port};

    /// A layout of one bearing's loop alone: two controller states (unknowns 0 and 1) and its
    /// control signal (2), with these differential flags.
    fn one_loop(differential: [bool; 3], control: usize) -> Layout {
        let port = Port {
            on: Attachment::Frame(FrameId(0)),
            point: [0.0; 3],
        };
        let bearing = Bearing {
            name: "amb".into(),
            law: BearingLaw::Linear,
            rotor: port,
            stator: port,
            axis: [1.0, 0.0, 0.0],
            air_gap: None,
            clearance: None,
            states: [0..0, 0..2, 2..2],
            control,
            faults: Default::default(),
            hold: None,
            coils: 0..0,
            roots: 0..0,
        };
        let unknown = |name: &'static str| crate::description::Unknown {
            name: name.into(),
            of: crate::description::UnknownOf::BearingControl {
                bearing: crate::description::BearingId(0),
            },
        };
        Layout {
            description: Description {
                bearings: vec![bearing].into(),
                unknowns: vec![unknown("x0"), unknown("x1"), unknown("u")].into(),
                ..Description::default()
            },
            differential: differential.to_vec().into(),
            data: 0,
            instances: vec![].into(),
            pattern: CscPattern::dense(3),
            initial: vec![].into(),
            constraints: 0,
            mu: 3,
            states: 0..3,
            unbalances: vec![].into(),
            checks: vec![].into(),
            data_owners: vec![].into(),
            instance_owners: vec![].into(),
        }
    }

    /// The loop unknowns' flags follow the description: the states differential, the control
    /// signal algebraic, and no other algebraic unknown among them.
    #[test]
    fn a_bearings_loop_unknowns_are_validated() {
        assert_eq!(one_loop([true, true, false], 2).validate(), Ok(()));
        let flag = |unknown, differential| {
            Err(LayoutError::Flag {
                unknown,
                differential,
            })
        };
        assert_eq!(one_loop([true, true, true], 2).validate(), flag(2, false));
        assert_eq!(one_loop([true, false, false], 2).validate(), flag(1, true));
        let mut outside = one_loop([true, true, false], 2);
        outside.states = 0..2;
        assert_eq!(
            outside.validate(),
            Err(LayoutError::OutOfRange {
                table: "bearings' loop unknowns",
                index: 2,
                bound: 2
            })
        );
        // The control signal an algebraic unknown, but the wrong one: state 1 is then
        // flagged algebraic, which its stage forbids.
        assert_eq!(one_loop([true, false, true], 1).validate(), flag(1, true));
    }

    /// One instance per described unbalance, each an instance of the layout.
    #[test]
    fn the_unbalances_instances_are_validated() {
        let mut layout = one_loop([true, true, false], 2);
        layout.unbalances = vec![0].into();
        assert_eq!(
            layout.validate(),
            Err(LayoutError::Length {
                table: "unbalances",
                expected: 0,
                found: 1
            })
        );
        let unbalance = crate::description::Unbalance {
            name: "u".into(),
            body: crate::description::BodyId(0),
        };
        layout.description.unbalances = vec![unbalance].into();
        assert_eq!(
            layout.validate(),
            Err(LayoutError::OutOfRange {
                table: "unbalances",
                index: 0,
                bound: 0
            })
        );
    }
}
