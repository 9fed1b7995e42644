//! Type checking and compile-time evaluation of expressions.
//!
//! Each expression evaluates to a [`Val`]: its type, its variability, and its number when that
//! is known at compile time (params count at their defaults). Errors are reported once, at the
//! innermost expression at fault; the enclosing expressions then evaluate to `None` silently.

use mbd_dsl::Diagnostic;
use mbd_dsl::ast::{Arg, BinOp, Expr, ExprKind, Ident, ItemKind};

use super::Checker;
use super::functions::{FUNCTIONS, Function};
use super::value::{
    Num, Rational, Target, Ty, Val, Variability, axis_angle, mat_mul, mat_vec, norm,
};
use crate::diagnostics::codes;
use crate::model::{BodyRef, Marker, Owner};
use crate::resolve::{BUILTIN_NAMES, Symbol};

use Variability::{Constant, Param, State, Time};

impl Checker<'_> {
    /// Evaluates an expression, or reports why it cannot be and returns `None`.
    pub(super) fn eval(&mut self, e: &Expr) -> Option<Val> {
        match &e.kind {
            ExprKind::Number(v) => Some(Val::scalar(*v, Constant)),
            ExprKind::Text(_) => Some(Val::opaque(Ty::Text, Constant)),
            ExprKind::Name(id) => self.name(id),
            ExprKind::Neg(inner) => {
                let v = self.eval(inner)?;
                let num = match (&v.ty, &v.num) {
                    (Ty::Scalar | Ty::Vec3 | Ty::Mat3 | Ty::Transfer, num) => num.as_ref().map(neg),
                    _ => return self.fail(operands_error(e, "negate", &[&v])),
                };
                Some(Val { num, ..v })
            }
            ExprKind::Binary {
                op: BinOp::At,
                lhs,
                rhs,
            } => self.marker_at(lhs, rhs),
            ExprKind::Binary { op, lhs, rhs } => {
                let (a, b) = (self.eval(lhs), self.eval(rhs));
                self.binary(e, *op, &a?, &b?, rhs)
            }
            ExprKind::Call { func, args } => self.call(e, func, args),
            ExprKind::Vector(items) => self.vector(e, items),
            ExprKind::Member { base, member } => {
                let v = self.eval(base)?;
                let index = match member.text.as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    _ => {
                        let msg = format!("no component `.{}`", member.text);
                        return self.fail(
                            Diagnostic::error(
                                codes::COMPONENT,
                                msg,
                                member.span,
                                "not a component",
                            )
                            .with_hint("a vector has the components .x, .y and .z"),
                        );
                    }
                };
                self.component(e, v, index)
            }
            ExprKind::Index { base, index } => {
                let v = self.eval(base)?;
                let i = self.eval(index)?;
                let Some(k) = i
                    .as_scalar()
                    .filter(|k| k.fract() == 0.0 && *k >= 0.0 && i.var == Constant)
                else {
                    return self.fail(Diagnostic::error(
                        codes::COMPONENT,
                        "an index must be a constant whole number",
                        index.span,
                        "not a constant whole number",
                    ));
                };
                if let (Ty::Shaft, Some(Target::Shaft(shaft))) = (v.ty, &v.target) {
                    let nodes = self.shaft_nodes(*shaft)?.len();
                    if (k as usize) < nodes {
                        let body = BodyRef::ShaftNode {
                            shaft: *shaft,
                            node: k as usize,
                        };
                        return Some(Val {
                            ty: Ty::Body,
                            var: Constant,
                            num: None,
                            target: Some(Target::Body(body)),
                        });
                    }
                    let msg = format!("the shaft has nodes 0 to {}", nodes - 1);
                    return self.fail(Diagnostic::error(
                        codes::COMPONENT,
                        msg,
                        index.span,
                        "out of range",
                    ));
                }
                self.component(e, v, k as usize)
            }
        }
    }

    /// Reports a diagnostic and yields `None`.
    pub(super) fn fail<T>(&mut self, d: Diagnostic) -> Option<T> {
        self.diagnostics.push(d);
        None
    }

    fn name(&mut self, id: &Ident) -> Option<Val> {
        match id.text.as_str() {
            "t" => return Some(Val::opaque(Ty::Scalar, Time)),
            "pi" => return Some(Val::scalar(std::f64::consts::PI, Constant)),
            "s" => {
                return Some(Val {
                    ty: Ty::Transfer,
                    var: Constant,
                    num: Some(Num::Rational(Rational::s())),
                    target: None,
                });
            }
            "ground" => {
                return Some(Val {
                    ty: Ty::Frame,
                    var: Constant,
                    num: None,
                    target: Some(Target::Frame(None)),
                });
            }
            _ => {}
        }
        let reference = |ty, target| {
            Some(Val {
                ty,
                var: Constant,
                num: None,
                target: Some(target),
            })
        };
        match self.symbols.get(&id.text) {
            None => {
                let names: Vec<&str> = self
                    .symbols
                    .names()
                    .chain(BUILTIN_NAMES.iter().map(|(n, _)| *n))
                    .collect();
                let mut d = Diagnostic::error(
                    codes::UNKNOWN_NAME,
                    format!("unknown name `{}`", id.text),
                    id.span,
                    "not declared",
                );
                if let Some(n) = mbd_dsl::nearest(&id.text, names) {
                    d = d.with_hint(format!("did you mean `{n}`?"));
                }
                self.fail(d)
            }
            Some(Symbol::Item { kind, index, item }) => match kind {
                ItemKind::Param => Some(Val::scalar(self.param(index, item)?, Param)),
                ItemKind::Const | ItemKind::Transfer => self.definition(kind, index, item, id),
                ItemKind::Body => reference(Ty::Body, Target::Body(BodyRef::Declared(index))),
                ItemKind::Frame => reference(Ty::Frame, Target::Frame(Some(index))),
                ItemKind::Shaft => reference(Ty::Shaft, Target::Shaft(index)),
                ItemKind::Bearing => reference(Ty::Bearing, Target::Bearing(index)),
                ItemKind::Material => reference(Ty::Material, Target::Material(index)),
                // A signal's value at the time of the evaluation.
                ItemKind::Signal => Some(Val::opaque(Ty::Scalar, Time)),
                _ => Some(Val::opaque(Ty::Item, Constant)),
            },
            Some(Symbol::Disk { shaft, disk }) => {
                let node = self.disk_node(shaft, disk)?;
                reference(Ty::Body, Target::Body(BodyRef::ShaftNode { shaft, node }))
            }
        }
    }

    /// `lhs @ rhs`: a point on a body or frame, or the node of a shaft at an axial position.
    fn marker_at(&mut self, lhs: &Expr, rhs: &Expr) -> Option<Val> {
        let base = self.eval(lhs)?;
        let at = self.eval(rhs)?;
        if at.var > Param {
            let msg = format!(
                "a marker's position must be fixed, but this is {}",
                at.var.describe()
            );
            return self.fail(Diagnostic::error(
                codes::VARIABILITY,
                msg,
                rhs.span,
                "varies",
            ));
        }
        let marker = |owner, offset: Option<&Expr>, value| {
            let m = Marker {
                owner,
                offset: offset.cloned(),
                offset_value: value,
            };
            Some(Val {
                ty: Ty::Marker,
                var: Constant,
                num: None,
                target: Some(Target::Marker(m)),
            })
        };
        match (base.ty, &base.target, at.ty) {
            (Ty::Body, Some(Target::Body(b)), Ty::Vec3) => {
                marker(Owner::Body(*b), Some(rhs), at.as_vec3().unwrap_or_default())
            }
            (Ty::Frame, Some(Target::Frame(f)), Ty::Vec3) => marker(
                Owner::Frame(*f),
                Some(rhs),
                at.as_vec3().unwrap_or_default(),
            ),
            (Ty::Shaft, Some(Target::Shaft(shaft)), Ty::Scalar) => {
                let x = at.as_scalar().unwrap_or(f64::NAN);
                let node = self.node_at(*shaft, x, rhs)?;
                marker(
                    Owner::Body(BodyRef::ShaftNode {
                        shaft: *shaft,
                        node,
                    }),
                    None,
                    [0.0; 3],
                )
            }
            (Ty::Shaft, _, _) => self.fail(
                Diagnostic::error(
                    codes::MARKER,
                    "a shaft marker takes an axial position",
                    rhs.span,
                    format!("{}, not a scalar", at.ty.describe()),
                )
                .with_hint("write `shaft @ 0.15` for the node 0.15 m from the shaft's start"),
            ),
            (Ty::Body | Ty::Frame, _, _) => self.fail(
                Diagnostic::error(
                    codes::MARKER,
                    "a marker's point must be a vector",
                    rhs.span,
                    format!("{}, not a vector", at.ty.describe()),
                )
                .with_hint("write `body @ [x, y, z]`, the point in the body's frame, m"),
            ),
            _ => self.fail(Diagnostic::error(
                codes::MARKER,
                format!(
                    "`@` needs a body, frame or shaft on its left, not {}",
                    base.ty.describe()
                ),
                lhs.span,
                "not a body, frame or shaft",
            )),
        }
    }

    fn binary(&mut self, e: &Expr, op: BinOp, a: &Val, b: &Val, rhs: &Expr) -> Option<Val> {
        use Ty::*;
        let var = a.var.max(b.var);
        let transfer = |x: &Val| matches!(x.ty, Transfer | Scalar);
        let either_transfer = a.ty == Transfer || b.ty == Transfer;
        let ty = match (op, a.ty, b.ty) {
            (BinOp::Add | BinOp::Sub, Scalar, Scalar) => Scalar,
            (BinOp::Add | BinOp::Sub, Vec3, Vec3) => Vec3,
            (BinOp::Add | BinOp::Sub, Mat3, Mat3) => Mat3,
            (BinOp::Mul, Scalar, Scalar) | (BinOp::Div, Scalar, Scalar) => Scalar,
            (BinOp::Mul, Scalar, Vec3)
            | (BinOp::Mul, Vec3, Scalar)
            | (BinOp::Div, Vec3, Scalar) => Vec3,
            (BinOp::Mul, Scalar, Mat3)
            | (BinOp::Mul, Mat3, Scalar)
            | (BinOp::Div, Mat3, Scalar) => Mat3,
            (BinOp::Mul, Mat3 | Rotation, Vec3) => Vec3,
            (BinOp::Mul, Rotation, Rotation) => Rotation,
            (BinOp::Mul, Mat3 | Rotation, Mat3 | Rotation) => Mat3,
            (BinOp::Pow, Scalar, Scalar) => Scalar,
            (BinOp::Pow, Transfer, Scalar) => Transfer,
            (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div, _, _)
                if either_transfer && transfer(a) && transfer(b) =>
            {
                Transfer
            }
            _ => {
                let what = match op {
                    BinOp::Add => "add",
                    BinOp::Sub => "subtract",
                    BinOp::Mul => "multiply",
                    BinOp::Div => "divide",
                    _ => "raise to a power",
                };
                let mut d = operands_error(e, what, &[a, b]);
                if (a.ty, b.ty) == (Vec3, Vec3) && op == BinOp::Mul {
                    d = d.with_hint("use dot(u, v) or cross(u, v)");
                }
                return self.fail(d);
            }
        };
        if ty == Transfer
            && op == BinOp::Pow
            && (b.var != Constant
                || b.as_scalar()
                    .is_none_or(|k| k.fract() != 0.0 || !(0.0..=16.0).contains(&k)))
        {
            return self.fail(Diagnostic::error(
                codes::OPERANDS,
                "a transfer function can only be raised to a constant whole power from 0 to 16",
                rhs.span,
                "not a constant whole number",
            ));
        }
        if op == BinOp::Div && b.ty == Scalar && b.as_scalar() == Some(0.0) {
            return self.fail(Diagnostic::error(
                codes::DOMAIN,
                "division by zero",
                rhs.span,
                "this is zero",
            ));
        }
        let num = match (&a.num, &b.num) {
            (Some(x), Some(y)) => numeric(op, ty, a, x, b, y),
            _ => None,
        };
        if let Some(Num::Scalar(v)) = num
            && !v.is_finite()
        {
            return self.fail(Diagnostic::error(
                codes::DOMAIN,
                "the result is not a finite number",
                e.span,
                "not finite",
            ));
        }
        Some(Val {
            ty,
            var,
            num,
            target: None,
        })
    }

    fn vector(&mut self, e: &Expr, items: &[Expr]) -> Option<Val> {
        let vals: Vec<Option<Val>> = items.iter().map(|i| self.eval(i)).collect();
        let vals: Vec<Val> = vals.into_iter().collect::<Option<_>>()?;
        let var = vals.iter().map(|v| v.var).max().unwrap_or(Constant);
        if vals.len() == 3 && vals.iter().all(|v| v.ty == Ty::Scalar) {
            let num = vals
                .iter()
                .map(Val::as_scalar)
                .collect::<Option<Vec<f64>>>()
                .map(|v| Num::Vec3([v[0], v[1], v[2]]));
            return Some(Val {
                ty: Ty::Vec3,
                var,
                num,
                target: None,
            });
        }
        if vals.len() == 3 && vals.iter().all(|v| v.ty == Ty::Vec3) {
            let num = vals
                .iter()
                .map(Val::as_vec3)
                .collect::<Option<Vec<_>>>()
                .map(|r| Num::Mat3([r[0], r[1], r[2]]));
            return Some(Val {
                ty: Ty::Mat3,
                var,
                num,
                target: None,
            });
        }
        self.fail(
            Diagnostic::error(
                codes::TYPE_MISMATCH,
                "a vector has three scalar components",
                e.span,
                format!("{} components", vals.len()),
            )
            .with_hint("write [x, y, z], or three rows [[..], [..], [..]] for a matrix"),
        )
    }

    fn component(&mut self, e: &Expr, v: Val, i: usize) -> Option<Val> {
        let num = match (&v.ty, &v.num) {
            (Ty::Vec3, Some(Num::Vec3(x))) if i < 3 => Some(Num::Scalar(x[i])),
            (Ty::Mat3, Some(Num::Mat3(m))) if i < 3 => Some(Num::Vec3(m[i])),
            _ => None,
        };
        let ty = match v.ty {
            Ty::Vec3 if i < 3 => Ty::Scalar,
            Ty::Mat3 if i < 3 => Ty::Vec3,
            Ty::Vec3 | Ty::Mat3 => {
                return self.fail(Diagnostic::error(
                    codes::COMPONENT,
                    format!("index {i} is out of range 0 to 2"),
                    e.span,
                    "out of range",
                ));
            }
            other => {
                let msg = format!("{} has no components", other.describe());
                return self.fail(Diagnostic::error(
                    codes::COMPONENT,
                    msg,
                    e.span,
                    "not a vector or matrix",
                ));
            }
        };
        Some(Val {
            ty,
            var: v.var,
            num,
            target: None,
        })
    }

    fn call(&mut self, e: &Expr, func: &Ident, args: &[Arg]) -> Option<Val> {
        let Some(&Function {
            name, signature, ..
        }) = FUNCTIONS.iter().find(|f| f.name == func.text)
        else {
            let mut d = Diagnostic::error(
                codes::UNKNOWN_FUNCTION,
                format!("unknown function `{}`", func.text),
                func.span,
                "no such function",
            );
            let names = FUNCTIONS.iter().map(|f| f.name);
            if let Some(n) = mbd_dsl::nearest(&func.text, names) {
                d = d.with_hint(format!("did you mean `{n}`?"));
            } else if [
                "fixed",
                "revolute",
                "prismatic",
                "spherical",
                "magnetic",
                "bushing",
            ]
            .contains(&func.text.as_str())
            {
                d = d.with_hint(format!("`{}` makes an element; it goes after `joint NAME =`, `bearing NAME =` or `mount NAME =`", func.text));
            }
            return self.fail(d);
        };
        let named_ok = |n: &str| name == "rel_position" && n == "in";
        for a in args {
            if let Some(n) = &a.name
                && !named_ok(&n.text)
            {
                let msg = format!("`{name}` takes no argument named `{}`", n.text);
                return self.fail(
                    Diagnostic::error(codes::ARGUMENTS, msg, n.span, "unexpected named argument")
                        .with_hint(format!("call it as {signature}")),
                );
            }
        }
        let positional: Vec<&Expr> = args
            .iter()
            .filter(|a| a.name.is_none())
            .map(|a| &a.value)
            .collect();
        let arity = match name {
            "atan2" | "min" | "max" | "dot" | "cross" | "axis_angle" | "rel_position" => 2,
            "diag" => 3,
            _ => 1,
        };
        if positional.len() != arity {
            let msg = format!(
                "`{name}` takes {arity} argument{}, found {}",
                if arity == 1 { "" } else { "s" },
                positional.len()
            );
            return self.fail(
                Diagnostic::error(codes::ARGUMENTS, msg, e.span, "wrong number of arguments")
                    .with_hint(format!("call it as {signature}")),
            );
        }
        match name {
            "position" | "velocity" | "angular_velocity" => {
                self.marker(positional[0])?;
                Some(Val::opaque(Ty::Vec3, State))
            }
            "rel_position" => {
                self.marker(positional[0])?;
                self.marker(positional[1])?;
                if let Some(frame) = args.iter().find(|a| a.name.is_some()) {
                    let v = self.eval(&frame.value)?;
                    if !matches!(v.ty, Ty::Frame | Ty::Body) {
                        return self.fail(type_error(&frame.value, "a frame or body", &v));
                    }
                }
                Some(Val::opaque(Ty::Vec3, State))
            }
            "gap" | "current" | "force" => {
                let v = self.eval(positional[0])?;
                if v.ty != Ty::Bearing {
                    return self.fail(type_error(positional[0], "a bearing", &v));
                }
                Some(Val::opaque(Ty::Scalar, State))
            }
            "spin" => {
                let v = self.eval(positional[0])?;
                if v.ty != Ty::Body {
                    return self.fail(type_error(positional[0], "a body", &v));
                }
                Some(Val::opaque(Ty::Scalar, State))
            }
            _ => self.math(e, name, &positional),
        }
    }

    /// The math functions: all arguments are values, the result is computed when they are known.
    fn math(&mut self, e: &Expr, name: &str, args: &[&Expr]) -> Option<Val> {
        let wanted: &[Ty] = match name {
            "norm" => &[Ty::Vec3],
            "dot" | "cross" => &[Ty::Vec3, Ty::Vec3],
            "axis_angle" => &[Ty::Vec3, Ty::Scalar],
            _ => &[Ty::Scalar, Ty::Scalar, Ty::Scalar],
        };
        let mut vals = Vec::new();
        for (arg, want) in args.iter().zip(wanted) {
            let v = self.eval(arg)?;
            if v.ty != *want {
                return self.fail(type_error(arg, want.describe(), &v));
            }
            vals.push(v);
        }
        let var = vals.iter().map(|v| v.var).max().unwrap_or(Constant);
        let s = |i: usize| vals[i].as_scalar();
        let v3 = |i: usize| vals[i].as_vec3();
        let domain = |this: &mut Self, msg: &str| {
            this.fail::<Val>(Diagnostic::error(
                codes::DOMAIN,
                msg.to_string(),
                e.span,
                "outside the domain",
            ))
        };
        let (ty, num) = match name {
            "sin" | "cos" | "tan" | "exp" | "log" | "sqrt" | "abs" | "step" => {
                if let Some(x) = s(0) {
                    if name == "log" && x <= 0.0 {
                        return domain(self, &format!("log of {x}, which is not positive"));
                    }
                    if name == "sqrt" && x < 0.0 {
                        return domain(self, &format!("sqrt of {x}, which is negative"));
                    }
                }
                let f: fn(f64) -> f64 = match name {
                    "sin" => f64::sin,
                    "cos" => f64::cos,
                    "tan" => f64::tan,
                    "exp" => f64::exp,
                    "log" => f64::ln,
                    "sqrt" => f64::sqrt,
                    "step" => |x| if x >= 0.0 { 1.0 } else { 0.0 },
                    _ => f64::abs,
                };
                (Ty::Scalar, s(0).map(|x| Num::Scalar(f(x))))
            }
            "atan2" | "min" | "max" => {
                let f: fn(f64, f64) -> f64 = match name {
                    "atan2" => f64::atan2,
                    "min" => f64::min,
                    _ => f64::max,
                };
                (
                    Ty::Scalar,
                    s(0).zip(s(1)).map(|(a, b)| Num::Scalar(f(a, b))),
                )
            }
            "norm" => (Ty::Scalar, v3(0).map(|v| Num::Scalar(norm(v)))),
            "dot" => (
                Ty::Scalar,
                v3(0)
                    .zip(v3(1))
                    .map(|(a, b)| Num::Scalar(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])),
            ),
            "cross" => (
                Ty::Vec3,
                v3(0).zip(v3(1)).map(|(a, b)| {
                    Num::Vec3([
                        a[1] * b[2] - a[2] * b[1],
                        a[2] * b[0] - a[0] * b[2],
                        a[0] * b[1] - a[1] * b[0],
                    ])
                }),
            ),
            "diag" => {
                let d = s(0)
                    .zip(s(1))
                    .zip(s(2))
                    .map(|((a, b), c)| Num::Mat3([[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]]));
                (Ty::Mat3, d)
            }
            "rot_x" | "rot_y" | "rot_z" => {
                let axis = match name {
                    "rot_x" => [1.0, 0.0, 0.0],
                    "rot_y" => [0.0, 1.0, 0.0],
                    _ => [0.0, 0.0, 1.0],
                };
                (Ty::Rotation, s(0).map(|a| Num::Mat3(axis_angle(axis, a))))
            }
            _ => {
                // axis_angle
                if let Some(axis) = v3(0)
                    && norm(axis) == 0.0
                {
                    return self.fail(Diagnostic::error(
                        codes::ZERO_AXIS,
                        "the rotation axis is the zero vector",
                        args[0].span,
                        "zero",
                    ));
                }
                (
                    Ty::Rotation,
                    v3(0).zip(s(1)).map(|(a, k)| Num::Mat3(axis_angle(a, k))),
                )
            }
        };
        Some(Val {
            ty,
            var,
            num,
            target: None,
        })
    }

    /// Evaluates a marker: a body, frame or shaft node (its origin), or `X @ point`.
    pub(super) fn marker(&mut self, e: &Expr) -> Option<Marker> {
        let v = self.eval(e)?;
        match (v.ty, v.target.clone()) {
            (Ty::Marker, Some(Target::Marker(m))) => Some(m),
            (Ty::Body, Some(Target::Body(b))) => Some(Marker {
                owner: Owner::Body(b),
                offset: None,
                offset_value: [0.0; 3],
            }),
            (Ty::Frame, Some(Target::Frame(f))) => Some(Marker {
                owner: Owner::Frame(f),
                offset: None,
                offset_value: [0.0; 3],
            }),
            (Ty::Shaft, _) => self.fail(
                Diagnostic::error(
                    codes::MARKER,
                    "a shaft is not one point",
                    e.span,
                    "a whole shaft",
                )
                .with_hint("name one of its nodes: `shaft @ x` (axial position, m) or `shaft[i]`"),
            ),
            _ => self.fail(type_error(
                e,
                "a marker (a body, frame or `body @ [x, y, z]`)",
                &v,
            )),
        }
    }
}

