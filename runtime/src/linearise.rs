//! Linearisation of a model about a state: the eigenvalues of its DAE pencil, for modal
//! frequencies and closed-loop poles.
//!
//! Small motions δy = v e^{λt} about a solution of F(t, y, y') = 0 satisfy
//! (F_y + λ F_y') v = 0. With a shift σ that is no eigenvalue, (F_y + σ F_y')⁻¹ F_y' v =
//! v/(σ − λ), so the eigenvalues μ of T = (F_y + σ F_y')⁻¹ F_y' give λ = σ − 1/μ. The
//! pencil's infinite eigenvalues (the multipliers and constraints of an index-2 DAE) are the
//! μ = 0 of T. They are defective (index 2: Jordan blocks of size up to three), so round-off
//! of size ε moves their μ by about ε^(1/3) and they show up as spurious finite eigenvalues of
//! modulus ~1e5 to 1e10 times the model's scale; hence the caller's bound on |λ|, below which
//! the eigenvalues are reliable.
//!
//! A spinning body's quaternion turns with it, so in the model's own unknowns a spinning
//! rotor's state is no equilibrium and F_y turns with the spin angle: its pencil at one
//! instant is not the rotor's linearisation. [`eigenvalues`] therefore linearises a model
//! whose description has bodies spinning at y in co-rotating unknowns
//! ([`crate::CoRotating::described_at`]), in which an axisymmetric rotor's equations do not
//! depend on the spin angle: the pencil there,
//! (F_y T + F_y' Ṫ) + λ F_y' T (the change of unknowns y = T ỹ), has the rotor's whirl
//! frequencies, seen from the world. (For a rotor that is not axisymmetric the co-rotating
//! equations still depend on the angle, and the eigenvalues are those of the instant.)

use faer::Mat;
use faer::linalg::solvers::Solve;

pub use faer::c64 as Complex;

use crate::{Model, ModelError};

/// The eigenvalues λ with |λ| ≤ `bound` of the pencil F_y + λ F_y' of `m` at (t, y, y')
/// (module docs), sorted by imaginary part, then real part; in co-rotating unknowns when
/// bodies of the model's description spin at y. Dense: for models of up to a few thousand
/// unknowns.
pub fn eigenvalues<M: Model + ?Sized>(
    m: &M,
    t: f64,
    y: &[f64],
    yp: &[f64],
    shift: f64,
    bound: f64,
) -> Result<Vec<Complex>, ModelError> {
    let spins = m.description().is_some_and(|d| {
        d.bodies.iter().any(|b| {
            let (l, w) = (b.unknowns.orientation(), b.unknowns.rates());
            crate::Spin::from_initial(y, l.start, w.start).is_some()
        })
    });
    if spins {
        let co_rotating = crate::CoRotating::described_at(m, None, y)?;
        let (mut yt, mut ypt) = (y.to_vec(), yp.to_vec());
        co_rotating.inner_to_own(t, &mut yt, &mut ypt);
        return pencil_eigenvalues(&co_rotating, t, &yt, &ypt, shift, bound);
    }
    pencil_eigenvalues(m, t, y, yp, shift, bound)
}

/// The eigenvalues of the pencil of `m` as it is (no change of unknowns).
fn pencil_eigenvalues<M: Model + ?Sized>(
    m: &M,
    t: f64,
    y: &[f64],
    yp: &[f64],
    shift: f64,
    bound: f64,
) -> Result<Vec<Complex>, ModelError> {
    let n = m.n_unknowns();
    let dense = |cj: f64| {
        let mut values = vec![0.0; m.pattern().nnz()];
        m.jacobian(t, y, yp, cj, &mut values);
        let mut a = Mat::<f64>::zeros(n, n);
        for col in 0..n {
            for k in m.pattern().col_range(col) {
                a[(m.pattern().row_idx()[k], col)] = values[k];
            }
        }
        a
    };
    let fy = dense(0.0);
    let e = dense(1.0) - &fy;
    let shifted = &fy + &e * faer::Scale(shift);
    let singular = || {
        ModelError::new(format!(
            "the linearised model is singular at the shift {shift} (choose another)"
        ))
    };
    let t_matrix = shifted.partial_piv_lu().solve(&e);
    if t_matrix
        .col_iter()
        .flat_map(|c| c.iter())
        .any(|x| !x.is_finite())
    {
        return Err(singular());
    }
    let mu = t_matrix
        .eigenvalues()
        .map_err(|e| ModelError::new(format!("the eigenvalues did not converge: {e:?}")))?;
    let mut lambda: Vec<Complex> = mu
        .iter()
        .filter(|z| z.norm() > 0.0)
        .map(|z| Complex::new(shift, 0.0) - z.inv())
        .filter(|l| l.norm() <= bound)
        .collect();
    lambda.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    Ok(lambda)
}
