//! The modes of a Campbell diagram's lines, whose vectors come from inverse iteration on the
//! Hessenberg form (`lowest_modes`), against the same modes from every Schur vector (`modes`),
//! on the pump (238 states, its casing's modes and its rotor's) and on the Friswell rotor at
//! rest, whose isotropic shaft has exactly double eigenvalues (the two planes), and spinning.
//!
//! The two take their eigenvalues from two runs of the QR iteration (without and with Schur
//! vectors), equal to round-off: ε‖H‖ on the balanced matrix, with ‖H‖ ~ 1e6 /s for these
//! models, is 1e-10 of |λ| ≥ 50 /s; checked to 1e-8 of |λ|. The vectors are both backward
//! stable, so that a shape's MAC against the other's is 1 to 1e-8 and its participation
//! shares and circularity agree to 1e-6, for a mode whose eigenvalue is apart from the others.
//! In a double eigenvalue's plane every vector is an eigenvector, and the two solvers pick
//! different ones: there only the eigenvalues and the sum of the shares over the pair are
//! compared (their projector's diagonal, the same for every basis of the plane).

mod common;

use mbd_analysis::{Mode, OperatingPoint, Reduction, Whirl, lowest_modes, modes};
use mbd_runtime::Model;

/// MAC(a, b) = |aᴴb|² / (|a|²|b|²).
fn mac(a: &[mbd_analysis::Complex], b: &[mbd_analysis::Complex]) -> f64 {
    let dot = a
        .iter()
        .zip(b)
        .fold(mbd_analysis::Complex::new(0.0, 0.0), |s, (x, y)| {
            s + x.conj() * y
        });
    let na: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let nb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    dot.norm_sqr() / (na * nb)
}

/// Checks the `count` lowest modes of `model` at its params both ways (module docs); returns
/// how many were in a double eigenvalue's plane.
fn compare(model: &dyn Model, count: usize) -> usize {
    let op = OperatingPoint::find(model).expect("operating point");
    let r = Reduction::new(&op).expect("reduced");
    let few = lowest_modes(&op, &r, count).expect("lowest modes");
    let oscillating: Vec<Mode> = modes(&op, &r)
        .expect("modes")
        .into_iter()
        .filter(|m| m.frequency > 0.0 && !m.free)
        .collect();
    let every = &oscillating[..count.min(oscillating.len())];
    assert_eq!(few.len(), every.len());
    let mut paired = 0;
    for (k, (a, b)) in few.iter().zip(every).enumerate() {
        let size = b.eigenvalue.norm();
        assert!(
            (a.eigenvalue - b.eigenvalue).norm() <= 1e-8 * size,
            "mode {k}: {} against {}",
            a.eigenvalue,
            b.eigenvalue
        );
        let double = oscillating
            .iter()
            .enumerate()
            .any(|(j, c)| j != k && (c.eigenvalue - b.eigenvalue).norm() <= 1e-6 * size);
        if double {
            paired += 1;
            continue;
        }
        let m = mac(&a.shape, &b.shape);
        assert!(m >= 1.0 - 1e-8, "mode {k} ({:.4} Hz): MAC {m}", b.hz());
        for p in 0..3 {
            assert!(
                (a.shares[p] - b.shares[p]).abs() <= 1e-6,
                "mode {k}: shares {:?} against {:?}",
                a.shares,
                b.shares
            );
        }
        // (A mode without lateral motion, Whirl::None, has a circularity of round-off.)
        assert!(
            b.whirl == Whirl::None || (a.circularity - b.circularity).abs() <= 1e-6,
            "mode {k} ({} /s): circularity {} against {}",
            b.eigenvalue,
            a.circularity,
            b.circularity
        );
        assert_eq!(a.whirl, b.whirl, "mode {k}");
        assert_eq!(a.dominant, b.dominant, "mode {k}");
    }
    // A double eigenvalue's pair: the sum of its shares.
    let mut k = 0;
    while k + 1 < every.len() {
        let (b0, b1) = (&every[k], &every[k + 1]);
        if (b0.eigenvalue - b1.eigenvalue).norm() <= 1e-6 * b0.eigenvalue.norm() {
            for p in 0..3 {
                let s = few[k].shares[p] + few[k + 1].shares[p];
                let t = b0.shares[p] + b1.shares[p];
                assert!((s - t).abs() <= 1e-6, "pair {k}: {s} against {t}");
            }
            k += 2;
        } else {
            k += 1;
        }
    }
    paired
}

#[test]
fn the_pumps_lines_are_its_modes_at_rest_and_at_speed() {
    for rpm in [0.0, 3000.0] {
        let mut m = common::pump_without_unbalances();
        m.set_params(&[("speed_rpm", rpm)]).unwrap();
        let paired = compare(&*m, 24);
        eprintln!("pump at {rpm} rpm: {paired} modes in double eigenvalues");
    }
}

#[test]
fn the_textbook_rotors_double_eigenvalues_at_rest_are_split_into_its_planes() {
    let text = include_str!("../../tests/rotors/friswell_5_9_1.mbd");
    for rpm in [0.0, 4000.0] {
        let mut m = common::interpreted(text);
        m.set_params(&[("speed", rpm)]).unwrap();
        let paired = compare(&*m, 12);
        eprintln!("Friswell rotor at {rpm} rpm: {paired} modes in double eigenvalues");
        if rpm == 0.0 {
            assert!(
                paired >= 6,
                "the isotropic rotor at rest has double eigenvalues"
            );
        } else {
            assert_eq!(paired, 0, "the spin splits every pair");
        }
    }
}
