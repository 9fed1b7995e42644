//! The model's [`Description`] from what lowering laid out: its params, frames, bodies,
//! shafts, bearings, constraints, outputs, and what each unknown belongs to. Geometry and
//! spins are evaluated at the params' defaults.

use std::collections::HashMap;

use mbd_contract::description::{
    self as d, Attachment, BearingId, BodyId, BodyKind, BodyPart, BodyUnknowns, ConstraintId,
    ConstraintKind, Description, Level, ParamId, ShaftId, Unknown, UnknownOf,
};
use mbd_dsl::ast::{Expr, ExprKind, Item};

use super::rotor::{FaultCoefs, internal};
use super::sym::V3;
use super::{Builder, Input, LowerError, SideRef};
use crate::check::FUNCTIONS;
use crate::dag::{ExprId, VarId};
use crate::model::{BodyRef, Law, Marker};

/// What lowering notes for the description as it goes, beyond its bodies, frames and
/// instances.
#[derive(Default)]
pub(super) struct Notes {
    /// The shafts, in source order.
    pub shafts: Vec<ShaftNotes>,
    /// The bearings, in source order.
    pub bearings: Vec<BearingNotes>,
    /// The unbalances, in source order.
    pub unbalances: Vec<d::Unbalance>,
    /// Each instance that holds constraints, with what they constrain.
    pub constraints: Vec<(usize, ConstraintKind)>,
    /// The output columns.
    pub outputs: Vec<d::Output>,
    /// The root functions.
    pub roots: Vec<d::Root>,
    /// The touchdown bearings, in source order.
    pub touchdowns: Vec<TouchdownNotes>,
    /// The signals, in source order.
    pub signals: Vec<d::Signal>,
}

/// A touchdown bearing, its geometry as data expressions.
pub(super) struct TouchdownNotes {
    pub name: String,
    pub kind: d::TouchdownKind,
    pub rotor: Marker,
    pub stator: Marker,
    pub axis: V3,
    pub clearance: ExprId,
    pub radius: ExprId,
    pub roots: std::ops::Range<usize>,
    pub outputs: std::ops::Range<usize>,
    /// Its forces' instance (whose own unknown is the race's spin, if it has a race).
    pub instance: usize,
}

/// A shaft's geometry and spin, as data expressions.
pub(super) struct ShaftNotes {
    pub start: V3,
    pub axis: V3,
    pub spin: ExprId,
    pub damping: ExprId,
    pub sections: Vec<SectionNotes>,
    pub disks: Vec<DiskNotes>,
}

/// A shaft section.
pub(super) struct SectionNotes {
    pub first_node: usize,
    pub elements: usize,
    pub diameter: ExprId,
    pub inner_diameter: ExprId,
}

/// A disk on a shaft node.
pub(super) struct DiskNotes {
    pub node: usize,
    pub mass: ExprId,
    pub ip: ExprId,
    pub id: ExprId,
}

/// A bearing's axis, gaps and faults, as data expressions, the orders of its loop's stages
/// and its roots.
pub(super) struct BearingNotes {
    pub axis: V3,
    pub air_gap: Option<ExprId>,
    pub clearance: Option<ExprId>,
    pub orders: [usize; 3],
    pub faults: FaultCoefs,
    pub roots: std::ops::Range<usize>,
}

/// An output's unit: its `unit` field, or else the unit its expression's outermost call fixes
/// ([`unit_of`]), or empty.
pub(super) fn output_unit(item: &Item) -> String {
    let given = item.fields().find(|f| f.name.text == "unit");
    match given.map(|f| &f.value.kind) {
        Some(ExprKind::Text(unit)) => unit.clone(),
        _ => item.value.as_ref().map_or("", unit_of).to_string(),
    }
}

/// The unit an output's expression has when its outermost call fixes it (`gap(b)`: m,
/// `position(m).z`: m), or empty.
pub(super) fn unit_of(e: &Expr) -> &'static str {
    match &e.kind {
        ExprKind::Call { func, .. } => FUNCTIONS
            .iter()
            .find(|f| f.name == func.text)
            .map_or("", |f| f.unit),
        ExprKind::Member { base, .. } | ExprKind::Index { base, .. } => unit_of(base),
        ExprKind::Neg(inner) => unit_of(inner),
        _ => "",
    }
}

