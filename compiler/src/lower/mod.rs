//! The `lower` stage: a checked model becomes a [`Dae`] of element kernels (DESIGN §3, the IR
//! in [`crate::dae`]).
//!
//! Lowering first *elaborates* the checked items (`Builder::elaborate`): frames, bodies and
//! shafts into the free bodies of the model (a shaft into its lumped nodes), and every element
//! (joints, beams and shaft elements, mounts, bearings with their control loops, loads,
//! outputs) into an [`Instance`] of the kernel of its kind, which is built the first time its
//! kind occurs, and its per-instance data into the data program. It then places each
//! instance's own unknowns (multipliers and states) and describes the model
//! (`lower::describe`). The kernels' Jacobians are the next stage's work
//! ([`crate::differentiate`]).

mod contact;
mod describe;
pub mod expr;
mod layout;
pub(crate) mod rotor;
mod signal;
pub mod sym;
pub mod transfer;

pub use layout::layout;

use std::collections::HashMap;

use mbd_dsl::ast::{Expr, Item, ItemKind};

pub use crate::dae::{
    BodyLayout, Dae, FrameLayout, Input, Instance, Kernel, LowerError, Lowered, Part, Program, Row,
    Side, SideRef,
};
use crate::dae::{FrameId, InstanceId, KernelId};
use crate::dag::{Dag, ExprId, VarId};
use crate::model::{BodyRef, CheckedModel, JointKind, Marker, Owner, RuledValue};
use crate::resolve::Symbol;
use expr::{Env, Kinematics, Lowerer, SymVal};
use mbd_contract::description::{BodyId, ConstraintKind};
use mbd_contract::{Check, Rule, Text};
use sym::{M3, Quat, Sym, V3};

/// Lowers a checked model.
pub fn lower(model: &CheckedModel) -> Result<Lowered, LowerError> {
    let mut builder = Builder::new(model)?;
    builder.elaborate()?;
    builder.finish().map(Lowered)
}

struct Builder<'m> {
    model: &'m CheckedModel,
    lower: Lowerer<'m>,
    data: Program,
    params: Vec<(String, f64)>,
    frames: Vec<FrameLayout>,
    bodies: Vec<BodyLayout>,
    body_index: HashMap<BodyRef, usize>,
    kernels: Vec<Kernel>,
    kernel_index: HashMap<String, KernelId>,
    instances: Vec<Instance>,
    constraints: usize,
    /// Loop unknowns so far (the bearings' transfer-function states and control signals).
    states: usize,
    /// The ruled data values the runtime checks whenever a param is set.
    checks: Vec<Check>,
    /// The item being lowered, as messages name it (owner of the data slots it adds).
    owner: Text,
    /// The first data slot of each item's data, and the item.
    data_owners: Vec<(usize, Text)>,
    /// The first instance of each item's instances, and the item.
    instance_owners: Vec<(usize, Text)>,
    /// The instance of each bearing, by bearing index.
    bearing_instances: Vec<InstanceId>,
    /// The instance of each unbalance, in source order.
    unbalance_instances: Vec<usize>,
    /// What the description needs beyond the bodies, frames and instances.
    notes: describe::Notes,
    /// Initial orientation (data slots of λ) of each body, and of each frame at t = 0.
    initial_rotation: HashMap<Owner, Quat>,
    /// Initial position of each body's origin, and of each frame's at t = 0.
    initial_position: HashMap<Owner, V3>,
}

/// A body's mass, inertia (body frame, about the centre of mass) and initial motion (global).
struct BodyInit {
    mass: ExprId,
    inertia: M3,
    position: V3,
    orientation: Quat,
    velocity: V3,
    omega: V3,
}

/// The data program's environment: params are its inputs, time is 0 (initial values).
struct DataEnv<'p> {
    inputs: &'p mut Vec<Input>,
    params: HashMap<usize, ExprId>,
}

impl<'p> DataEnv<'p> {
    /// The environment of the data program, reusing the param inputs it already has.
    fn new(inputs: &'p mut Vec<Input>, dag: &Dag) -> Self {
        let params = inputs
            .iter()
            .enumerate()
            .filter_map(|(k, input)| match input {
                Input::Param(p) => Some((*p, dag.var_expr(VarId::from_index(k)))),
                _ => None,
            })
            .collect();
        DataEnv { inputs, params }
    }
}

impl Env for DataEnv<'_> {
    fn param(&mut self, dag: &mut Dag, index: usize) -> ExprId {
        if let Some(&e) = self.params.get(&index) {
            return e;
        }
        let (_, e) = dag.var(format!("param{index}"));
        self.inputs.push(Input::Param(index));
        self.params.insert(index, e);
        e
    }
    fn time(&mut self, dag: &mut Dag) -> Result<ExprId, LowerError> {
        Ok(dag.constant(0.0))
    }
    /// The model's rest state (a frame's pose for the joints that lock it and the mounts'
    /// unstressed lengths) is its pose with every signal at zero: the runtime realises the
    /// signals, so their values are not data.
    fn signal(&mut self, dag: &mut Dag, _index: usize) -> Result<ExprId, LowerError> {
        Ok(dag.constant(0.0))
    }
    fn kinematics(
        &mut self,
        _: &mut Dag,
        _: &Lowerer<'_>,
        _: &Marker,
    ) -> Result<Kinematics, LowerError> {
        Err(LowerError::Internal(
            "a kinematic function in a constant".into(),
        ))
    }
}

impl<'m> Builder<'m> {
    fn new(model: &'m CheckedModel) -> Result<Self, LowerError> {
        let mut b = Builder {
            model,
            lower: Lowerer { model },
            data: Program::default(),
            params: model
                .params
                .iter()
                .map(|p| (p.name.clone(), p.default))
                .collect(),
            frames: Vec::new(),
            bodies: Vec::new(),
            body_index: HashMap::new(),
            kernels: Vec::new(),
            kernel_index: HashMap::new(),
            instances: Vec::new(),
            constraints: 0,
            states: 0,
            checks: Vec::new(),
            owner: "the model".into(),
            data_owners: Vec::new(),
            instance_owners: Vec::new(),
            bearing_instances: Vec::new(),
            unbalance_instances: Vec::new(),
            notes: describe::Notes::default(),
            initial_rotation: HashMap::new(),
            initial_position: HashMap::new(),
        };
        // Ground: at rest at the origin.
        let mut ground = Program::default();
        let zero = ground.dag.constant(0.0);
        let one = ground.dag.constant(1.0);
        ground.outputs = (0..21).map(|k| if k == 3 { one } else { zero }).collect();
        b.frames.push(FrameLayout {
            name: "ground".into(),
            motion: ground,
        });
        Ok(b)
    }

