//! Admissibility rules: what a model's values must satisfy to describe a machine that can
//! exist (a positive mass, a Poisson's ratio in (−1, ½), the inertia tensor of some real body).
//!
//! One rule, two places. The checker applies each [`Rule`] to the values it knows at compile
//! time (params at their defaults). A ruled value that depends on params is also a [`Check`]
//! of the model's [`Layout`](crate::Layout): the data program computes it, and the runtime
//! applies the same rule, in the same words, whenever a param is set. So no value set at run
//! time (command line, library, Python, FMU, sweep) gets past a rule the model's own text
//! could not.

use crate::{List, Text};

/// A 3×3 matrix, row by row.
pub type Mat3 = [[f64; 3]; 3];

/// A condition on one or a few values of an item's fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// x > 0 (a mass, a modulus, a diameter, a bearing's gain).
    Positive,
    /// x ≥ 0 (a damping, an unbalance, a moment of a disk).
    NonNegative,
    /// x at least the smallest normal 64-bit float, 2.2e-308 (a derived section property:
    /// below it the value has lost its precision, and what divides by it overflows).
    Normal,
    /// low < x < high (Poisson's ratio: −1 < ν < ½).
    Between(f64, f64),
    /// 0 < x ≤ 1 (a coefficient of restitution).
    Fraction,
    /// x ≥ low (a contact law's exponent: at least 1).
    AtLeast(f64),
    /// A whole number from low to high (a count of harmonics, a seed).
    Whole(f64, f64),
    /// Two values, a < b (an inner diameter less than the outer, a clearance less than the air
    /// gap).
    Less,
    /// Two values, a ≤ 2 b (a disk's polar moment at most twice its diametral one: the
    /// triangle inequality of an axisymmetric body).
    AtMostTwice,
    /// Three values, none negative (a mount's stiffness or damping per axis).
    NonNegativeComponents,
    /// Nine values, an inertia tensor row by row: finite, symmetric and positive definite.
    PositiveDefinite,
    /// Nine values, an inertia tensor row by row: its principal moments satisfy the triangle
    /// inequality I₁ + I₂ ≥ I₃ (the tensor of a real body; one that is not positive definite
    /// is [`Rule::PositiveDefinite`]'s to refuse).
    Triangle,
    /// One value, the leading denominator coefficient of a transfer function: not zero (a zero
    /// would lower the order the model's states were laid out for).
    LeadingCoefficient,
}

impl Rule {
    /// How many values the rule reads.
    pub fn arity(self) -> usize {
        match self {
            Rule::Less | Rule::AtMostTwice => 2,
            Rule::NonNegativeComponents => 3,
            Rule::PositiveDefinite | Rule::Triangle => 9,
            Rule::Positive
            | Rule::NonNegative
            | Rule::Normal
            | Rule::Between(..)
            | Rule::Fraction
            | Rule::AtLeast(..)
            | Rule::Whole(..)
            | Rule::LeadingCoefficient => 1,
        }
    }