/// The names of a body's unknowns, in order: q = [r, λ], then w = [v, λ̇].
const BODY_UNKNOWNS: [(&str, BodyPart, u8); 14] = [
    ("x", BodyPart::Position, 0),
    ("y", BodyPart::Position, 1),
    ("z", BodyPart::Position, 2),
    ("l0", BodyPart::Orientation, 0),
    ("l1", BodyPart::Orientation, 1),
    ("l2", BodyPart::Orientation, 2),
    ("l3", BodyPart::Orientation, 3),
    ("vx", BodyPart::Velocity, 0),
    ("vy", BodyPart::Velocity, 1),
    ("vz", BodyPart::Velocity, 2),
    ("dl0", BodyPart::Rate, 0),
    ("dl1", BodyPart::Rate, 1),
    ("dl2", BodyPart::Rate, 2),
    ("dl3", BodyPart::Rate, 3),
];

fn id(i: usize) -> u32 {
    u32::try_from(i).unwrap_or(u32::MAX)
}

impl Builder<'_> {
    fn vector(&self, v: V3) -> [f64; 3] {
        v.map(|x| self.value_at_defaults(x))
    }

    /// How one param sets `e`: `Some` when `e` is `slope · param + offset` in exactly one
    /// param (its derivative by that param a constant, by every other zero).
    fn linear_in_one_param(&self, e: ExprId) -> Option<d::SpinParam> {
        let mut dag = self.data.dag.clone();
        let one = dag.constant(1.0);
        let mut found = None;
        for (v, input) in self.data.inputs.iter().enumerate() {
            let Input::Param(p) = *input else { continue };
            let seeds = HashMap::from([(VarId::from_index(v), one)]);
            let slope = dag.tangent(&[e], &seeds)[0];
            match dag.as_const(slope) {
                Some(0.0) => {}
                Some(slope) if found.is_none() && slope.is_finite() => found = Some((p, slope)),
                _ => return None,
            }
        }
        let (p, slope) = found?;
        Some(d::SpinParam {
            param: ParamId(id(p)),
            slope,
            offset: self.value_at_defaults(e) - slope * self.params[p].1,
        })
    }

    fn attachment(&self, marker: &Marker) -> Result<d::Port, LowerError> {
        let on = match self.side_of(marker.owner)? {
            SideRef::Body(b) => Attachment::Body(b),
            SideRef::Frame(f) => Attachment::Frame(f),
        };
        Ok(d::Port {
            on,
            point: marker.offset_value,
        })
    }

    /// The description, once every item is lowered and each instance's own unknowns are
    /// placed (`mu`: the first multiplier; `states`: the first loop unknown).
    pub(super) fn describe(
        &self,
        data: &[f64],
        mu: usize,
        states: usize,
    ) -> Result<Description, LowerError> {
        let model = self.model;
        let params = model.params.iter().map(|p| d::Param {
            name: p.name.clone().into(),
            default: p.default,
            unit: p.unit.clone().into(),
            doc: p.doc.clone().into(),
        });
        let frames = self.frames.iter().map(|f| d::Frame {
            name: f.name.clone().into(),
            moving: f.motion.outputs[7..]
                .iter()
                .any(|&e| f.motion.dag.as_const(e) != Some(0.0)),
        });
        let kinds: HashMap<usize, BodyRef> =
            self.body_index.iter().map(|(&r, &i)| (i, r)).collect();
        let bodies = self.bodies.iter().enumerate().map(|(i, b)| {
            let initial = &data[b.initial..b.initial + 14];
            d::Body {
                name: b.name.clone().into(),
                kind: match kinds.get(&i) {
                    Some(&BodyRef::ShaftNode { shaft, node }) => BodyKind::ShaftNode {
                        shaft: ShaftId(id(shaft)),
                        node: id(node),
                    },
                    _ => BodyKind::Rigid,
                },
                unknowns: BodyUnknowns { q: b.q },
                initial_spin: d::body_angular_velocity(
                    std::array::from_fn(|k| initial[3 + k]),
                    std::array::from_fn(|k| initial[10 + k]),
                ),
            }
        });
        let shafts = model.shafts.iter().zip(&self.notes.shafts).enumerate();
        let shafts = shafts.map(|(k, (shaft, notes))| {
            let nodes = shaft.nodes.iter().enumerate().map(|(node, &x)| {
                let at = self.body_index.get(&BodyRef::ShaftNode { shaft: k, node });
                let body = at.ok_or_else(|| internal("a shaft node without its body"))?;
                Ok(d::ShaftNode {
                    body: BodyId(id(*body)),
                    x,
                })
            });
            let nodes: Result<Vec<d::ShaftNode>, LowerError> = nodes.collect();
            let sections = notes.sections.iter().map(|s| {
                let end = (s.first_node + s.elements).min(shaft.nodes.len() - 1);
                let [diameter, inner_diameter] =
                    [s.diameter, s.inner_diameter].map(|e| self.value_at_defaults(e));
                d::Section {
                    length: shaft.nodes[end] - shaft.nodes[s.first_node],
                    diameter,
                    inner_diameter,
                    elements: id(s.elements),
                }
            });
            let disks = shaft
                .disks
                .iter()
                .zip(&notes.disks)
                .map(|((name, _), disk)| {
                    let [mass, ip, diametral] =
                        [disk.mass, disk.ip, disk.id].map(|e| self.value_at_defaults(e));
                    d::Disk {
                        name: name.clone().into(),
                        node: id(disk.node),
                        mass,
                        ip,
                        id: diametral,
                    }
                });
            Ok(d::Shaft {
                name: shaft.name.clone().into(),
                start: self.vector(notes.start),
                axis: self.vector(notes.axis),
                nodes: nodes?.into(),
                sections: sections.collect(),
                disks: disks.collect(),
                damping: self.value_at_defaults(notes.damping),
                spin: d::Spin {
                    rate: self.value_at_defaults(notes.spin),
                    param: self.linear_in_one_param(notes.spin),
                },
            })
        });
        let shafts: Result<Vec<d::Shaft>, LowerError> = shafts.collect();
        // Each bearing's loop unknowns: its stages' states, then its control signal.
        let bearing_states = |k: usize, notes: &BearingNotes| {
            let inst = &self.instances[self.bearing_instances[k].index()];
            let first = states + inst.state;
            let [a, b, c] = notes.orders;
            let stages = [
                first..first + a,
                first + a..first + a + b,
                first + a + b..first + a + b + c,
            ];
            (stages, first + a + b + c)
        };
        let bearings = model.bearings.iter().zip(&self.notes.bearings).enumerate();
        let bearings = bearings.map(|(k, (b, notes))| {
            let gap = |e: Option<ExprId>| e.map(|e| self.value_at_defaults(e));
            let (states, control) = bearing_states(k, notes);
            let faults = &notes.faults;
            let tau = faults.power.map(|(_, tau)| tau);
            let coils = faults.voltage;
            Ok(d::Bearing {
                name: b.name.clone().into(),
                law: match b.law {
                    Law::Linear => d::BearingLaw::Linear,
                    Law::Nonlinear => d::BearingLaw::Nonlinear,
                },
                rotor: self.attachment(&b.rotor)?,
                stator: self.attachment(&b.stator)?,
                axis: self.vector(notes.axis),
                air_gap: gap(notes.air_gap),
                clearance: gap(notes.clearance),
                states,
                control,
                faults: d::Faults {
                    power_loss: gap(faults.power.map(|(at, _)| at)),
                    coil_time_constant: gap(tau).unwrap_or(0.0),
                    max_current: gap(faults.limit),
                    max_voltage: gap(coils.map(|c| c.max_voltage)),
                    coil_inductance: gap(coils.map(|c| c.inductance)),
                    coil_resistance: gap(coils.map(|c| c.resistance)).unwrap_or(0.0),
                    current_bandwidth: gap(coils.map(|c| c.bandwidth)),
                    sensor_failure: gap(faults.sensor),
                },
                hold: b.faults.hold().then_some(control + 1),
                coils: {
                    let first = control + 1 + usize::from(b.faults.hold());
                    first..first + b.faults.coils(b.law)
                },
                roots: notes.roots.clone(),
            })
        });
        let bearings: Result<Vec<d::Bearing>, LowerError> = bearings.collect();
        let constraints: Vec<d::Constraint> = self
            .notes
            .constraints
            .iter()
            .map(|&(i, kind)| {
                let inst = &self.instances[i];
                let m = self.kernels[inst.kernel.index()].constraints();
                let (c, eta) = (
                    mu + inst.constraint,
                    mu + self.constraints + inst.constraint,
                );
                d::Constraint {
                    name: inst.name.clone().into(),
                    kind,
                    mu: c..c + m,
                    eta: eta..eta + m,
                }
            })
            .collect();
        let touchdowns = self.notes.touchdowns.iter().map(|t| {
            let inst = &self.instances[t.instance];
            let kernel = &self.kernels[inst.kernel.index()];
            Ok(d::Touchdown {
                name: t.name.clone().into(),
                kind: t.kind,
                rotor: self.attachment(&t.rotor)?,
                stator: self.attachment(&t.stator)?,
                axis: self.vector(t.axis),
                clearance: self.value_at_defaults(t.clearance),
                radius: self.value_at_defaults(t.radius),
                roots: t.roots.clone(),
                outputs: t.outputs.clone(),
                race: (kernel.states > 0).then_some(states + inst.state),
            })
        });
        let touchdowns: Result<Vec<d::Touchdown>, LowerError> = touchdowns.collect();
        let description = Description {
            model: model.name.clone().into(),
            params: params.collect(),
            frames: frames.collect(),
            bodies: bodies.collect(),
            shafts: shafts?.into(),
            bearings: bearings?.into(),
            unbalances: self.notes.unbalances.clone().into(),
            constraints: constraints.into(),
            touchdowns: touchdowns?.into(),
            signals: self.notes.signals.clone().into(),
            outputs: self.notes.outputs.clone().into(),
            roots: self.notes.roots.clone().into(),
            unknowns: Vec::new().into(),
        };
        let unknowns = unknowns(&description);
        Ok(Description {
            unknowns: unknowns.into(),
            ..description
        })
    }
}