    /// Lowers `e` into the data program and returns its output slots.
    fn data_value(&mut self, e: &Expr) -> Result<SymVal, LowerError> {
        let mut env = DataEnv::new(&mut self.data.inputs, &self.data.dag);
        self.lower.value(&mut self.data.dag, &mut env, e)
    }

    fn data_slots(&mut self, values: &[ExprId]) -> usize {
        let first = self.data.outputs.len();
        if self.data_owners.last().map(|(_, owner)| owner) != Some(&self.owner) {
            self.data_owners.push((first, self.owner.clone()));
        }
        self.data.outputs.extend_from_slice(values);
        first
    }

    /// Starts lowering the item `owner` (as messages name it): the data slots and instances
    /// added from here on are its.
    fn begin(&mut self, owner: Text) {
        let first = self.instances.len();
        if self
            .instance_owners
            .last()
            .is_some_and(|(k, _)| *k == first)
        {
            self.instance_owners.pop();
        }
        self.instance_owners.push((first, owner.clone()));
        self.owner = owner;
    }

    /// An item as messages name it: "mount `base` (line 30)".
    fn label(&self, item: &Item) -> Text {
        let name = item.name.as_ref().map_or("", |n| n.text.as_str());
        let line = self.model.line(item.span);
        format!("{} `{name}` (line {line})", item.kind.keyword()).into()
    }

    /// The item named `name`, as messages name it.
    fn label_of(&self, name: &str) -> Text {
        match self.model.symbols.get(name) {
            Some(Symbol::Item { item, .. }) => match self.model.file.items.get(item) {
                Some(item) => self.label(item),
                None => format!("`{name}`").into(),
            },
            _ => format!("`{name}`").into(),
        }
    }

