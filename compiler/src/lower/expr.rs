//! Lowering of the language's expressions into DAG expressions.
//!
//! Names resolve through the checked model; consts are folded in; params, time and the motion
//! of bodies come from an [`Env`], which each lowering context (per-instance data, a load's
//! kernel, an output) provides in its own way. The checker has established every type, so a
//! mismatch here is a compiler bug, reported as [`LowerError::Internal`].

use mbd_dsl::ast::{Arg, BinOp, Expr, ExprKind, ItemKind};

use super::LowerError;
use super::sym::{M3, Quat, Sym, V3};
use crate::check::value::Ty;
use crate::dag::{Dag, ExprId, Func, Func2};
use crate::model::{BodyRef, CheckedModel, Marker, Owner};
use crate::resolve::Symbol;

/// A lowered value.
#[derive(Clone, Debug)]
pub enum SymVal {
    /// A scalar.
    Scalar(ExprId),
    /// A vector.
    Vec3(V3),
    /// A matrix.
    Mat3(M3),
    /// A rotation, as a unit quaternion.
    Rot(Quat),
    /// A reference to a body, frame or shaft node.
    Owner(Owner),
    /// A whole shaft (before `@ x` or `[i]` picks a node).
    Shaft(usize),
    /// A marker.
    Marker(Box<Marker>),
    /// A reference to a bearing or another item (as an argument of `gap(..)` and the like).
    Item(ItemKind, usize),
}

/// Where a lowering context gets params, time and the motion of bodies from.
pub trait Env {
    /// The value of param `index` (in source order).
    fn param(&mut self, dag: &mut Dag, index: usize) -> ExprId;
    /// Time, when the context has it.
    fn time(&mut self, dag: &mut Dag) -> Result<ExprId, LowerError>;
    /// Signal `index`'s value at the time, when the context has time.
    fn signal(&mut self, _dag: &mut Dag, index: usize) -> Result<ExprId, LowerError> {
        Err(LowerError::Internal(format!(
            "signal {index} where only params are allowed"
        )))
    }
    /// The global position, velocity and angular velocity of a point of an owner.
    fn kinematics(
        &mut self,
        dag: &mut Dag,
        lower: &Lowerer<'_>,
        marker: &Marker,
    ) -> Result<Kinematics, LowerError>;
    /// A function of a bearing's state (`gap`, `current`, `force`), where the context has the
    /// bearing's unknowns.
    fn bearing(
        &mut self,
        _dag: &mut Dag,
        _lower: &Lowerer<'_>,
        func: &str,
        _index: usize,
    ) -> Result<ExprId, LowerError> {
        Err(LowerError::Internal(format!(
            "`{func}(..)` of a bearing where only constants are allowed"
        )))
    }
}

/// What the kinematic functions need of a marker.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics {
    /// Global position.
    pub position: V3,
    /// Global velocity.
    pub velocity: V3,
    /// Global angular velocity of its owner.
    pub angular_velocity: V3,
    /// Global axes of its owner (A, body to global).
    pub rotation: M3,
}

/// Lowers expressions of one checked model.
pub struct Lowerer<'m> {
    /// The model.
    pub model: &'m CheckedModel,
}

type R<T> = Result<T, LowerError>;

fn internal(what: &str) -> LowerError {
    LowerError::Internal(format!(
        "lowering met {what}, which the checker should have rejected"
    ))
}