/// Every unknown in order, named as tables and messages show them: the bodies'
/// (`casing.x`, `rotor[3].dl2`), the bearings' states and control signals
/// (`amb.controller.x0`, `amb.control`, `amb.hold`, `amb.coil+`), then μ and η of every constraint (`mu.pivot[2]`,
/// `eta.pivot[2]`).
fn unknowns(description: &Description) -> Vec<Unknown> {
    let bodies = description.bodies.iter().enumerate();
    let bodies = bodies.flat_map(|(b, body)| {
        BODY_UNKNOWNS.iter().map(move |&(suffix, part, k)| Unknown {
            name: format!("{}.{suffix}", body.name).into(),
            of: UnknownOf::Body {
                body: BodyId(id(b)),
                part,
                k,
            },
        })
    });
    let bearings = description.bearings.iter().enumerate();
    let mut states: Vec<(usize, Unknown)> = bearings
        .flat_map(|(b, bearing)| {
            let control = Unknown {
                name: format!("{}.control", bearing.name).into(),
                of: UnknownOf::BearingControl {
                    bearing: BearingId(id(b)),
                },
            };
            let stages = bearing.states.iter().enumerate();
            let states = stages.flat_map(move |(stage, range)| {
                range.clone().enumerate().map(move |(k, at)| {
                    let name = format!("{}.{}.x{k}", bearing.name, d::STAGES[stage]);
                    let of = UnknownOf::BearingState {
                        bearing: BearingId(id(b)),
                        stage: stage as u8,
                        k: id(k),
                    };
                    (
                        at,
                        Unknown {
                            name: name.into(),
                            of,
                        },
                    )
                })
            });
            let hold = bearing.hold.map(|at| {
                let name = format!("{}.hold", bearing.name).into();
                let of = UnknownOf::BearingHold {
                    bearing: BearingId(id(b)),
                };
                (at, Unknown { name, of })
            });
            let n_coils = bearing.coils.len();
            let coils = bearing.coils.clone().enumerate().map(move |(k, at)| {
                let name = match (n_coils, k) {
                    (1, _) => format!("{}.coil", bearing.name),
                    (_, 0) => format!("{}.coil+", bearing.name),
                    _ => format!("{}.coil-", bearing.name),
                };
                let of = UnknownOf::BearingCoil {
                    bearing: BearingId(id(b)),
                    k: k as u8,
                };
                (
                    at,
                    Unknown {
                        name: name.into(),
                        of,
                    },
                )
            });
            states
                .chain([(bearing.control, control)])
                .chain(hold)
                .chain(coils)
        })
        .collect();
    let races = description.touchdowns.iter().enumerate();
    states.extend(races.filter_map(|(t, td)| {
        let at = td.race?;
        let of = UnknownOf::RaceSpeed {
            touchdown: d::TouchdownId(id(t)),
        };
        let name = format!("{}.race_speed", td.name).into();
        Some((at, Unknown { name, of }))
    }));
    states.sort_by_key(|(at, _)| *at);
    let multipliers = |level: Level, prefix: &'static str| {
        let mut all: Vec<(usize, Unknown)> = description
            .constraints
            .iter()
            .enumerate()
            .flat_map(|(c, constraint)| {
                let range = match level {
                    Level::Position => constraint.mu.clone(),
                    Level::Velocity => constraint.eta.clone(),
                };
                range.enumerate().map(move |(k, at)| {
                    let name = format!("{prefix}.{}[{k}]", constraint.name);
                    let of = UnknownOf::Multiplier {
                        constraint: ConstraintId(id(c)),
                        level,
                        k: id(k),
                    };
                    (
                        at,
                        Unknown {
                            name: name.into(),
                            of,
                        },
                    )
                })
            })
            .collect();
        all.sort_by_key(|(at, _)| *at);
        all.into_iter().map(|(_, u)| u)
    };
    bodies
        .chain(states.into_iter().map(|(_, u)| u))
        .chain(multipliers(Level::Position, "mu"))
        .chain(multipliers(Level::Velocity, "eta"))
        .collect()
}