    fn field<'i>(item: &'i Item, name: &str) -> Option<&'i Expr> {
        item.fields()
            .find(|f| f.name.text == name)
            .map(|f| &f.value)
    }

    fn data_field(&mut self, item: &Item, name: &str) -> Result<Option<SymVal>, LowerError> {
        match Self::field(item, name) {
            Some(e) => self.data_value(e).map(Some),
            None => Ok(None),
        }
    }

    /// Walks the checked items into the model's frames, bodies (a shaft's nodes among them) and
    /// element instances, each kind's kernel built when it first occurs, and their data into
    /// the data program.
    fn elaborate(&mut self) -> Result<(), LowerError> {
        let gravity = match items(self.model, ItemKind::Gravity)
            .next()
            .and_then(|g| g.value.as_ref())
        {
            Some(e) => match self.data_value(e)? {
                SymVal::Vec3(v) => v,
                _ => return Err(LowerError::Internal("gravity is no vector".into())),
            },
            None => Sym {
                dag: &mut self.data.dag,
            }
            .cv([0.0, 0.0, -9.81]),
        };
        for (i, item) in items(self.model, ItemKind::Signal).enumerate() {
            self.begin(self.label(item));
            self.signal(i, item)?;
        }
        for (i, item) in items(self.model, ItemKind::Frame).enumerate() {
            self.begin(self.label(item));
            self.frame(i, item)?;
        }
        for (i, item) in items(self.model, ItemKind::Body).enumerate() {
            self.begin(self.label(item));
            self.body(i, item, gravity)?;
        }
        for (i, item) in items(self.model, ItemKind::Shaft).enumerate() {
            self.begin(self.label(item));
            self.shaft(i, item, gravity)?;
        }
        for joint in &self.model.joints {
            self.begin(self.label_of(&joint.name));
            self.joint(joint.kind, &joint.name, &joint.a, &joint.b)?;
        }
        for link in &self.model.links {
            self.begin(self.label_of(&link.name));
            self.link(link)?;
        }
        for (i, item) in items(self.model, ItemKind::Bearing).enumerate() {
            self.begin(self.label(item));
            self.bearing(i, item)?;
        }
        for (i, item) in items(self.model, ItemKind::Touchdown).enumerate() {
            self.begin(self.label(item));
            self.touchdown(i, item)?;
        }
        for load in &self.model.loads {
            if load.kind == ItemKind::Unbalance {
                self.begin(self.label_of(&load.name));
                self.unbalance(load)?;
            }
        }
        for item in items(self.model, ItemKind::Force).chain(items(self.model, ItemKind::Torque)) {
            self.begin(self.label(item));
            self.load(item)?;
        }
        for item in items(self.model, ItemKind::Output) {
            self.begin(self.label(item));
            self.output(item)?;
        }
        for ruled in &self.model.ruled {
            self.begin(format!("{} (line {})", ruled.item, self.model.line(ruled.span)).into());
            self.ruled_value(ruled)?;
        }
        Ok(())
    }

    /// A ruled value that depends on params: its fields' values into the data program, and a
    /// check of them into the layout.
    fn ruled_value(&mut self, ruled: &RuledValue) -> Result<(), LowerError> {
        let mut values = Vec::with_capacity(ruled.rule.arity());
        for e in &ruled.exprs {
            match self.data_value(e)? {
                SymVal::Scalar(x) => values.push(x),
                SymVal::Vec3(v) => values.extend(v),
                SymVal::Mat3(m) => values.extend(m.iter().flatten()),
                _ => return Err(LowerError::Internal("a ruled value of no number".into())),
            }
        }
        if values.len() != ruled.rule.arity() {
            return Err(LowerError::Internal(format!(
                "{} values for a rule over {}",
                values.len(),
                ruled.rule.arity()
            )));
        }
        let line = self.model.line(ruled.span);
        let fields = ruled.fields.iter().map(|f| f.clone().into()).collect();
        self.check(ruled.rule, ruled.item.clone(), line, fields, &values);
        Ok(())
    }

    /// Adds a check of `values` (data-program expressions) by `rule`, unless they are constants
    /// (the checker has applied the rule to those).
    fn check(
        &mut self,
        rule: Rule,
        item: String,
        line: usize,
        fields: Vec<Text>,
        values: &[ExprId],
    ) {
        if values.iter().all(|&v| self.data.dag.as_const(v).is_some()) {
            return;
        }
        self.check_derived(rule, item, line, fields, values);
    }

    /// Adds a check of `values`, constants too: values the lowering derives, which the checker
    /// has not seen (a section's area).
    fn check_derived(
        &mut self,
        rule: Rule,
        item: String,
        line: usize,
        fields: Vec<Text>,
        values: &[ExprId],
    ) {
        let params = self
            .data
            .dag
            .vars_reached(values)
            .into_iter()
            .filter_map(|v| match self.data.inputs.get(v.index()) {
                Some(Input::Param(p)) => Some(*p),
                _ => None,
            })
            .collect();
        let slot = self.data_slots(values);
        self.checks.push(Check {
            rule,
            item: item.into(),
            line,
            fields: fields.into(),
            slot,
            params,
        });
    }

    /// Places every instance's own unknowns (multipliers, then the loop unknowns) after the
    /// bodies', and describes the model.
    fn finish(mut self) -> Result<Dae, LowerError> {
        let n_bodies = self.bodies.len();
        let states = 14 * n_bodies..14 * n_bodies + self.states;
        let mu = states.end;
        let n = mu + 2 * self.constraints;
        for inst in &mut self.instances {
            let kernel = &self.kernels[inst.kernel.index()];
            let m = kernel.constraints();
            let (c, eta) = (
                mu + inst.constraint,
                mu + self.constraints + inst.constraint,
            );
            let x = states.start + inst.state;
            inst.own = (c..c + m)
                .chain(eta..eta + m)
                .chain(x..x + kernel.states)
                .collect();
        }
        let described: usize = self
            .notes
            .constraints
            .iter()
            .map(|&(i, _)| self.kernels[self.instances[i].kernel.index()].constraints())
            .sum();
        if described != self.constraints {
            return Err(LowerError::Internal(format!(
                "{described} of {} constraint equations described",
                self.constraints
            )));
        }
        let defaults: Vec<f64> = self.params.iter().map(|p| p.1).collect();
        let data = self.data.eval(&defaults, 0.0);
        let description = self.describe(&data, mu, states.start)?;
        let mut differential = vec![true; mu];
        differential.resize(n, false);
        for bearing in description.bearings.iter() {
            differential[bearing.control] = false;
            // The hold equals the command until the power loss (an algebraic row), and is
            // constant after it: no error test of its own, like the control signal it follows.
            if let Some(hold) = bearing.hold {
                differential[hold] = false;
            }
        }
        Ok(Dae {
            description,
            differential,
            data: self.data,
            frames: self.frames,
            bodies: self.bodies,
            kernels: self.kernels,
            instances: self.instances,
            constraints: self.constraints,
            mu,
            states,
            unbalances: self.unbalance_instances,
            checks: self.checks,
            data_owners: self.data_owners,
            instance_owners: self.instance_owners,
        })
    }

    fn frame(&mut self, index: usize, item: &Item) -> Result<(), LowerError> {
        let name = item.name.as_ref().map_or(String::new(), |n| n.text.clone());
        let mut motion = Program::default();
        let mut env = KernelEnv::new();
        let (origin, rotation) = {
            let dag = &mut motion.dag;
            let origin = match Self::field(item, "origin") {
                Some(e) => match self.lower.value(dag, &mut env, e)? {
                    SymVal::Vec3(v) => v,
                    _ => return Err(LowerError::Internal("frame origin".into())),
                },
                None => Sym { dag: &mut *dag }.cv([0.0; 3]),
            };
            let rotation = match Self::field(item, "orientation") {
                Some(e) => match self.lower.value(dag, &mut env, e)? {
                    SymVal::Rot(q) => q,
                    _ => return Err(LowerError::Internal("frame orientation".into())),
                },
                None => identity(dag),
            };
            (origin, rotation)
        };
        let q: Vec<ExprId> = origin.iter().chain(rotation.iter()).copied().collect();
        let t = env.time_var(&mut motion.dag);
        let one = motion.dag.constant(1.0);
        // d/dt of a signal's value is its rate, of its rate its second rate (q̈ reads no
        // third).
        let mut seeds = HashMap::from([(t, one)]);
        for [s, ds, dds] in env.signals.values().copied() {
            seeds.insert(s, motion.dag.var_expr(ds));
            seeds.insert(ds, motion.dag.var_expr(dds));
        }
        let v = motion.dag.tangent(&q, &seeds);
        let a = motion.dag.tangent(&v, &seeds);
        motion.outputs = q.iter().chain(&v).chain(&a).copied().collect();
        motion.inputs = env.inputs;
        self.frames.push(FrameLayout { name, motion });
        // Its pose at t = 0, for joints that lock relative orientations and for the rest
        // state of force elements.
        if let Some(e) = Self::field(item, "orientation")
            && let SymVal::Rot(q) = self.data_value(e)?
        {
            self.initial_rotation.insert(Owner::Frame(Some(index)), q);
        }
        if let Some(e) = Self::field(item, "origin")
            && let SymVal::Vec3(v) = self.data_value(e)?
        {
            self.initial_position.insert(Owner::Frame(Some(index)), v);
        }
        Ok(())
    }

    fn body(&mut self, index: usize, item: &Item, gravity: V3) -> Result<(), LowerError> {
        let name = item.name.as_ref().map_or(String::new(), |n| n.text.clone());
        let scalar = |v: Option<SymVal>| match v {
            Some(SymVal::Scalar(x)) => Ok(x),
            _ => Err(LowerError::Internal("a body's mass".into())),
        };
        let mass = scalar(self.data_field(item, "mass")?)?;
        let inertia = match self.data_field(item, "inertia")? {
            Some(SymVal::Mat3(m)) => m,
            _ => return Err(LowerError::Internal("a body's inertia".into())),
        };
        let dag = &mut self.data.dag;
        let position = match Self::field(item, "position") {
            Some(_) => None,
            None => Some(Sym { dag: &mut *dag }.cv([0.0; 3])),
        };
        let position = match position {
            Some(p) => p,
            None => match self.data_field(item, "position")? {
                Some(SymVal::Vec3(v)) => v,
                _ => return Err(LowerError::Internal("a body's position".into())),
            },
        };
        let orientation = match self.data_field(item, "orientation")? {
            Some(SymVal::Rot(q)) => q,
            None => identity(&mut self.data.dag),
            _ => return Err(LowerError::Internal("a body's orientation".into())),
        };
        let zero3 = Sym {
            dag: &mut self.data.dag,
        }
        .cv([0.0; 3]);
        let velocity = match self.data_field(item, "velocity")? {
            Some(SymVal::Vec3(v)) => v,
            _ => zero3,
        };
        let omega = match self.data_field(item, "angular_velocity")? {
            Some(SymVal::Vec3(v)) => v,
            _ => zero3,
        };
        let init = BodyInit {
            mass,
            inertia,
            position,
            orientation,
            velocity,
            omega,
        };
        self.add_body(BodyRef::Declared(index), name, init, gravity, item.span);
        Ok(())
    }

    /// A free body (a declared one or a shaft node) with its initial values and its kernel.
    fn add_body(
        &mut self,
        owner: BodyRef,
        name: String,
        init: BodyInit,
        gravity: V3,
        span: mbd_dsl::Span,
    ) {
        // λ̇ = ½ Gᵀ ω' with ω' = Aᵀ ω (body frame).
        let mut s = Sym {
            dag: &mut self.data.dag,
        };
        let a = s.rotation(init.orientation);
        let omega_body = s.mat_t_vec(&a, init.omega);
        let g = s.g_matrix(init.orientation);
        let ld = s.g_t_times(&g, omega_body);
        let half = s.c(0.5);
        let ldot = ld.map(|x| s.dag.mul(half, x));
        let initial: Vec<ExprId> = init
            .position
            .iter()
            .chain(&init.orientation)
            .chain(&init.velocity)
            .chain(&ldot)
            .copied()
            .collect();
        let initial = self.data_slots(&initial);
        let body = self.bodies.len();
        self.body_index.insert(owner, body);
        self.initial_rotation
            .insert(Owner::Body(owner), init.orientation);
        self.initial_position
            .insert(Owner::Body(owner), init.position);
        self.bodies.push(BodyLayout {
            name: name.clone(),
            q: 14 * body,
            initial,
        });
        // Per-instance data: m, J (xx, yy, zz, xy, xz, yz), g.
        let j = init.inertia;
        let j = [j[0][0], j[1][1], j[2][2], j[0][1], j[0][2], j[1][2]];
        let data: Vec<ExprId> = std::iter::once(init.mass).chain(j).chain(gravity).collect();
        let first = self.data_slots(&data);
        let kernel = self.kernel("body", body_kernel);
        let constraint = self.constraints;
        self.constraints += 1;
        let quaternion = ConstraintKind::UnitQuaternion(BodyId(body as u32));
        self.notes
            .constraints
            .push((self.instances.len(), quaternion));
        self.instances.push(Instance {
            kernel,
            name,
            sides: vec![SideRef::Body(BodyId(body as u32))],
            own: Vec::new(),
            data: (first..first + data.len()).collect(),
            constraint,
            state: 0,
            output: 0,
            root: 0,
            span,
        });
    }

    /// The kernel called `name`, built on first use.
    fn kernel(&mut self, name: &str, build: impl FnOnce() -> Kernel) -> KernelId {
        if let Some(&k) = self.kernel_index.get(name) {
            return k;
        }
        let k = KernelId(self.kernels.len() as u32);
        self.kernels.push(build());
        self.kernel_index.insert(name.to_string(), k);
        k
    }

    /// [`Builder::kernel`] for a kernel whose building may fail.
    fn try_kernel(
        &mut self,
        name: &str,
        build: impl FnOnce() -> Result<Kernel, LowerError>,
    ) -> Result<KernelId, LowerError> {
        if let Some(&k) = self.kernel_index.get(name) {
            return Ok(k);
        }
        let kernel = build()?;
        Ok(self.kernel(name, || kernel))
    }

    fn side_of(&self, owner: Owner) -> Result<SideRef, LowerError> {
        match owner {
            Owner::Frame(None) => Ok(SideRef::Frame(FrameId(0))),
            Owner::Frame(Some(i)) => Ok(SideRef::Frame(FrameId(i as u32 + 1))),
            Owner::Body(b) => self
                .body_index
                .get(&b)
                .map(|&i| SideRef::Body(BodyId(i as u32)))
                .ok_or_else(|| LowerError::Unsupported("shaft nodes".into())),
        }
    }

    fn joint(
        &mut self,
        kind: JointKind,
        name: &str,
        a: &Marker,
        b: &Marker,
    ) -> Result<(), LowerError> {
        let item =
            self.model.file.items.iter().find(|i| {
                i.kind == ItemKind::Joint && i.name.as_ref().is_some_and(|n| n.text == name)
            });
        let axis_expr = item.and_then(|i| match &i.value.as_ref()?.kind {
            mbd_dsl::ast::ExprKind::Call { args, .. } => args
                .iter()
                .find(|a| a.name.as_ref().is_some_and(|n| n.text == "axis"))
                .map(|a| a.value.clone()),
            _ => None,
        });
        let mut env = DataEnv::new(&mut self.data.inputs, &self.data.dag);
        let dag = &mut self.data.dag;
        let sa = self.lower.offset(dag, &mut env, a)?;
        let sb = self.lower.offset(dag, &mut env, b)?;
        let axis = match &axis_expr {
            Some(e) => match self.lower.value(dag, &mut env, e)? {
                SymVal::Vec3(v) => Some(v),
                _ => return Err(LowerError::Internal("a joint axis".into())),
            },
            None => None,
        };
        let qa = self
            .initial_rotation
            .get(&a.owner)
            .copied()
            .unwrap_or_else(|| identity(dag));
        let qb = self
            .initial_rotation
            .get(&b.owner)
            .copied()
            .unwrap_or_else(|| identity(dag));
        let mut s = Sym { dag };
        // A triad in A's frame with h along the axis (e3 without one), and the same global
        // directions at t = 0 expressed in B's frame.
        let (f, g, h) = match axis {
            None => (
                s.cv([1.0, 0.0, 0.0]),
                s.cv([0.0, 1.0, 0.0]),
                s.cv([0.0, 0.0, 1.0]),
            ),
            Some(v) => {
                let n = s.norm(v);
                let h = v.map(|c| s.dag.div(c, n));
                // The global unit vector least aligned with the axis at the defaults.
                let defaults: Vec<f64> = self.params.iter().map(|p| p.1).collect();
                let values: Vec<f64> =
                    Program::input_values(env.inputs, &defaults, &[], 0.0).collect();
                let hv = h.map(|c| s.dag.eval(c, &values).abs());
                let least = (0..3).min_by(|&i, &j| hv[i].total_cmp(&hv[j])).unwrap_or(0);
                let mut e = [0.0; 3];
                e[least] = 1.0;
                let e = s.cv(e);
                let fu = s.cross(h, e);
                let fnorm = s.norm(fu);
                let f = fu.map(|c| s.dag.div(c, fnorm));
                let g = s.cross(h, f);
                (f, g, h)
            }
        };
        let aa = s.rotation(qa);
        let ab = s.rotation(qb);
        let to_b = |s: &mut Sym<'_>, v: V3| {
            let global = s.mat_vec(&aa, v);
            s.mat_t_vec(&ab, global)
        };
        let (fb, gb, hb) = (to_b(&mut s, f), to_b(&mut s, g), to_b(&mut s, h));
        let data: Vec<ExprId> = [sa, sb, f, g, h, fb, gb, hb].concat();
        let first = self.data_slots(&data);
        let (kernel_name, builder): (&str, fn() -> Kernel) = match kind {
            JointKind::Fixed => ("joint_fixed", || joint_kernel(JointKind::Fixed)),
            JointKind::Revolute => ("joint_revolute", || joint_kernel(JointKind::Revolute)),
            JointKind::Prismatic => ("joint_prismatic", || joint_kernel(JointKind::Prismatic)),
            JointKind::Spherical => ("joint_spherical", || joint_kernel(JointKind::Spherical)),
        };
        let kernel = self.kernel(kernel_name, builder);
        let sides = vec![self.side_of(a.owner)?, self.side_of(b.owner)?];
        let constraint = self.constraints;
        self.constraints += kind.equations();
        let joint = ConstraintKind::Joint(kind);
        self.notes.constraints.push((self.instances.len(), joint));
        self.instances.push(Instance {
            kernel,
            name: name.to_string(),
            sides,
            own: Vec::new(),
            data: (first..first + data.len()).collect(),
            constraint,
            state: 0,
            output: 0,
            root: 0,
            span: item.map_or_else(mbd_dsl::Span::default, |i| i.span),
        });
        Ok(())
    }

    fn load(&mut self, item: &Item) -> Result<(), LowerError> {
        let name = item.name.as_ref().map_or(String::new(), |n| n.text.clone());
        let mut dag = Dag::new();
        let mut env = KernelEnv::new();
        env.bearings = self.bearing_instances.clone();
        let on = match &item.on {
            Some(e) => self.lower.marker(&mut dag, &mut env, e)?,
            None => return Err(LowerError::Internal("a load without a marker".into())),
        };
        let side = env.side(&mut dag, on.owner);
        let value = match item
            .value
            .as_ref()
            .map(|e| self.lower.value(&mut dag, &mut env, e))
            .transpose()?
        {
            Some(SymVal::Vec3(v)) => v,
            _ => return Err(LowerError::Internal("a load that is no vector".into())),
        };
        let offset = self.lower.offset(&mut dag, &mut env, &on)?;
        let syms = env.sides[side.index()].1;
        let mut s = Sym { dag: &mut dag };
        let lambda = [syms.q[3], syms.q[4], syms.q[5], syms.q[6]];
        let a = s.body_rotation(lambda);
        // P = [F; 2 Gᵀ (s̃' Aᵀ F)] for a force; [0; 2 Gᵀ Aᵀ T] for a torque (Eq. 5, 8).
        let p = if item.kind == ItemKind::Force {
            rotor::generalised_force(&mut s, lambda, &a, offset, value, None)
        } else {
            let zero = s.cv([0.0; 3]);
            rotor::generalised_force(&mut s, lambda, &a, offset, zero, Some(value))
        };
        // The residual holds −P.
        let residual: Vec<(Row, ExprId)> = p
            .into_iter()
            .enumerate()
            .map(|(k, p)| (Row::Dyn { side, k }, s.dag.neg(p)))
            .collect();
        let doc = format!("{} `{name}`", item.kind.keyword());
        self.per_instance_kernel(
            format!("{}_{name}", item.kind.keyword()),
            doc,
            dag,
            env,
            residual,
            item,
            0,
        )
    }

    fn output(&mut self, item: &Item) -> Result<(), LowerError> {
        let name = item.name.as_ref().map_or(String::new(), |n| n.text.clone());
        let mut dag = Dag::new();
        let mut env = KernelEnv::new();
        env.bearings = self.bearing_instances.clone();
        let value = match item
            .value
            .as_ref()
            .map(|e| self.lower.value(&mut dag, &mut env, e))
            .transpose()?
        {
            Some(v) => v,
            None => return Err(LowerError::Internal("an output without a value".into())),
        };
        let first = self.notes.outputs.len();
        let unit = describe::output_unit(item);
        let column = |name: String| mbd_contract::description::Output {
            name: name.into(),
            unit: unit.clone().into(),
        };
        let values: Vec<ExprId> = match value {
            SymVal::Scalar(x) => {
                self.notes.outputs.push(column(name.clone()));
                vec![x]
            }
            SymVal::Vec3(v) => {
                let components = ["x", "y", "z"].map(|c| column(format!("{name}.{c}")));
                self.notes.outputs.extend(components);
                v.to_vec()
            }
            _ => {
                return Err(LowerError::Internal(
                    "an output that is no scalar or vector".into(),
                ));
            }
        };
        let residual = values
            .into_iter()
            .enumerate()
            .map(|(k, e)| (Row::Output(k), e))
            .collect();
        self.per_instance_kernel(
            format!("output_{name}"),
            format!("output `{name}`"),
            dag,
            env,
            residual,
            item,
            first,
        )
    }

    #[allow(
        clippy::too_many_arguments,
        reason = "the parts of one kernel, named at the call"
    )]
    fn per_instance_kernel(
        &mut self,
        name: String,
        doc: String,
        dag: Dag,
        env: KernelEnv,
        residual: Vec<(Row, ExprId)>,
        item: &Item,
        output: usize,
    ) -> Result<(), LowerError> {
        let sides = env
            .sides
            .iter()
            .map(|(o, _)| self.side_of(*o))
            .collect::<Result<Vec<_>, _>>()?;
        let kernel = Kernel {
            name,
            doc,
            dag,
            inputs: env.inputs,
            residual,
            jacobian: Vec::new(),
            accel: Vec::new(),
            sides: sides.len(),
            own: 0,
            states: 0,
            data: 0,
        };
        let k = self.kernels.len();
        self.kernels.push(kernel);
        self.instances.push(Instance {
            kernel: KernelId(k as u32),
            name: item.name.as_ref().map_or(String::new(), |n| n.text.clone()),
            sides,
            own: Vec::new(),
            data: Vec::new(),
            constraint: 0,
            state: 0,
            output,
            root: 0,
            span: item.span,
        });
        Ok(())
    }
}