    /// How `values` (of the fields `names`, one name per field: a vector or a tensor is one
    /// field) break the rule, as a sentence about the fields ("`mass` must be positive, but it
    /// is -50"); `None` when they keep it. NaN breaks every rule.
    pub fn breach(self, names: &[&str], values: &[f64]) -> Option<String> {
        let name = |k: usize| names.get(k).copied().unwrap_or("?");
        let value = |k: usize| values.get(k).copied().unwrap_or(f64::NAN);
        let (a, x) = (name(0), value(0));
        match self {
            Rule::Positive => unless(x > 0.0, || format!("`{a}` must be positive, but it is {}", shown(x))),
            Rule::NonNegative => {
                unless(x >= 0.0, || format!("`{a}` must be zero or positive, but it is {}", shown(x)))
            }
            Rule::Normal => unless(x >= f64::MIN_POSITIVE, || {
                format!("`{a}` = {} is below the smallest normal 64-bit float (2.2e-308): too small to compute with", shown(x))
            }),
            Rule::Between(low, high) => unless(x > low && x < high, || {
                format!("`{a}` must be between {low} and {high}, but it is {}", shown(x))
            }),
            Rule::Fraction => unless(x > 0.0 && x <= 1.0, || {
                format!("`{a}` must be in (0, 1], but it is {}", shown(x))
            }),
            Rule::AtLeast(low) => {
                unless(x >= low, || format!("`{a}` must be at least {low}, but it is {}", shown(x)))
            }
            Rule::Whole(low, high) => unless(x.fract() == 0.0 && x >= low && x <= high, || {
                format!("`{a}` must be a whole number from {low} to {high}, but it is {}", shown(x))
            }),
            Rule::Less => {
                let y = value(1);
                unless(x < y, || format!("`{a}` = {} must be less than `{}` = {}", shown(x), name(1), shown(y)))
            }
            Rule::AtMostTwice => {
                let y = value(1);
                unless(x <= 2.0 * y * (1.0 + 1e-12), || {
                    format!("`{a}` = {} must be at most twice `{}` = {}", shown(x), name(1), shown(y))
                })
            }
            Rule::NonNegativeComponents => {
                let v = [x, value(1), value(2)];
                unless(v.iter().all(|c| *c >= 0.0), || {
                    let v = v.map(|c| shown(c).to_string()).join(", ");
                    format!("`{a}` must have no negative component, but it is [{v}]")
                })
            }
            Rule::PositiveDefinite | Rule::Triangle => {
                let mut m = [[f64::NAN; 3]; 3];
                for (k, v) in values.iter().take(9).enumerate() {
                    m[k / 3][k % 3] = *v;
                }
                let moments = |e: [f64; 3]| e.map(|x| format!("{}", significant(x))).join(", ");
                match (self, inertia_fault(&m)?) {
                    (Rule::Triangle, InertiaFault::Triangle(e)) => Some(format!("`{a}` belongs to no body: its largest principal moment exceeds the sum of the other two (principal moments {})", moments(e))),
                    (Rule::Triangle, _) | (_, InertiaFault::Triangle(_)) => None,
                    (_, InertiaFault::NotFinite) => Some(format!("`{a}` has a component that is not finite")),
                    (_, InertiaFault::NotSymmetric) => Some(format!("`{a}` is not symmetric: I[i][j] differs from I[j][i]")),
                    (_, InertiaFault::NotPositive(e)) => Some(format!("`{a}` is not positive definite: its principal moments are {}", moments(e))),
                }
            }
            Rule::LeadingCoefficient => (x == 0.0 || !x.is_finite()).then(|| {
                format!("the leading denominator coefficient of `{a}` is {}, which would lower the transfer function's order", shown(x))
            }),
        }
    }
}

/// A number as messages show it: as Rust prints it when that is short (`-50`, `0.0006`),
/// in exponent form otherwise (`1e-80`, not 80 zeros).
pub fn shown(x: f64) -> impl std::fmt::Display {
    struct Shown(f64);
    impl std::fmt::Display for Shown {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            let x = self.0;
            if x == 0.0 || !x.is_finite() || (1e-4..1e16).contains(&x.abs()) {
                write!(f, "{x}")
            } else {
                write!(f, "{x:e}")
            }
        }
    }
    Shown(x)
}

/// `None` when `keeps` (written as the rule holds, so that NaN, which compares false, breaks
/// it), else the breach.
fn unless(keeps: bool, breach: impl FnOnce() -> String) -> Option<String> {
    if keeps { None } else { Some(breach()) }
}

/// A ruled value of a model that depends on its params: the runtime applies `rule` to the data
/// slots `slot..slot + rule.arity()` whenever a param is set.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The rule.
    pub rule: Rule,
    /// The item, as messages name it: "body `rotor`", "section 2 of shaft `s`".
    pub item: Text,
    /// The item's line in the model's text (from 1).
    pub line: usize,
    /// The checked fields' names.
    pub fields: List<Text>,
    /// The first data slot of the checked values.
    pub slot: usize,
    /// The params the values depend on (indices into the description's params).
    pub params: List<usize>,
}

impl Check {
    /// The data slots the check reads.
    pub fn slots(&self) -> std::ops::Range<usize> {
        self.slot..self.slot + self.rule.arity()
    }

