//! Values of expressions as the checker sees them: a type, a variability, and, when the value
//! is known at compile time (constants, and params at their defaults), the number itself.

use crate::model::{BodyRef, Marker};

/// The types of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ty {
    /// A real number.
    Scalar,
    /// A 3-vector, `[x, y, z]`.
    Vec3,
    /// A 3×3 matrix, `diag(..)` or `[[..], [..], [..]]` (rows).
    Mat3,
    /// A rotation, `rot_x(a)`, `axis_angle(v, a)`, compositions `r1 * r2`.
    Rotation,
    /// A rational function of the Laplace variable `s`.
    Transfer,
    /// A point fixed to a body or frame, `body @ [x, y, z]`, `shaft @ x`.
    Marker,
    /// A rigid body (or a shaft node, `shaft[i]`).
    Body,
    /// A frame: `ground` or a `frame` item.
    Frame,
    /// A shaft.
    Shaft,
    /// A magnetic bearing.
    Bearing,
    /// A material.
    Material,
    /// Any other named item (a joint, beam, mount, ...), which no expression can use.
    Item,
    /// A text, `"rpm"` (a param's or an output's unit).
    Text,
}

impl Ty {
    /// "a scalar", "a vector", ... for messages.
    pub fn describe(self) -> &'static str {
        match self {
            Ty::Scalar => "a scalar",
            Ty::Vec3 => "a vector",
            Ty::Mat3 => "a 3x3 matrix",
            Ty::Rotation => "a rotation",
            Ty::Transfer => "a transfer function",
            Ty::Marker => "a marker",
            Ty::Body => "a body",
            Ty::Frame => "a frame",
            Ty::Shaft => "a shaft",
            Ty::Bearing => "a bearing",
            Ty::Material => "a material",
            Ty::Item => "an item",
            Ty::Text => "a text",
        }
    }
}

/// When a value can change, from the most fixed to the least. Each field of an item says the
/// most variable value it accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Variability {
    /// Known when the model compiles (`const`s and literals).
    Constant,
    /// Fixed during a run but settable before it (`param`s).
    Param,
    /// A function of time `t`.
    Time,
    /// A function of the model's state (kinematic functions such as `position(m)`).
    State,
}

impl Variability {
    /// "a constant", "a param", ... for messages.
    pub fn describe(self) -> &'static str {
        match self {
            Variability::Constant => "a constant",
            Variability::Param => "a run-time param",
            Variability::Time => "a function of time",
            Variability::State => "a function of the state",
        }
    }
}

/// A 3×3 matrix, rows first.
pub type Mat3 = [[f64; 3]; 3];

/// A number known at compile time (at the params' defaults).
#[derive(Clone, Debug, PartialEq)]
pub enum Num {
    /// A scalar.
    Scalar(f64),
    /// A vector.
    Vec3([f64; 3]),
    /// A matrix or rotation matrix.
    Mat3(Mat3),
    /// A rational function of `s`.
    Rational(Rational),
}

/// One checked value.
#[derive(Clone, Debug, PartialEq)]
pub struct Val {
    /// Its type.
    pub ty: Ty,
    /// How variable it is.
    pub var: Variability,
    /// The number, when known at compile time.
    pub num: Option<Num>,
    /// What a reference refers to (bodies, frames, bearings, markers...).
    pub target: Option<Target>,
}

/// What a reference-typed value points at.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// A body or shaft node.
    Body(BodyRef),
    /// `ground` or a frame (`None` is ground).
    Frame(Option<usize>),
    /// A marker.
    Marker(Marker),
    /// A shaft, by index.
    Shaft(usize),
    /// A bearing, by index.
    Bearing(usize),
    /// A material, by index.
    Material(usize),
}

impl Val {
    /// A value of type `ty` known only by its type.
    pub fn opaque(ty: Ty, var: Variability) -> Val {
        Val {
            ty,
            var,
            num: None,
            target: None,
        }
    }

    /// A compile-time scalar.
    pub fn scalar(v: f64, var: Variability) -> Val {
        Val {
            ty: Ty::Scalar,
            var,
            num: Some(Num::Scalar(v)),
            target: None,
        }
    }

    /// The scalar, when known.
    pub fn as_scalar(&self) -> Option<f64> {
        match self.num {
            Some(Num::Scalar(v)) => Some(v),
            _ => None,
        }
    }

    /// The vector, when known.
    pub fn as_vec3(&self) -> Option<[f64; 3]> {
        match self.num {
            Some(Num::Vec3(v)) => Some(v),
            _ => None,
        }
    }

    /// The matrix, when known.
    pub fn as_mat3(&self) -> Option<Mat3> {
        match self.num {
            Some(Num::Mat3(m)) => Some(m),
            _ => None,
        }
    }

    /// The rational function (a scalar is a constant one), when known.
    pub fn as_rational(&self) -> Option<Rational> {
        match &self.num {
            Some(Num::Rational(r)) => Some(r.clone()),
            Some(Num::Scalar(v)) => Some(Rational::constant(*v, self.var == Variability::Constant)),
            _ => None,
        }
    }
}