/// The items of one kind, in source order.
fn items(model: &CheckedModel, kind: ItemKind) -> impl Iterator<Item = &Item> {
    model.file.items.iter().filter(move |i| i.kind == kind)
}

/// The symbols of one side of a kernel.
#[derive(Clone, Copy, Debug)]
pub struct SideSyms {
    /// Pose.
    pub q: [ExprId; 7],
    /// Its rate.
    pub qdot: [ExprId; 7],
    /// Velocity variable.
    pub v: [ExprId; 7],
    /// Its rate.
    pub a: [ExprId; 7],
    /// The input ids of q, v, a (for tangent seeds).
    pub vars: [[VarId; 7]; 4],
}

/// A kernel's environment: it makes inputs for sides, params and time as they are needed.
pub struct KernelEnv {
    inputs: Vec<Input>,
    sides: Vec<(Owner, SideSyms)>,
    params: HashMap<usize, ExprId>,
    time: Option<VarId>,
    /// The instance of each bearing (for `gap(..)`, `current(..)`, `force(..)`).
    bearings: Vec<InstanceId>,
    /// Inputs made for other instances' unknowns: (instance, own unknown) → input.
    others: HashMap<(InstanceId, usize), ExprId>,
    /// The inputs of each signal read: its value, rate and second rate.
    signals: HashMap<usize, [VarId; 3]>,
}