    /// How `data` breaks the check, as a located sentence ("body `rotor` (line 12): `mass`
    /// must be positive, but it is -50"); `None` when it keeps it (or `data` is too short,
    /// which [`Layout::validate`](crate::Layout::validate) rules out).
    pub fn breach(&self, data: &[f64]) -> Option<String> {
        let values = data.get(self.slots())?;
        let names: Vec<&str> = self.fields.iter().map(|f| &**f).collect();
        let why = self.rule.breach(&names, values)?;
        Some(format!("{} (line {}): {why}", self.item, self.line))
    }
}

/// `x` rounded to 6 significant digits, for messages.
fn significant(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(5 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// Eigenvalues of a symmetric 3×3 matrix, ascending (the trigonometric closed form).
pub fn symmetric_eigenvalues(a: &Mat3) -> [f64; 3] {
    let p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    if p1 == 0.0 {
        let mut d = [a[0][0], a[1][1], a[2][2]];
        d.sort_by(f64::total_cmp);
        return d;
    }
    let p2 = (a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let b = |i: usize, j: usize| (a[i][j] - if i == j { q } else { 0.0 }) / p;
    let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let middle = 3.0 * q - largest - smallest;
    [smallest, middle, largest]
}

/// What is wrong with an inertia tensor, if anything.
#[derive(Debug, PartialEq)]
pub enum InertiaFault {
    /// A component is NaN or infinite.
    NotFinite,
    /// `I[i][j] != I[j][i]`.
    NotSymmetric,
    /// A principal moment ≤ 0 (the ascending principal moments are attached).
    NotPositive([f64; 3]),
    /// The largest principal moment exceeds the sum of the other two: no mass distribution has
    /// it (`I1 + I2 ≥ I3` holds for every real body).
    Triangle([f64; 3]),
}

/// Checks that an inertia tensor about the centre of mass belongs to some real body:
/// symmetric, positive definite, and with principal moments satisfying the triangle
/// inequality. Tolerances are relative to the tensor's size.
pub fn inertia_fault(i: &Mat3) -> Option<InertiaFault> {
    if i.iter().flatten().any(|x| !x.is_finite()) {
        return Some(InertiaFault::NotFinite);
    }
    let scale = i.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
    let tol = 1e-12 * scale.max(f64::MIN_POSITIVE);
    for (r, c) in [(0, 1), (0, 2), (1, 2)] {
        if (i[r][c] - i[c][r]).abs() > tol {
            return Some(InertiaFault::NotSymmetric);
        }
    }
    let e = symmetric_eigenvalues(i);
    if e[0] <= tol {
        return Some(InertiaFault::NotPositive(e));
    }
    if e[2] > e[0] + e[1] + 1e-9 * e[2] {
        return Some(InertiaFault::Triangle(e));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_rotated_diagonal_tensor_are_its_diagonal() {
        // R diag(1, 2, 3) R^T for a rotation of 0.3 rad about z: eigenvalues 1, 2, 3.
        let (s, c) = 0.3_f64.sin_cos();
        let a = [
            [c * c + 2.0 * s * s, (1.0 - 2.0) * c * s, 0.0],
            [(1.0 - 2.0) * c * s, s * s + 2.0 * c * c, 0.0],
            [0.0, 0.0, 3.0],
        ];
        let e = symmetric_eigenvalues(&a);
        for (got, want) in e.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn each_rule_admits_its_domain_and_names_what_breaks_it() {
        let one = |rule: Rule, x: f64| rule.breach(&["x"], &[x]);
        assert_eq!(one(Rule::Positive, 1e-300), None);
        assert_eq!(
            one(Rule::Positive, -50.0).as_deref(),
            Some("`x` must be positive, but it is -50")
        );
        assert!(one(Rule::Positive, 0.0).is_some());
        assert!(one(Rule::Positive, f64::NAN).is_some());
        assert_eq!(shown(1e-80).to_string(), "1e-80");
        assert_eq!(shown(-50.0).to_string(), "-50");
        assert_eq!(shown(6e-4).to_string(), "0.0006");
        assert_eq!(one(Rule::NonNegative, 0.0), None);
        assert_eq!(one(Rule::Normal, 1e-300), None);
        assert!(one(Rule::Normal, 1e-310).is_some() && one(Rule::Normal, 0.0).is_some());
        assert!(one(Rule::NonNegative, -1e-300).is_some());
        let count = Rule::Whole(1.0, 1e5);
        assert_eq!(one(count, 200.0), None);
        assert_eq!(
            one(count, 2.5).as_deref(),
            Some("`x` must be a whole number from 1 to 100000, but it is 2.5")
        );
        assert!(one(count, 0.0).is_some() && one(count, 1e6).is_some());
        assert!(one(count, f64::NAN).is_some() && one(count, f64::INFINITY).is_some());
        let nu = Rule::Between(-1.0, 0.5);
        assert_eq!(one(nu, 0.3), None);
        assert!(one(nu, 0.5).is_some() && one(nu, -1.0).is_some());
        assert_eq!(Rule::Less.breach(&["a", "b"], &[1.0, 2.0]), None);
        assert_eq!(
            Rule::Less
                .breach(&["inner", "outer"], &[2.0, 2.0])
                .as_deref(),
            Some("`inner` = 2 must be less than `outer` = 2")
        );
        assert_eq!(Rule::AtMostTwice.breach(&["ip", "id"], &[2.0, 1.0]), None);
        assert!(
            Rule::AtMostTwice
                .breach(&["ip", "id"], &[2.1, 1.0])
                .is_some()
        );
        let comps = Rule::NonNegativeComponents;
        assert_eq!(comps.breach(&["k"], &[0.0, 1.0, 2.0]), None);
        assert!(comps.breach(&["k"], &[0.0, -1.0, 2.0]).is_some());
        let unit = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let flat = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0];
        let rod = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 3.0];
        for rule in [Rule::PositiveDefinite, Rule::Triangle] {
            assert_eq!(rule.breach(&["I"], &unit), None);
        }
        let pd = Rule::PositiveDefinite.breach(&["I"], &flat);
        assert!(pd.unwrap().contains("positive definite"));
        assert_eq!(
            Rule::Triangle.breach(&["I"], &flat),
            None,
            "one report per fault"
        );
        assert_eq!(Rule::PositiveDefinite.breach(&["I"], &rod), None);
        assert!(Rule::Triangle.breach(&["I"], &rod).is_some());
        assert_eq!(one(Rule::LeadingCoefficient, 1e-9), None);
        assert!(one(Rule::LeadingCoefficient, 0.0).is_some());
        for rule in [
            Rule::Positive,
            Rule::Less,
            Rule::PositiveDefinite,
            Rule::NonNegativeComponents,
        ] {
            let nan = vec![f64::NAN; rule.arity()];
            assert!(
                rule.breach(&["a", "b"], &nan).is_some(),
                "{rule:?} admits NaN"
            );
        }
    }

    #[test]
    fn a_check_names_its_item_line_and_field() {
        let check = Check {
            rule: Rule::Positive,
            item: "body `rotor`".into(),
            line: 12,
            fields: vec!["mass".into()].into(),
            slot: 1,
            params: vec![0].into(),
        };
        assert_eq!(check.breach(&[0.0, 3.0]), None);
        assert_eq!(
            check.breach(&[0.0, -50.0]).as_deref(),
            Some("body `rotor` (line 12): `mass` must be positive, but it is -50")
        );
    }

    #[test]
    fn a_thin_rod_passes_and_an_impossible_tensor_fails() {
        // A thin rod has principal moments (0+, I, I): the triangle inequality holds with equality.
        assert_eq!(
            inertia_fault(&[[1e-9, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
            None
        );
        assert!(matches!(
            inertia_fault(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]]),
            Some(InertiaFault::Triangle(_))
        ));
        assert!(matches!(
            inertia_fault(&[[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
            Some(InertiaFault::NotSymmetric)
        ));
        assert!(matches!(
            inertia_fault(&[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
            Some(InertiaFault::NotPositive(_))
        ));
    }
}