/// "expected a vector, found a scalar".
pub(super) fn type_error(e: &Expr, expected: &str, found: &Val) -> Diagnostic {
    Diagnostic::error(
        codes::TYPE_MISMATCH,
        format!("expected {expected}, found {}", found.ty.describe()),
        e.span,
        found.ty.describe(),
    )
}

fn operands_error(e: &Expr, what: &str, vals: &[&Val]) -> Diagnostic {
    let types: Vec<&str> = vals.iter().map(|v| v.ty.describe()).collect();
    Diagnostic::error(
        codes::OPERANDS,
        format!("cannot {what} {}", types.join(" and ")),
        e.span,
        "invalid operands",
    )
}

fn neg(n: &Num) -> Num {
    match n {
        Num::Scalar(v) => Num::Scalar(-v),
        Num::Vec3(v) => Num::Vec3(v.map(|x| -x)),
        Num::Mat3(m) => Num::Mat3(m.map(|r| r.map(|x| -x))),
        Num::Rational(r) => Num::Rational(r.neg()),
    }
}

/// The number of `a op b` when both are known.
fn numeric(op: BinOp, ty: Ty, a: &Val, x: &Num, b: &Val, y: &Num) -> Option<Num> {
    use Num::*;
    if ty == Ty::Transfer {
        let (p, q) = (a.as_rational()?, b.as_rational()?);
        return Some(Rational(match op {
            BinOp::Add => p.add(&q),
            BinOp::Sub => p.add(&q.neg()),
            BinOp::Mul => p.mul(&q),
            BinOp::Div => p.div(&q),
            _ => {
                let k = b.as_scalar()? as usize;
                (0..k).fold(
                    crate::check::value::Rational::constant(1.0, true),
                    |acc, _| acc.mul(&p),
                )
            }
        }));
    }
    let zip = |f: fn(f64, f64) -> f64| -> Option<Num> {
        Some(match (x, y) {
            (Scalar(p), Scalar(q)) => Scalar(f(*p, *q)),
            (Vec3(p), Vec3(q)) => Vec3([0, 1, 2].map(|i| f(p[i], q[i]))),
            (Mat3(p), Mat3(q)) => Mat3([0, 1, 2].map(|i| [0, 1, 2].map(|j| f(p[i][j], q[i][j])))),
            (Scalar(k), Vec3(v)) | (Vec3(v), Scalar(k)) => Vec3(v.map(|c| f(c, *k))),
            (Scalar(k), Mat3(m)) | (Mat3(m), Scalar(k)) => Mat3(m.map(|r| r.map(|c| f(c, *k)))),
            _ => return None,
        })
    };
    match op {
        BinOp::Add => zip(|p, q| p + q),
        BinOp::Sub => zip(|p, q| p - q),
        BinOp::Div => zip(|p, q| p / q),
        BinOp::Pow => zip(f64::powf),
        BinOp::Mul => match (x, y) {
            (Mat3(m), Vec3(v)) => Some(Vec3(mat_vec(m, v))),
            (Mat3(m), Mat3(n)) => Some(Mat3(mat_mul(m, n))),
            _ => zip(|p, q| p * q),
        },
        BinOp::At => None,
    }
}