/// A polynomial coefficient: its value at the params' defaults, and whether it is a
/// compile-time constant. Only a constant coefficient equal to zero lowers a degree: a
/// coefficient that depends on a param may be set to anything at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coef {
    /// Value at the params' defaults.
    pub value: f64,
    /// Whether it is fixed at compile time.
    pub constant: bool,
}

impl Coef {
    fn zero() -> Coef {
        Coef {
            value: 0.0,
            constant: true,
        }
    }

    /// Whether the coefficient is zero for every run.
    pub fn is_zero(self) -> bool {
        self.constant && self.value == 0.0
    }

    fn add(self, o: Coef) -> Coef {
        Coef {
            value: self.value + o.value,
            constant: self.constant && o.constant,
        }
    }

    fn mul(self, o: Coef) -> Coef {
        if self.is_zero() || o.is_zero() {
            return Coef::zero();
        }
        Coef {
            value: self.value * o.value,
            constant: self.constant && o.constant,
        }
    }
}

/// A polynomial in `s`, coefficients from the constant term up.
#[derive(Clone, Debug, PartialEq)]
pub struct Poly(pub Vec<Coef>);

impl Poly {
    /// The degree, ignoring compile-time zero leading coefficients; `None` for the zero
    /// polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.0.iter().rposition(|c| !c.is_zero())
    }

    fn add(&self, o: &Poly) -> Poly {
        let n = self.0.len().max(o.0.len());
        let get = |p: &Poly, i: usize| p.0.get(i).copied().unwrap_or_else(Coef::zero);
        Poly((0..n).map(|i| get(self, i).add(get(o, i))).collect())
    }

    fn mul(&self, o: &Poly) -> Poly {
        let mut out = vec![Coef::zero(); self.0.len() + o.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in o.0.iter().enumerate() {
                out[i + j] = out[i + j].add(a.mul(*b));
            }
        }
        Poly(out)
    }

    fn scale(&self, k: Coef) -> Poly {
        Poly(self.0.iter().map(|c| c.mul(k)).collect())
    }
}

/// A rational function N(s)/D(s), kept unreduced (as written, multiplied out).
#[derive(Clone, Debug, PartialEq)]
pub struct Rational {
    /// Numerator.
    pub num: Poly,
    /// Denominator.
    pub den: Poly,
}

impl Rational {
    /// A constant.
    pub fn constant(v: f64, constant: bool) -> Rational {
        Rational {
            num: Poly(vec![Coef { value: v, constant }]),
            den: Poly(vec![Coef {
                value: 1.0,
                constant: true,
            }]),
        }
    }

    /// The Laplace variable `s`.
    pub fn s() -> Rational {
        let one = Coef {
            value: 1.0,
            constant: true,
        };
        Rational {
            num: Poly(vec![Coef::zero(), one]),
            den: Poly(vec![one]),
        }
    }

    /// `a + b`.
    pub fn add(&self, o: &Rational) -> Rational {
        // One denominator for both only when it is the same for every run: equal values at
        // the params' defaults are not enough (Ti = Td = 1 by default are two lags).
        if self.den == o.den && self.den.0.iter().all(|c| c.constant) {
            return Rational {
                num: self.num.add(&o.num),
                den: self.den.clone(),
            };
        }
        Rational {
            num: self.num.mul(&o.den).add(&o.num.mul(&self.den)),
            den: self.den.mul(&o.den),
        }
    }

    /// `-a`.
    pub fn neg(&self) -> Rational {
        Rational {
            num: self.num.scale(Coef {
                value: -1.0,
                constant: true,
            }),
            den: self.den.clone(),
        }
    }

    /// `a * b`.
    pub fn mul(&self, o: &Rational) -> Rational {
        Rational {
            num: self.num.mul(&o.num),
            den: self.den.mul(&o.den),
        }
    }

    /// `a / b`.
    pub fn div(&self, o: &Rational) -> Rational {
        Rational {
            num: self.num.mul(&o.den),
            den: self.den.mul(&o.num),
        }
    }

    /// Whether the function is proper (numerator degree ≤ denominator degree) with a
    /// denominator that is not identically zero.
    pub fn is_proper(&self) -> bool {
        match (self.num.degree(), self.den.degree()) {
            (_, None) => false,
            (None, Some(_)) => true,
            (Some(n), Some(d)) => n <= d,
        }
    }

    /// The number of states of its realisation: the denominator's degree.
    pub fn order(&self) -> usize {
        self.den.degree().unwrap_or(0)
    }
}

/// `a * b` for 3×3 matrices.
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

/// `a * v`.
pub fn mat_vec(a: &Mat3, v: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

/// The rotation matrix of angle `angle` about the unit vector `axis` (Rodrigues).
pub fn axis_angle(axis: [f64; 3], angle: f64) -> Mat3 {
    let n = norm(axis);
    let [x, y, z] = axis.map(|c| c / n);
    let (s, c) = angle.sin_cos();
    let v = 1.0 - c;
    [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]
}

/// The Euclidean norm.
pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The identity matrix.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