impl KernelEnv {
    fn new() -> Self {
        KernelEnv {
            inputs: Vec::new(),
            sides: Vec::new(),
            params: HashMap::new(),
            time: None,
            bearings: Vec::new(),
            others: HashMap::new(),
            signals: HashMap::new(),
        }
    }

    fn input(&mut self, dag: &mut Dag, name: String, input: Input) -> (VarId, ExprId) {
        let v = dag.var(name);
        self.inputs.push(input);
        v
    }

    fn time_var(&mut self, dag: &mut Dag) -> VarId {
        if let Some(t) = self.time {
            return t;
        }
        let (t, _) = self.input(dag, "t".into(), Input::Time);
        self.time = Some(t);
        t
    }

    /// The side for `owner`, made on first use.
    fn side(&mut self, dag: &mut Dag, owner: Owner) -> Side {
        let slot = |i: usize| Side(i as u32);
        if let Some(i) = self.sides.iter().position(|(o, _)| *o == owner) {
            return slot(i);
        }
        let side = slot(self.sides.len());
        let syms = side_inputs(dag, &mut self.inputs, side);
        self.sides.push((owner, syms));
        side
    }
}

impl Env for KernelEnv {
    fn param(&mut self, dag: &mut Dag, index: usize) -> ExprId {
        if let Some(&e) = self.params.get(&index) {
            return e;
        }
        let (_, e) = self.input(dag, format!("param{index}"), Input::Param(index));
        self.params.insert(index, e);
        e
    }

