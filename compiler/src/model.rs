//! The checked model: the proof that a file passed `check`, and what later stages need of it.
//!
//! Only [`crate::check()`] makes a [`CheckedModel`]; code generation takes one, never a raw
//! syntax tree. Item fields stay as the syntax tree's expressions (lowering turns them into
//! symbolic expressions); what checking established — which body a marker is on, which law a
//! bearing uses, where a shaft's nodes are — is recorded here so no later stage redoes it.

use std::fmt;

use mbd_contract::Rule;
pub use mbd_contract::description::TouchdownKind;
use mbd_dsl::ast::{self, File};
use mbd_dsl::{Diagnostic, Span};

use crate::resolve::Symbols;

pub use mbd_contract::description::{BearingLaw as Law, JointKind};

/// A body: one declared with `body`, or node `node` of a shaft.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyRef {
    /// The `index`-th `body` item.
    Declared(usize),
    /// A node of the `shaft`-th shaft.
    ShaftNode {
        /// Which shaft.
        shaft: usize,
        /// Which node, from 0 at the shaft's start.
        node: usize,
    },
}

/// What a marker is fixed to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Owner {
    /// A body or shaft node.
    Body(BodyRef),
    /// A frame with prescribed motion (`None` is `ground`).
    Frame(Option<usize>),
}

/// A point fixed to a body or frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// What it is fixed to.
    pub owner: Owner,
    /// The point in the owner's frame (`None`: its origin), as written.
    pub offset: Option<ast::Expr>,
    /// The point at the params' defaults.
    pub offset_value: [f64; 3],
}

/// A param: a value settable at run time.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Its name.
    pub name: String,
    /// Its default value.
    pub default: f64,
    /// Its unit as the model states it, or empty.
    pub unit: String,
    /// Its doc comment, or empty.
    pub doc: String,
}

/// A joint between two markers.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Its name.
    pub name: String,
    /// Its kind.
    pub kind: JointKind,
    /// First marker.
    pub a: Marker,
    /// Second marker.
    pub b: Marker,
}

/// A shaft's geometry as checking laid it out.
#[derive(Clone, Debug, PartialEq)]
pub struct Shaft {
    /// Its name.
    pub name: String,
    /// Axial coordinate of every node from the start, m.
    pub nodes: Vec<f64>,
    /// For each disk: its name and the node it sits on.
    pub disks: Vec<(String, usize)>,
}

/// A magnetic bearing axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Bearing {
    /// Its name.
    pub name: String,
    /// Marker on the rotor.
    pub rotor: Marker,
    /// Marker on the stator.
    pub stator: Marker,
    /// Its force law.
    pub law: Law,
    /// States of the sensor → controller → amplifier realisation.
    pub states: usize,
    /// Which of its faults and limits the model gives.
    pub faults: BearingFaults,
}

/// Which faults and limits of its loop a bearing has (its fields `power_loss`, `max_current`,
/// `max_voltage`, `sensor_failure`): they select its kernel; a voltage limit makes the coil
/// currents unknowns, and a power loss without it adds one, the hold of the amplifier's
/// command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BearingFaults {
    /// `power_loss` is given: the coil currents are held at a time and decay.
    pub power_loss: bool,
    /// `max_current` is given: the amplifier's current is limited.
    pub max_current: bool,
    /// `max_voltage` is given: the amplifier's voltage is limited, the coil currents are
    /// states.
    pub max_voltage: bool,
    /// `sensor_failure` is given: the sensor's signal is lost at a time.
    pub sensor_failure: bool,
}

impl BearingFaults {
    /// Whether any is given (the bearing then has root functions).
    pub fn any(self) -> bool {
        self.power_loss || self.max_current || self.max_voltage || self.sensor_failure
    }

    /// Whether the bearing has the hold of its command: a power loss, and no coil currents
    /// of its own to hold instead.
    pub fn hold(self) -> bool {
        self.power_loss && !self.max_voltage
    }

    /// The number of its coil currents that are unknowns: one per coil of the nonlinear
    /// law's pair, the one current of the linear law, with a voltage limit.
    pub fn coils(self, law: Law) -> usize {
        match (self.max_voltage, law) {
            (false, _) => 0,
            (true, Law::Linear) => 1,
            (true, Law::Nonlinear) => 2,
        }
    }

    /// The unknowns it adds to the loop's states and control signal.
    pub fn unknowns(self, law: Law) -> usize {
        usize::from(self.hold()) + self.coils(law)
    }
}

/// A touchdown (auxiliary) bearing.
#[derive(Clone, Debug, PartialEq)]
pub struct Touchdown {
    /// Its name.
    pub name: String,
    /// Which motion closes its clearance.
    pub kind: TouchdownKind,
    /// Marker on the rotor.
    pub rotor: Marker,
    /// Marker on the stator.
    pub stator: Marker,
    /// Whether its race is a body of its own (`race_inertia` given): one more unknown.
    pub race: bool,
}

