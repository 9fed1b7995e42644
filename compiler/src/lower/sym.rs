//! Vectors, 3×3 matrices and quaternions of DAG expressions: the compile-time algebra that
//! lowering builds equations with. Every function appends scalar nodes to one [`Dag`].
//!
//! Conventions (the paper's, Eq. 1-8): a quaternion is λ = [λ0, λ1, λ2, λ3], scalar first;
//! A(λ) maps body coordinates to global ones; G(λ) is the 3×4 matrix with body-frame angular
//! velocity ω' = 2 G λ̇.

use crate::dag::{Dag, ExprId, Func};

/// A 3-vector.
pub type V3 = [ExprId; 3];
/// A 3×3 matrix, rows first.
pub type M3 = [[ExprId; 3]; 3];
/// A quaternion, scalar first.
pub type Quat = [ExprId; 4];

/// Vector and matrix operations on one DAG.
pub struct Sym<'d> {
    /// The DAG the expressions live in.
    pub dag: &'d mut Dag,
}

impl Sym<'_> {
    /// A constant.
    pub fn c(&mut self, v: f64) -> ExprId {
        self.dag.constant(v)
    }

    /// A constant vector.
    pub fn cv(&mut self, v: [f64; 3]) -> V3 {
        v.map(|x| self.c(x))
    }

    /// `a + b`
    pub fn add(&mut self, a: V3, b: V3) -> V3 {
        [0, 1, 2].map(|i| self.dag.add(a[i], b[i]))
    }

    /// `a − b`
    pub fn sub(&mut self, a: V3, b: V3) -> V3 {
        [0, 1, 2].map(|i| self.dag.sub(a[i], b[i]))
    }

    /// `k a`
    pub fn scale(&mut self, k: ExprId, a: V3) -> V3 {
        a.map(|x| self.dag.mul(k, x))
    }

    /// `−a`
    pub fn neg(&mut self, a: V3) -> V3 {
        a.map(|x| self.dag.neg(x))
    }

    /// `a · b`
    pub fn dot(&mut self, a: V3, b: V3) -> ExprId {
        let terms: Vec<ExprId> = (0..3).map(|i| self.dag.mul(a[i], b[i])).collect();
        self.dag.sum(terms)
    }

    /// `a × b`
    pub fn cross(&mut self, a: V3, b: V3) -> V3 {
        let term = |s: &mut Self, i: usize, j: usize| {
            let p = s.dag.mul(a[i], b[j]);
            let q = s.dag.mul(a[j], b[i]);
            s.dag.sub(p, q)
        };
        [term(self, 1, 2), term(self, 2, 0), term(self, 0, 1)]
    }

    /// `|a|`
    pub fn norm(&mut self, a: V3) -> ExprId {
        let d = self.dot(a, a);
        self.dag.call(Func::Sqrt, d)
    }

    /// `m v`
    pub fn mat_vec(&mut self, m: &M3, v: V3) -> V3 {
        [0, 1, 2].map(|i| self.dot(m[i], v))
    }

    /// `mᵀ v`
    pub fn mat_t_vec(&mut self, m: &M3, v: V3) -> V3 {
        let t = transpose(m);
        self.mat_vec(&t, v)
    }

    /// `a b`
    pub fn mat_mul(&mut self, a: &M3, b: &M3) -> M3 {
        let bt = transpose(b);
        [0, 1, 2].map(|i| [0, 1, 2].map(|j| self.dot(a[i], bt[j])))
    }

    /// `a + b`
    pub fn mat_add(&mut self, a: &M3, b: &M3) -> M3 {
        [0, 1, 2].map(|i| self.add(a[i], b[i]))
    }

    /// `k a`
    pub fn mat_scale(&mut self, k: ExprId, a: &M3) -> M3 {
        [0, 1, 2].map(|i| self.scale(k, a[i]))
    }

    /// The quaternion product `p ⊗ q`, with A(p ⊗ q) = A(p) A(q).
    pub fn quat_mul(&mut self, p: Quat, q: Quat) -> Quat {
        let (p0, pv) = (p[0], [p[1], p[2], p[3]]);
        let (q0, qv) = (q[0], [q[1], q[2], q[3]]);
        let pq = self.dag.mul(p0, q0);
        let d = self.dot(pv, qv);
        let s = self.dag.sub(pq, d);
        let a = self.scale(p0, qv);
        let b = self.scale(q0, pv);
        let c = self.cross(pv, qv);
        let ab = self.add(a, b);
        let v = self.add(ab, c);
        [s, v[0], v[1], v[2]]
    }

    /// The rotation of `angle` about the unit vector `axis`, as a quaternion.
    pub fn quat_axis_angle(&mut self, axis: V3, angle: ExprId) -> Quat {
        let half = self.c(0.5);
        let h = self.dag.mul(half, angle);
        let c = self.dag.call(Func::Cos, h);
        let s = self.dag.call(Func::Sin, h);
        let v = self.scale(s, axis);
        [c, v[0], v[1], v[2]]
    }

    /// A(λ) = (2λ0² − 1) I + 2 (e eᵀ + λ0 ẽ), e = [λ1, λ2, λ3] (Nikravesh).
    pub fn rotation(&mut self, l: Quat) -> M3 {
        let two = self.c(2.0);
        let one = self.c(1.0);
        let l00 = self.dag.mul(l[0], l[0]);
        let t = self.dag.mul(two, l00);
        let diag = self.dag.sub(t, one);
        self.quadratic_rotation(l, diag, two)
    }

    /// The rotation of a body whose quaternion is an unknown: R(λ) = H(λ) / (λᵀλ) with the
    /// homogeneous form H(λ) = (λ0² − eᵀe) I + 2 (e eᵀ + λ0 ẽ) = |λ|² R. It is an exact
    /// rotation for any λ ≠ 0 and equals [`Sym::rotation`] on the unit sphere.
    ///
    /// Why not A(λ) itself: the corrector's iterates leave the unit sphere (the linear
    /// predictor of a quaternion spinning at Ω/2 misses it by (Ωh/2)²), and off it A(λ) is
    /// no rotation: it stretches the spin axis by 1 + 2(|λ|² − 1). A stiff element reads that
    /// stretch as strain (a 20 mm shaft element at 3000 rpm and h = 2e-5 s: about 8 kN), and
    /// Newton's first correction chases it, then undoes it once the norm is restored.
    pub fn body_rotation(&mut self, l: Quat) -> M3 {
        let sq = l.map(|x| self.dag.mul(x, x));
        let norm2 = self.dag.sum(sq.to_vec());
        let ee = self.dag.sum(sq[1..].to_vec());
        let diag = self.dag.sub(sq[0], ee);
        let one = self.c(1.0);
        let inv = self.dag.div(one, norm2);
        let two = self.c(2.0);
        let scale = self.dag.mul(two, inv);
        let diag = self.dag.mul(diag, inv);
        self.quadratic_rotation(l, diag, scale)
    }

    /// The matrix d I + k (e eᵀ + λ0 ẽ), e = [λ1, λ2, λ3]: both forms of the rotation.
    fn quadratic_rotation(&mut self, l: Quat, d: ExprId, k: ExprId) -> M3 {
        let e = [l[1], l[2], l[3]];
        let mut m = [[d; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                let ee = self.dag.mul(e[i], e[j]);
                let skew = match (i, j) {
                    (0, 1) => Some(self.dag.neg(e[2])),
                    (0, 2) => Some(e[1]),
                    (1, 0) => Some(e[2]),
                    (1, 2) => Some(self.dag.neg(e[0])),
                    (2, 0) => Some(self.dag.neg(e[1])),
                    (2, 1) => Some(e[0]),
                    _ => None,
                };
                let inner = match skew {
                    Some(s) => {
                        let l0s = self.dag.mul(l[0], s);
                        self.dag.add(ee, l0s)
                    }
                    None => ee,
                };
                let scaled = self.dag.mul(k, inner);
                *x = if i == j {
                    self.dag.add(d, scaled)
                } else {
                    scaled
                };
            }
        }
        m
    }

    /// The paper's G(λ) (3×4), with ω' = 2 G λ̇ in the body frame.
    pub fn g_matrix(&mut self, l: Quat) -> [[ExprId; 4]; 3] {
        let n = |s: &mut Self, x: ExprId| s.dag.neg(x);
        let (m1, m2, m3) = (n(self, l[1]), n(self, l[2]), n(self, l[3]));
        [
            [m1, l[0], l[3], m2],
            [m2, m3, l[0], l[1]],
            [m3, l[2], m1, l[0]],
        ]
    }

    /// `G x` for a 4-vector `x`.
    pub fn g_times(&mut self, g: &[[ExprId; 4]; 3], x: Quat) -> V3 {
        [0, 1, 2].map(|i| {
            let t: Vec<ExprId> = (0..4).map(|k| self.dag.mul(g[i][k], x[k])).collect();
            self.dag.sum(t)
        })
    }

    /// `Gᵀ v` for a 3-vector `v`.
    pub fn g_t_times(&mut self, g: &[[ExprId; 4]; 3], v: V3) -> Quat {
        [0, 1, 2, 3].map(|k| {
            let t: Vec<ExprId> = (0..3).map(|i| self.dag.mul(g[i][k], v[i])).collect();
            self.dag.sum(t)
        })
    }
}

/// `mᵀ`
pub fn transpose(m: &M3) -> M3 {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[j][i]))
}
