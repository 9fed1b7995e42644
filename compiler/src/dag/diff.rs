//! Forward symbolic differentiation on the DAG.
//!
//! [`Dag::tangent`] pushes seeds (the derivative of each input along some direction) through the
//! nodes in topological order: the result for an output is its directional derivative
//! Σ_v ∂e/∂v · seed(v). A partial derivative is the tangent with one seed of 1; a total time
//! derivative along the motion has the velocities as seeds. Inputs without a seed have a zero
//! tangent, and zero tangents are never built, so only the part of the DAG between the seeded
//! inputs and the outputs is touched.

use std::collections::HashMap;

use super::{Dag, ExprId, Func, Func2, Node, VarId};

impl Dag {
    /// ∂e/∂v.
    pub fn diff(&mut self, e: ExprId, v: VarId) -> ExprId {
        let one = self.constant(1.0);
        self.tangent(&[e], &HashMap::from([(v, one)]))[0]
    }

    /// The directional derivatives Σ_v ∂e/∂v · seeds\[v\] of every output `e`.
    pub fn tangent(&mut self, outputs: &[ExprId], seeds: &HashMap<VarId, ExprId>) -> Vec<ExprId> {
        let Some(last) = outputs.iter().map(|e| e.index()).max() else {
            return Vec::new();
        };
        let mut d: Vec<Option<ExprId>> = vec![None; last + 1];
        for i in 0..=last {
            d[i] = self.tangent_of(ExprId(i as u32), &d, seeds);
        }
        let zero = self.constant(0.0);
        outputs
            .iter()
            .map(|e| d[e.index()].unwrap_or(zero))
            .collect()
    }

    /// The tangent of node `e`, given those of its operands (`None` is zero).
    fn tangent_of(
        &mut self,
        e: ExprId,
        d: &[Option<ExprId>],
        seeds: &HashMap<VarId, ExprId>,
    ) -> Option<ExprId> {
        let node = self.node(e);
        let t = |x: ExprId| d[x.index()];
        match node {
            Node::Const(_) => None,
            Node::Var(v) => seeds.get(&v).copied(),
            Node::Add(a, b) => match (t(a), t(b)) {
                (None, None) => None,
                (Some(x), None) | (None, Some(x)) => Some(x),
                (Some(x), Some(y)) => Some(self.add(x, y)),
            },
            Node::Mul(a, b) => {
                let l = t(a).map(|da| self.mul(da, b));
                let r = t(b).map(|db| self.mul(a, db));
                self.add_opt(l, r)
            }
            Node::Div(a, b) => {
                // d(a/b) = (da − (a/b) db) / b
                let num = match (t(a), t(b)) {
                    (None, None) => return None,
                    (da, db) => {
                        let q_db = db.map(|db| self.mul(e, db));
                        let neg = q_db.map(|x| self.neg(x));
                        self.add_opt(da, neg)?
                    }
                };
                Some(self.div(num, b))
            }
            Node::Neg(a) => t(a).map(|da| self.neg(da)),
            Node::Powi(a, n) => {
                let da = t(a)?;
                let p = self.powi(a, n - 1);
                let k = self.constant(f64::from(n));
                let kp = self.mul(k, p);
                Some(self.mul(kp, da))
            }
            Node::Pow(a, b) => {
                // d(a^b) = a^b ln a db + b a^(b−1) da: the second term written without
                // dividing by a, so that it is 0, not 0/0, at a = 0 when b > 1 (a contact
                // law k max(δ, 0)^n out of contact).
                let l = t(b).map(|db| {
                    let ln = self.call(Func::Ln, a);
                    let p = self.mul(e, ln);
                    self.mul(p, db)
                });
                let r = t(a).map(|da| {
                    let one = self.constant(1.0);
                    let b1 = self.sub(b, one);
                    let p = self.pow(a, b1);
                    let bp = self.mul(b, p);
                    self.mul(bp, da)
                });
                self.add_opt(l, r)
            }
            Node::Call(f, a) => {
                let da = t(a)?;
                let slope = match f {
                    Func::Sin => self.call(Func::Cos, a),
                    Func::Cos => {
                        let s = self.call(Func::Sin, a);
                        self.neg(s)
                    }
                    Func::Tan => {
                        let one = self.constant(1.0);
                        let sq = self.powi(e, 2);
                        self.add(one, sq)
                    }
                    Func::Exp => e,
                    Func::Ln => return Some(self.div(da, a)),
                    Func::Sqrt => {
                        let two = self.constant(2.0);
                        let den = self.mul(two, e);
                        return Some(self.div(da, den));
                    }
                    Func::Abs => {
                        // sign(a) = 2 step(a) − 1 (taken as +1 at 0)
                        let s = self.call(Func::Step, a);
                        let two = self.constant(2.0);
                        let one = self.constant(1.0);
                        let ts = self.mul(two, s);
                        self.sub(ts, one)
                    }
                    Func::Step => return None,
                };
                Some(self.mul(slope, da))
            }
            Node::Call2(f, a, b) => match f {
                Func2::Atan2 => {
                    // d atan2(y, x) = (x dy − y dx) / (x² + y²)
                    let l = t(a).map(|dy| self.mul(b, dy));
                    let r = t(b).map(|dx| {
                        let p = self.mul(a, dx);
                        self.neg(p)
                    });
                    let num = self.add_opt(l, r)?;
                    let x2 = self.powi(b, 2);
                    let y2 = self.powi(a, 2);
                    let den = self.add(x2, y2);
                    Some(self.div(num, den))
                }
                Func2::Min | Func2::Max => {
                    if t(a).is_none() && t(b).is_none() {
                        return None;
                    }
                    // The derivative of the operand that is selected (a on ties).
                    let diff = if f == Func2::Min {
                        self.sub(b, a)
                    } else {
                        self.sub(a, b)
                    };
                    let s = self.call(Func::Step, diff);
                    let one = self.constant(1.0);
                    let not_s = self.sub(one, s);
                    let l = t(a).map(|da| self.mul(s, da));
                    let r = t(b).map(|db| self.mul(not_s, db));
                    self.add_opt(l, r)
                }
            },
        }
    }

    fn add_opt(&mut self, a: Option<ExprId>, b: Option<ExprId>) -> Option<ExprId> {
        match (a, b) {
            (None, None) => None,
            (Some(x), None) | (None, Some(x)) => Some(x),
            (Some(x), Some(y)) => Some(self.add(x, y)),
        }
    }
}