impl<'m> Lowerer<'m> {
    /// Lowers `e`.
    pub fn value(&self, dag: &mut Dag, env: &mut dyn Env, e: &Expr) -> R<SymVal> {
        match &e.kind {
            ExprKind::Number(v) => Ok(SymVal::Scalar(dag.constant(*v))),
            ExprKind::Text(_) => Err(LowerError::Internal("a text in an expression".into())),
            ExprKind::Name(id) => self.name(dag, env, &id.text),
            ExprKind::Neg(inner) => Ok(match self.value(dag, env, inner)? {
                SymVal::Scalar(x) => SymVal::Scalar(dag.neg(x)),
                SymVal::Vec3(v) => SymVal::Vec3(Sym { dag }.neg(v)),
                SymVal::Mat3(m) => SymVal::Mat3(m.map(|r| Sym { dag: &mut *dag }.neg(r))),
                _ => return Err(internal("a negated non-number")),
            }),
            ExprKind::Binary {
                op: BinOp::At,
                lhs,
                rhs,
            } => match self.value(dag, env, lhs)? {
                SymVal::Owner(owner) => {
                    let marker = Marker {
                        owner,
                        offset: Some((**rhs).clone()),
                        offset_value: [0.0; 3],
                    };
                    Ok(SymVal::Marker(Box::new(marker)))
                }
                SymVal::Shaft(shaft) => {
                    let x = match self.value(dag, env, rhs)? {
                        SymVal::Scalar(x) => dag.as_const(x),
                        _ => None,
                    };
                    let nodes = self
                        .model
                        .shafts
                        .get(shaft)
                        .map(|s| s.nodes.as_slice())
                        .unwrap_or_default();
                    let length = nodes.last().copied().unwrap_or(0.0);
                    let node = x
                        .and_then(|x| {
                            nodes
                                .iter()
                                .position(|n| (n - x).abs() <= 1e-9 * length.max(1.0))
                        })
                        .ok_or_else(|| internal("a shaft position off its nodes"))?;
                    Ok(SymVal::Owner(Owner::Body(BodyRef::ShaftNode {
                        shaft,
                        node,
                    })))
                }
                _ => Err(internal("`@` on a non-body")),
            },
            ExprKind::Binary { op, lhs, rhs } => {
                let a = self.value(dag, env, lhs)?;
                let b = self.value(dag, env, rhs)?;
                binary(dag, *op, a, b)
            }
            ExprKind::Call { func, args } => self.call(dag, env, &func.text, args),
            ExprKind::Vector(items) => {
                let vals = items
                    .iter()
                    .map(|i| self.value(dag, env, i))
                    .collect::<R<Vec<_>>>()?;
                match vals.as_slice() {
                    [SymVal::Scalar(a), SymVal::Scalar(b), SymVal::Scalar(c)] => {
                        Ok(SymVal::Vec3([*a, *b, *c]))
                    }
                    [SymVal::Vec3(a), SymVal::Vec3(b), SymVal::Vec3(c)] => {
                        Ok(SymVal::Mat3([*a, *b, *c]))
                    }
                    _ => Err(internal("a malformed vector")),
                }
            }
            ExprKind::Member { base, member } => {
                let i = match member.text.as_str() {
                    "x" => 0,
                    "y" => 1,
                    _ => 2,
                };
                component(self.value(dag, env, base)?, i)
            }
            ExprKind::Index { base, index } => {
                let b = self.value(dag, env, base)?;
                let i = match self.value(dag, env, index)? {
                    SymVal::Scalar(x) => dag
                        .as_const(x)
                        .ok_or_else(|| internal("a non-constant index"))?
                        as usize,
                    _ => return Err(internal("a non-scalar index")),
                };
                if let SymVal::Shaft(shaft) = b {
                    return Ok(SymVal::Owner(Owner::Body(BodyRef::ShaftNode {
                        shaft,
                        node: i,
                    })));
                }
                component(b, i)
            }
        }
    }

    fn name(&self, dag: &mut Dag, env: &mut dyn Env, name: &str) -> R<SymVal> {
        match name {
            "t" => return Ok(SymVal::Scalar(env.time(dag)?)),
            "pi" => return Ok(SymVal::Scalar(dag.constant(std::f64::consts::PI))),
            "ground" => return Ok(SymVal::Owner(Owner::Frame(None))),
            "s" => return Err(internal("`s` outside a transfer function")),
            _ => {}
        }
        let symbol = self
            .model
            .symbols
            .get(name)
            .ok_or_else(|| internal(&format!("the unknown name `{name}`")))?;
        match symbol {
            Symbol::Item {
                kind: ItemKind::Param,
                index,
                ..
            } => Ok(SymVal::Scalar(env.param(dag, index))),
            Symbol::Item {
                kind: ItemKind::Const,
                item,
                ..
            } => {
                let e = self.model.file.items[item]
                    .value
                    .as_ref()
                    .ok_or_else(|| internal("a const without a value"))?;
                self.value(dag, env, e)
            }
            Symbol::Item {
                kind: ItemKind::Body,
                index,
                ..
            } => Ok(SymVal::Owner(Owner::Body(BodyRef::Declared(index)))),
            Symbol::Item {
                kind: ItemKind::Frame,
                index,
                ..
            } => Ok(SymVal::Owner(Owner::Frame(Some(index)))),
            Symbol::Item {
                kind: ItemKind::Shaft,
                index,
                ..
            } => Ok(SymVal::Shaft(index)),
            Symbol::Item {
                kind: ItemKind::Signal,
                index,
                ..
            } => Ok(SymVal::Scalar(env.signal(dag, index)?)),
            Symbol::Item { kind, index, .. } => Ok(SymVal::Item(kind, index)),
            Symbol::Disk { shaft, disk } => {
                let node = self
                    .model
                    .shafts
                    .get(shaft)
                    .and_then(|s| s.disks.get(disk))
                    .map(|d| d.1)
                    .ok_or_else(|| internal("a disk"))?;
                Ok(SymVal::Owner(Owner::Body(BodyRef::ShaftNode {
                    shaft,
                    node,
                })))
            }
        }
    }