    fn time(&mut self, dag: &mut Dag) -> Result<ExprId, LowerError> {
        let t = self.time_var(dag);
        Ok(dag.var_expr(t))
    }

    fn signal(&mut self, dag: &mut Dag, index: usize) -> Result<ExprId, LowerError> {
        if let Some([s, ..]) = self.signals.get(&index) {
            return Ok(dag.var_expr(*s));
        }
        let vars = [0, 1, 2].map(|order| {
            let name = format!("signal{index}_{order}");
            self.input(
                dag,
                name,
                Input::Signal {
                    signal: index,
                    order,
                },
            )
            .0
        });
        self.signals.insert(index, vars);
        Ok(dag.var_expr(vars[0]))
    }

    fn kinematics(
        &mut self,
        dag: &mut Dag,
        lower: &Lowerer<'_>,
        marker: &Marker,
    ) -> Result<Kinematics, LowerError> {
        let side = self.side(dag, marker.owner);
        let offset = lower.offset(dag, self, marker)?;
        let syms = self.sides[side.index()].1;
        Ok(side_kinematics(dag, &syms, offset))
    }

    fn bearing(
        &mut self,
        dag: &mut Dag,
        lower: &Lowerer<'_>,
        func: &str,
        index: usize,
    ) -> Result<ExprId, LowerError> {
        self.bearing_signal(dag, lower, func, index)
    }
}

/// New inputs for side `side`: q, q̇, w, ẇ, seven components each.
fn side_inputs(dag: &mut Dag, inputs: &mut Vec<Input>, side: Side) -> SideSyms {
    let mut vars = [[VarId::from_index(0); 7]; 4];
    let mut exprs = [[dag.constant(0.0); 7]; 4];
    for (p, part) in [Part::Q, Part::QDot, Part::V, Part::A]
        .into_iter()
        .enumerate()
    {
        for k in 0..7 {
            let (v, e) = dag.var(format!("s{}{part:?}{k}", side.0));
            inputs.push(Input::Side { side, part, k });
            vars[p][k] = v;
            exprs[p][k] = e;
        }
    }
    SideSyms {
        q: exprs[0],
        qdot: exprs[1],
        v: exprs[2],
        a: exprs[3],
        vars,
    }
}

