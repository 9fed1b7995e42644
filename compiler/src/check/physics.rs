//! Physical admissibility of values known at compile time.

use super::value::Mat3;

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