/// A signal (`signal NAME = KIND { .. }`): a function of time the runtime realises.
#[derive(Clone, Debug, PartialEq)]
pub struct Signal {
    /// Its name.
    pub name: String,
    /// Its law; a record's samples, read from its file.
    pub kind: SignalKind,
}

/// The law of a [`Signal`].
#[derive(Clone, Debug, PartialEq)]
pub enum SignalKind {
    /// `harmonic`: A sin(2π f t + φ).
    Harmonic,
    /// `jonswap`: an irregular sea state.
    Jonswap,
    /// `record`: a recorded time series.
    Record {
        /// The file it was read from (relative to the working directory, as the model's own
        /// path is).
        path: std::path::PathBuf,
        /// The sample times, increasing.
        times: Vec<f64>,
        /// The samples of the record's column.
        values: Vec<f64>,
    },
}

/// A two-marker element (beam or mount).
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// Its name.
    pub name: String,
    /// The `beam` or `mount` item.
    pub kind: ast::ItemKind,
    /// First marker.
    pub a: Marker,
    /// Second marker.
    pub b: Marker,
}

/// A force, torque or unbalance on a marker.
#[derive(Clone, Debug, PartialEq)]
pub struct Load {
    /// Its name.
    pub name: String,
    /// `force`, `torque` or `unbalance`.
    pub kind: ast::ItemKind,
    /// Where it acts.
    pub on: Marker,
}

/// Counts that `mbd check` reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Rigid bodies, shaft nodes included.
    pub bodies: usize,
    /// Beams, shaft elements included.
    pub beams: usize,
    /// Magnetic bearing axes.
    pub bearings: usize,
    /// States of all transfer-function realisations.
    pub tf_states: usize,
    /// Scalar constraint equations: one per body (its quaternion) plus the joints'.
    pub constraints: usize,
    /// Unknowns of the DAE: 14 per body (q, w), 2 per constraint (μ, η), the states, one
    /// control signal per bearing, one spin per touchdown bearing's race.
    pub unknowns: usize,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} bodies, {} beams, {} bearings, {} transfer-function states, {} constraints, {} unknowns",
            self.bodies, self.beams, self.bearings, self.tf_states, self.constraints, self.unknowns
        )
    }
}

/// A model that passed every check.
#[derive(Clone, Debug)]
pub struct CheckedModel {
    /// The name after `model`.
    pub name: String,
    /// The syntax tree.
    pub file: File,
    /// Every name and what it refers to.
    pub symbols: Symbols,
    /// Params in source order.
    pub params: Vec<Param>,
    /// Shafts, in source order.
    pub shafts: Vec<Shaft>,
    /// Joints, in source order.
    pub joints: Vec<Joint>,
    /// Beams and mounts, in source order.
    pub links: Vec<Link>,
    /// Magnetic bearings, in source order.
    pub bearings: Vec<Bearing>,
    /// Touchdown bearings, in source order.
    pub touchdowns: Vec<Touchdown>,
    /// Signals, in source order.
    pub signals: Vec<Signal>,
    /// Forces, torques and unbalances, in source order.
    pub loads: Vec<Load>,
    /// Counts for the summary line.
    pub summary: Summary,
    /// Warnings (the model is accepted with them).
    pub warnings: Vec<Diagnostic>,
    /// The ruled values that depend on params, in source order: admissible at the params'
    /// defaults, checked again at run time.
    pub ruled: Vec<RuledValue>,
    /// Where each line of the model's text starts, to name lines in later messages.
    pub lines: Lines,
}

impl CheckedModel {
    /// The files read besides the model's own text (signals' records): what a build script
    /// tells cargo to watch.
    pub fn files_read(&self) -> impl Iterator<Item = &std::path::Path> {
        self.signals.iter().filter_map(|s| match &s.kind {
            SignalKind::Record { path, .. } => Some(path.as_path()),
            _ => None,
        })
    }

    /// The line (from 1) of a span's start.
    pub fn line(&self, span: Span) -> usize {
        self.lines.line(span.start)
    }
}

/// A rule over fields of an item whose values depend on params (`check::rules`): lowering
/// computes them in the data program, and the runtime applies the rule whenever a param is set
/// ([`mbd_contract::Check`]).
#[derive(Clone, Debug)]
pub struct RuledValue {
    /// The rule.
    pub rule: Rule,
    /// The item, as messages name it: "body `rotor`", "section 2 of shaft `s`".
    pub item: String,
    /// Where the item is.
    pub span: Span,
    /// The fields' names, in the order the rule reads them.
    pub fields: Vec<String>,
    /// The fields' values.
    pub exprs: Vec<ast::Expr>,
}

/// The byte offsets at which the lines of a text start.
#[derive(Clone, Debug, Default)]
pub struct Lines(Vec<usize>);

impl Lines {
    /// The line starts of `text`.
    pub fn of(text: &str) -> Self {
        let starts = text.match_indices('\n').map(|(i, _)| i + 1);
        Lines(std::iter::once(0).chain(starts).collect())
    }

    /// The line (from 1) of a byte offset.
    pub fn line(&self, offset: usize) -> usize {
        self.0.partition_point(|&start| start <= offset).max(1)
    }
}