/// Position, velocity, angular velocity and axes of the point `offset` of a side.
fn side_kinematics(dag: &mut Dag, syms: &SideSyms, offset: V3) -> Kinematics {
    let lambda = [syms.q[3], syms.q[4], syms.q[5], syms.q[6]];
    let mut s = Sym { dag };
    let a = s.body_rotation(lambda);
    let arm = s.mat_vec(&a, offset);
    let position = s.add([syms.q[0], syms.q[1], syms.q[2]], arm);
    // Velocities along the motion: q̇ = v.
    let seeds: HashMap<VarId, ExprId> = (0..7).map(|k| (syms.vars[0][k], syms.v[k])).collect();
    let velocity = s.dag.tangent(&position, &seeds);
    let g = s.g_matrix(lambda);
    let two = s.c(2.0);
    let w_body = s.g_times(&g, [syms.v[3], syms.v[4], syms.v[5], syms.v[6]]);
    let w_body = w_body.map(|x| s.dag.mul(two, x));
    let angular_velocity = s.mat_vec(&a, w_body);
    Kinematics {
        position,
        velocity: [velocity[0], velocity[1], velocity[2]],
        angular_velocity,
        rotation: a,
    }
}

fn identity(dag: &mut Dag) -> Quat {
    let one = dag.constant(1.0);
    let zero = dag.constant(0.0);
    [one, zero, zero, zero]
}

/// Fills a kernel's Jacobian: ∂residual/∂input for every input that is an unknown or a rate.
/// Own-unknown inputs μ_k, η_k (k < m) of a constraint kernel, appended after its sides.
fn multipliers(dag: &mut Dag, inputs: &mut Vec<Input>, m: usize) -> (Vec<ExprId>, Vec<ExprId>) {
    let mut make = |dag: &mut Dag, base: usize, name: &str| -> Vec<ExprId> {
        (0..m)
            .map(|k| {
                let (_, e) = dag.var(format!("{name}{k}"));
                inputs.push(Input::Own {
                    k: base + k,
                    rate: false,
                });
                e
            })
            .collect()
    };
    let mu = make(dag, 0, "mu");
    let eta = make(dag, m, "eta");
    (mu, eta)
}

/// A kernel builder's state: a DAG with side inputs.
struct KernelDraft {
    dag: Dag,
    inputs: Vec<Input>,
    sides: Vec<SideSyms>,
}

impl KernelDraft {
    fn new(sides: usize) -> Self {
        let mut dag = Dag::new();
        let mut inputs = Vec::new();
        let syms = (0..sides as u32)
            .map(|side| side_inputs(&mut dag, &mut inputs, Side(side)))
            .collect();
        KernelDraft {
            dag,
            inputs,
            sides: syms,
        }
    }

    fn data(&mut self, n: usize) -> Vec<ExprId> {
        (0..n)
            .map(|k| {
                let (_, e) = self.dag.var(format!("data{k}"));
                self.inputs.push(Input::Data(k));
                e
            })
            .collect()
    }

    /// Adds the constraint equations `phi` of the sides: Φ, Φ_q w + Φ_t, the multiplier
    /// terms −Φ_qᵀη (kinematic rows) and Φ_qᵀμ (dynamic rows), and the acceleration level.
    fn constraints(
        &mut self,
        phi: &[ExprId],
        residual: &mut Vec<(Row, ExprId)>,
        accel: &mut Vec<(usize, ExprId)>,
    ) {
        let m = phi.len();
        let (mu, eta) = multipliers(&mut self.dag, &mut self.inputs, m);
        let along_v: HashMap<VarId, ExprId> = self
            .sides
            .iter()
            .flat_map(|s| (0..7).map(move |k| (s.vars[0][k], s.v[k])))
            .collect();
        let g = self.dag.tangent(phi, &along_v);
        let mut along_a = along_v.clone();
        along_a.extend(
            self.sides
                .iter()
                .flat_map(|s| (0..7).map(move |k| (s.vars[2][k], s.a[k]))),
        );
        let gdot = self.dag.tangent(&g, &along_a);
        for k in 0..m {
            residual.push((Row::Position(k), phi[k]));
            residual.push((Row::Velocity(k), g[k]));
            accel.push((k, gdot[k]));
        }
        let one = self.dag.constant(1.0);
        for (side, s) in (0..).map(Side).zip(self.sides.clone()) {
            for k in 0..7 {
                let seeds = HashMap::from([(s.vars[0][k], one)]);
                let dphi = self.dag.tangent(phi, &seeds);
                let mu_terms: Vec<ExprId> = dphi
                    .iter()
                    .zip(&mu)
                    .map(|(&d, &l)| self.dag.mul(d, l))
                    .collect();
                let eta_terms: Vec<ExprId> = dphi
                    .iter()
                    .zip(&eta)
                    .map(|(&d, &l)| self.dag.mul(d, l))
                    .collect();
                let dyn_term = self.dag.sum(mu_terms);
                let kin_sum = self.dag.sum(eta_terms);
                let kin_term = self.dag.neg(kin_sum);
                residual.push((Row::Kin { side, k }, kin_term));
                residual.push((Row::Dyn { side, k }, dyn_term));
            }
        }
    }

    fn finish(
        self,
        name: &str,
        doc: &str,
        residual: Vec<(Row, ExprId)>,
        accel: Vec<(usize, ExprId)>,
        own: usize,
        data: usize,
    ) -> Kernel {
        let sides = self.sides.len();
        Kernel {
            name: name.into(),
            doc: doc.into(),
            dag: self.dag,
            inputs: self.inputs,
            residual,
            jacobian: Vec::new(),
            accel,
            sides,
            own,
            states: 0,
            data,
        }
    }
}