    /// A marker's point in its owner's frame.
    pub fn offset(&self, dag: &mut Dag, env: &mut dyn Env, marker: &Marker) -> R<V3> {
        match &marker.offset {
            None => Ok([dag.constant(0.0); 3]),
            Some(e) => match self.value(dag, env, e)? {
                SymVal::Vec3(v) => Ok(v),
                _ => Err(internal("a marker point that is no vector")),
            },
        }
    }

    /// A marker from a marker-typed expression.
    pub fn marker(&self, dag: &mut Dag, env: &mut dyn Env, e: &Expr) -> R<Marker> {
        match self.value(dag, env, e)? {
            SymVal::Marker(m) => Ok(*m),
            SymVal::Owner(owner) => Ok(Marker {
                owner,
                offset: None,
                offset_value: [0.0; 3],
            }),
            _ => Err(internal("a marker that is no marker")),
        }
    }

    fn call(&self, dag: &mut Dag, env: &mut dyn Env, name: &str, args: &[Arg]) -> R<SymVal> {
        let positional: Vec<&Expr> = args
            .iter()
            .filter(|a| a.name.is_none())
            .map(|a| &a.value)
            .collect();
        match name {
            "position" | "velocity" | "angular_velocity" => {
                let m = self.marker(dag, env, positional[0])?;
                let k = env.kinematics(dag, self, &m)?;
                return Ok(SymVal::Vec3(match name {
                    "position" => k.position,
                    "velocity" => k.velocity,
                    _ => k.angular_velocity,
                }));
            }
            "rel_position" => {
                let a = self.marker(dag, env, positional[0])?;
                let b = self.marker(dag, env, positional[1])?;
                let ka = env.kinematics(dag, self, &a)?;
                let kb = env.kinematics(dag, self, &b)?;
                let d = Sym { dag: &mut *dag }.sub(ka.position, kb.position);
                let frame = args
                    .iter()
                    .find(|a| a.name.is_some())
                    .map(|a| self.marker(dag, env, &a.value))
                    .transpose()?;
                return Ok(SymVal::Vec3(match frame {
                    None => d,
                    Some(f) => {
                        let kf = env.kinematics(dag, self, &f)?;
                        Sym { dag }.mat_t_vec(&kf.rotation, d)
                    }
                }));
            }
            "spin" => {
                let m = self.marker(dag, env, positional[0])?;
                let k = env.kinematics(dag, self, &m)?;
                // The component of ω along the body's own x axis.
                let x_axis = [k.rotation[0][0], k.rotation[1][0], k.rotation[2][0]];
                return Ok(SymVal::Scalar(Sym { dag }.dot(k.angular_velocity, x_axis)));
            }
            "gap" | "current" | "force" => {
                let index = match self.value(dag, env, positional[0])? {
                    SymVal::Item(ItemKind::Bearing, i) => i,
                    _ => return Err(internal("a bearing function of a non-bearing")),
                };
                return Ok(SymVal::Scalar(env.bearing(dag, self, name, index)?));
            }
            _ => {}
        }
        let vals = positional
            .iter()
            .map(|a| self.value(dag, env, a))
            .collect::<R<Vec<_>>>()?;
        let scalar = |i: usize| match vals.get(i) {
            Some(SymVal::Scalar(x)) => Ok(*x),
            _ => Err(internal("a non-scalar argument")),
        };
        let vector = |i: usize| match vals.get(i) {
            Some(SymVal::Vec3(v)) => Ok(*v),
            _ => Err(internal("a non-vector argument")),
        };
        let f1 =
            |f: Func, dag: &mut Dag| -> R<SymVal> { Ok(SymVal::Scalar(dag.call(f, scalar(0)?))) };
        let f2 = |f: Func2, dag: &mut Dag| -> R<SymVal> {
            Ok(SymVal::Scalar(dag.call2(f, scalar(0)?, scalar(1)?)))
        };
        match name {
            "sin" => f1(Func::Sin, dag),
            "cos" => f1(Func::Cos, dag),
            "tan" => f1(Func::Tan, dag),
            "exp" => f1(Func::Exp, dag),
            "log" => f1(Func::Ln, dag),
            "sqrt" => f1(Func::Sqrt, dag),
            "abs" => f1(Func::Abs, dag),
            "step" => f1(Func::Step, dag),
            "atan2" => f2(Func2::Atan2, dag),
            "min" => f2(Func2::Min, dag),
            "max" => f2(Func2::Max, dag),
            "norm" => Ok(SymVal::Scalar(Sym { dag }.norm(vector(0)?))),
            "dot" => Ok(SymVal::Scalar(Sym { dag }.dot(vector(0)?, vector(1)?))),
            "cross" => Ok(SymVal::Vec3(Sym { dag }.cross(vector(0)?, vector(1)?))),
            "diag" => {
                let z = dag.constant(0.0);
                let (a, b, c) = (scalar(0)?, scalar(1)?, scalar(2)?);
                Ok(SymVal::Mat3([[a, z, z], [z, b, z], [z, z, c]]))
            }
            "rot_x" | "rot_y" | "rot_z" => {
                let axis = match name {
                    "rot_x" => [1.0, 0.0, 0.0],
                    "rot_y" => [0.0, 1.0, 0.0],
                    _ => [0.0, 0.0, 1.0],
                };
                let mut s = Sym { dag };
                let a = s.cv(axis);
                Ok(SymVal::Rot(s.quat_axis_angle(a, scalar(0)?)))
            }
            "axis_angle" => {
                let v = vector(0)?;
                let mut s = Sym { dag };
                let n = s.norm(v);
                let unit = v.map(|c| s.dag.div(c, n));
                Ok(SymVal::Rot(s.quat_axis_angle(unit, scalar(1)?)))
            }
            other => Err(internal(&format!("the function `{other}`"))),
        }
    }