/// The free rigid body (Eq. 1-5): kinematic rows q̇ − w, dynamic rows M ẇ + Q − P_gravity, and
/// the quaternion's normalisation constraint (Eq. 2). Data: m, J (xx, yy, zz, xy, xz, yz), g.
fn body_kernel() -> Kernel {
    let mut d = KernelDraft::new(1);
    let data = d.data(10);
    let b = d.sides[0];
    let (m, j, grav) = (data[0], &data[1..7], [data[7], data[8], data[9]]);
    let jm: M3 = [[j[0], j[3], j[4]], [j[3], j[1], j[5]], [j[4], j[5], j[2]]];
    let mut residual = Vec::new();
    for k in 0..7 {
        let r = d.dag.sub(b.qdot[k], b.v[k]);
        residual.push((
            Row::Kin {
                side: Side::FIRST,
                k,
            },
            r,
        ));
    }
    // M(q) ẇ, and M(q) w for V = ∂(M w)/∂q.
    let lambda = [b.q[3], b.q[4], b.q[5], b.q[6]];
    let mass_times = |dag: &mut Dag, x: &[ExprId; 7]| -> [ExprId; 7] {
        let mut s = Sym { dag };
        let g = s.g_matrix(lambda);
        let gx = s.g_times(&g, [x[3], x[4], x[5], x[6]]);
        let jgx = s.mat_vec(&jm, gx);
        let rot = s.g_t_times(&g, jgx);
        let four = s.c(4.0);
        let r = rot.map(|e| s.dag.mul(four, e));
        let t = [x[0], x[1], x[2]].map(|e| s.dag.mul(m, e));
        [t[0], t[1], t[2], r[0], r[1], r[2], r[3]]
    };
    let ma = mass_times(&mut d.dag, &b.a);
    let mw = mass_times(&mut d.dag, &b.v);
    // V[j][k] = ∂(M w)_j / ∂q_k; Q = V w − ½ Vᵀ w.
    let one = d.dag.constant(1.0);
    let mut v = [[d.dag.constant(0.0); 7]; 7];
    for k in 3..7 {
        let seeds = HashMap::from([(b.vars[0][k], one)]);
        let col = d.dag.tangent(&mw, &seeds);
        for (row, entry) in v.iter_mut().zip(col) {
            row[k] = entry;
        }
    }
    let half = d.dag.constant(0.5);
    for jrow in 0..7 {
        let vw: Vec<ExprId> = (0..7).map(|k| d.dag.mul(v[jrow][k], b.v[k])).collect();
        let vtw: Vec<ExprId> = (0..7).map(|k| d.dag.mul(v[k][jrow], b.v[k])).collect();
        let vw = d.dag.sum(vw);
        let vtw = d.dag.sum(vtw);
        let hv = d.dag.mul(half, vtw);
        let q = d.dag.sub(vw, hv);
        let p = if jrow < 3 {
            d.dag.mul(m, grav[jrow])
        } else {
            d.dag.constant(0.0)
        };
        let lhs = d.dag.add(ma[jrow], q);
        let r = d.dag.sub(lhs, p);
        residual.push((
            Row::Dyn {
                side: Side::FIRST,
                k: jrow,
            },
            r,
        ));
    }
    // Φ = λᵀλ − 1.
    let ll: Vec<ExprId> = lambda.iter().map(|&l| d.dag.mul(l, l)).collect();
    let ll = d.dag.sum(ll);
    let phi = d.dag.sub(ll, one);
    let mut accel = Vec::new();
    d.constraints(&[phi], &mut residual, &mut accel);
    d.finish("body", "a free rigid body in position and quaternion coordinates (Eq. 1-5) with its normalisation constraint (Eq. 2)", residual, accel, 2, 10)
}

/// A joint between sides A and B (Eq. 3). Data: s_A, s_B (marker points), a triad f, g, h in
/// A's frame (h along the axis) and the same directions at t = 0 in B's frame.
fn joint_kernel(kind: JointKind) -> Kernel {
    let mut d = KernelDraft::new(2);
    let data = d.data(24);
    let v3 = |i: usize| [data[3 * i], data[3 * i + 1], data[3 * i + 2]];
    let (sa, sb) = (v3(0), v3(1));
    let (fa, ga, ha, fb, gb, hb) = (v3(2), v3(3), v3(4), v3(5), v3(6), v3(7));
    let (a, b) = (d.sides[0], d.sides[1]);
    let mut s = Sym { dag: &mut d.dag };
    let la = [a.q[3], a.q[4], a.q[5], a.q[6]];
    let lb = [b.q[3], b.q[4], b.q[5], b.q[6]];
    let ra = s.body_rotation(la);
    let rb = s.body_rotation(lb);
    let arm_a = s.mat_vec(&ra, sa);
    let arm_b = s.mat_vec(&rb, sb);
    let pa = s.add([a.q[0], a.q[1], a.q[2]], arm_a);
    let pb = s.add([b.q[0], b.q[1], b.q[2]], arm_b);
    let d_ab = s.sub(pb, pa);
    let global = |s: &mut Sym<'_>, r: &M3, v: V3| s.mat_vec(r, v);
    let (fa_g, ga_g, ha_g) = (
        global(&mut s, &ra, fa),
        global(&mut s, &ra, ga),
        global(&mut s, &ra, ha),
    );
    let (fb_g, gb_g, hb_g) = (
        global(&mut s, &rb, fb),
        global(&mut s, &rb, gb),
        global(&mut s, &rb, hb),
    );
    let mut phi = Vec::new();
    if kind != JointKind::Prismatic {
        phi.extend(d_ab);
    }
    match kind {
        JointKind::Revolute => {
            phi.push(s.dot(fa_g, hb_g));
            phi.push(s.dot(ga_g, hb_g));
        }
        JointKind::Prismatic => {
            phi.push(s.dot(fa_g, d_ab));
            phi.push(s.dot(ga_g, d_ab));
        }
        _ => {}
    }
    if matches!(kind, JointKind::Fixed | JointKind::Prismatic) {
        phi.push(s.dot(fa_g, gb_g));
        phi.push(s.dot(ga_g, hb_g));
        phi.push(s.dot(ha_g, fb_g));
    }
    let mut residual = Vec::new();
    let mut accel = Vec::new();
    let m = phi.len();
    d.constraints(&phi, &mut residual, &mut accel);
    let name = format!("joint_{}", format!("{kind:?}").to_lowercase());
    let doc = format!(
        "a {} joint (Eq. 3, GGL index-2 form): {m} constraint equations",
        format!("{kind:?}").to_lowercase()
    );
    d.finish(&name, &doc, residual, accel, 2 * m, 24)
}