    /// The type the checker gave an expression's value, from its lowered form.
    pub fn ty(v: &SymVal) -> Ty {
        match v {
            SymVal::Scalar(_) => Ty::Scalar,
            SymVal::Vec3(_) => Ty::Vec3,
            SymVal::Mat3(_) => Ty::Mat3,
            SymVal::Rot(_) => Ty::Rotation,
            SymVal::Owner(_) | SymVal::Marker(_) => Ty::Marker,
            SymVal::Shaft(_) => Ty::Shaft,
            SymVal::Item(..) => Ty::Item,
        }
    }
}

fn component(v: SymVal, i: usize) -> R<SymVal> {
    match v {
        SymVal::Vec3(x) => Ok(SymVal::Scalar(x[i])),
        SymVal::Mat3(m) => Ok(SymVal::Vec3(m[i])),
        _ => Err(internal("a component of a non-vector")),
    }
}

fn binary(dag: &mut Dag, op: BinOp, a: SymVal, b: SymVal) -> R<SymVal> {
    use SymVal::*;
    let mut s = Sym { dag };
    Ok(match (op, a, b) {
        (BinOp::Add, Scalar(x), Scalar(y)) => Scalar(s.dag.add(x, y)),
        (BinOp::Sub, Scalar(x), Scalar(y)) => Scalar(s.dag.sub(x, y)),
        (BinOp::Mul, Scalar(x), Scalar(y)) => Scalar(s.dag.mul(x, y)),
        (BinOp::Div, Scalar(x), Scalar(y)) => Scalar(s.dag.div(x, y)),
        (BinOp::Pow, Scalar(x), Scalar(y)) => Scalar(s.dag.pow(x, y)),
        (BinOp::Add, Vec3(x), Vec3(y)) => Vec3(s.add(x, y)),
        (BinOp::Sub, Vec3(x), Vec3(y)) => Vec3(s.sub(x, y)),
        (BinOp::Mul, Scalar(k), Vec3(v)) | (BinOp::Mul, Vec3(v), Scalar(k)) => Vec3(s.scale(k, v)),
        (BinOp::Div, Vec3(v), Scalar(k)) => Vec3(v.map(|c| s.dag.div(c, k))),
        (BinOp::Add, Mat3(x), Mat3(y)) => Mat3(s.mat_add(&x, &y)),
        (BinOp::Sub, Mat3(x), Mat3(y)) => {
            let ny = y.map(|r| s.neg(r));
            Mat3(s.mat_add(&x, &ny))
        }
        (BinOp::Mul, Scalar(k), Mat3(m)) | (BinOp::Mul, Mat3(m), Scalar(k)) => {
            Mat3(s.mat_scale(k, &m))
        }
        (BinOp::Div, Mat3(m), Scalar(k)) => Mat3(m.map(|r| r.map(|c| s.dag.div(c, k)))),
        (BinOp::Mul, Mat3(m), Vec3(v)) => Vec3(s.mat_vec(&m, v)),
        (BinOp::Mul, Rot(q), Vec3(v)) => {
            let r = s.rotation(q);
            Vec3(s.mat_vec(&r, v))
        }
        (BinOp::Mul, Rot(p), Rot(q)) => Rot(s.quat_mul(p, q)),
        (BinOp::Mul, Mat3(a), Mat3(b)) => Mat3(s.mat_mul(&a, &b)),
        (BinOp::Mul, Rot(p), Mat3(b)) => {
            let a = s.rotation(p);
            Mat3(s.mat_mul(&a, &b))
        }
        (BinOp::Mul, Mat3(a), Rot(q)) => {
            let b = s.rotation(q);
            Mat3(s.mat_mul(&a, &b))
        }
        _ => return Err(internal("an operator on operands it does not take")),
    })
}
