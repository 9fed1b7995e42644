//! The maglev pump's linear modes against a time-domain run, and its closed loop's stability
//! and margins (issue 22's validation: "the modes of the fixed-deck model are those that the
//! time-domain study shows (the unbalance response's 50 Hz tone and the mounts' low modes),
//! and the closed loop is stable with the margins reported"). The 50 Hz tone is
//! `time_domain.rs`'s; here, the mounts' low modes and the margins.
//!
//! The model is `generated/models/maglev_pump.mbd` at its text's defaults (3000 rpm, the fixed
//! deck), interpreted, its unbalances off.
//!
//! # The casing's modes on its mounts, rung
//!
//! `mbd modes maglev_pump --speed 3000` lists six modes that the casing (120 kg on four rubber
//! mounts) dominates, at 8.24, 11.42, 15.69, 18.94, 23.25 and 27.47 Hz, with damping ratios
//! 0.052 to 0.177: its six motions as a rigid body on the mounts, coupled by the mounts' offset
//! below its centre of mass and by the rotor it carries on its bearings. They are checked in the
//! linear model first ([`CASING`]), then shown in a run: the pump starts at its operating point
//! with the casing knocked, its velocity v = (1, 1, 1)·1e-4 m/s and its angular velocity
//! ω = (1, 1, 1)·5e-4 rad/s in its own frame (rates λ̇ = ½ λ ⊗ (0, ω), so that λ·λ̇ = 0 stays),
//! every other unknown at the operating point and the rates consistent
//! ([`common::consistent_rates`]). A knock along every axis excites all six. The casing moves by
//! some 2e-6 m and 1e-5 rad and rings down; Radau IIA integrates it to 1 s.
//!
//! # The fit
//!
//! The casing's six coordinates (its position and the vector part of its quaternion, less their
//! operating-point values) are sampled every Δt = 2 ms from 0.05 s (the rotor's modes, which
//! decay at 100 /s and faster, are down to 1e-2 and less) to 1 s (where the fastest of the
//! casing's modes, at σ = −31 /s, is down to 1e-13). A linear system's free motion sampled
//! so, s_k = C Φ^k x₀ (Φ = e^{AΔt}, C the channels), is fitted by the eigensystem realisation
//! algorithm (Juang and Pappa 1985; Prony's method, `ring_down.rs`'s, is its one-channel case):
//! the block Hankel matrix H with L = 40 block rows, H_{l,j} = s_{l+j} = C Φ^l Φ^j x₀, is the
//! product of the observability matrix O = [C; C Φ; …; C Φ^{L−1}] and [x₀, Φ x₀, …], so that
//! its leading M left singular vectors U span O's columns, U = O T (M the number of exponents in
//! the signal). O without its first block row is O without its last times Φ, O↓ = O↑ Φ, so
//! U↓ = U↑ T⁻¹ Φ T, and the eigenvalues of
//!
//! ```text
//! Φ̂ = pinv(U↑) U↓      (U↑: U without its last block row, U↓: without its first)
//! ```
//!
//! are those of Φ, z = e^{λΔt}, and λ = ln z / Δt (unique while |Im λ| Δt < π: 250 Hz, above
//! every mode left in the window). The signal has 14 singular values above 1e-4 of the largest
//! (among the fitted exponents: the six casing pairs and the thrust bearing's 8.28 Hz mode,
//! −25.693 ± 52.019i against the linear −25.692 ± 52.013i /s), two more near 1e-5, then a floor
//! near 1e-6 (the integrator's error); M = 30 exponents fit it all, those beyond the signal
//! taking up the floor (with M = 14 and atol 1e-13 the 18.94 Hz mode's decay rate was off by
//! 1.3e-4, with 20 or 30 by some 3e-6). Each linear casing mode is then paired with the fitted
//! exponent nearest it, a different one for each.
//!
//! # What limits the agreement
//!
//! - The model's nonlinearity: the knock moves the gaps by micrometres against the air gap of
//!   0.5 mm, and the bearing's law (Eq. 10) changes a mode's frequency and decay at second
//!   order in that, about (δx/δ₀)² ≈ 1e-5; the mounts and the casing's rotations add
//!   (1e-5 rad)². A knock four times as hard left the 27.47 Hz mode's frequency off by 2.2e-5
//!   instead of 3.3e-6.
//! - The integrator: rtol 1e-9, positions to 1e-14 m, rates to 1e-12 (through RADAU5's
//!   mapping of the tolerances, `sensitivity_run.rs`): with 1e-13 the floor rose to 2e-6 and
//!   the decay rates were off by up to 4e-5; with a knock four times as weak (and 1e-13), by up
//!   to 7e-5.
//! - The fit adds the floor's effect, largest for the modes that decay fastest (the least
//!   samples above the floor).
//!
//! Measured: the frequencies agree to 3.9e-8 (8.24 Hz), 2.1e-8, 2.7e-7, 5.0e-7, 1.8e-6 and
//! 3.3e-6 (27.47 Hz), the decay rates to 5.0e-8, 9.0e-7, 4.3e-7, 6.9e-7, 1.9e-5 and 5.7e-6.
//! Asked: 1e-4 for the frequencies (the issue's 1e-3 for a ring-down, tightened to what this
//! measures with a margin) and 1e-3 for the decay rates (a margin of 50 over the worst). The run
//! takes 1599 steps, 1.2 s of the test's 2 s in a debug build.
//!
//! # Stability and margins
//!
//! At 3000 rpm every mode of the closed loop but the free spin decays, and `sensitivity` grades
//! each of the five loops: the four radial ones peak at 7.6 to 9.5 dB (ISO 14839-3 zone A) with
//! phase margins of 20° to 26°, the thrust bearing's at 13.6 dB near 10 Hz (zone C), as the
//! README reports. The margins are then checked against the model itself: each loop, with
//! magnetic bearings, holds up an unstable plant (the magnets' negative stiffness), so it has a
//! lower gain margin g_m < 1 at a phase crossover f_m, and with every other loop closed, the
//! closed loop of a gain g in that loop is 1 + g L = 0 at i 2π f_m for g = g_m exactly. So the
//! model with that loop's controller output scaled by g_m ([`Scaled`]: the row u − y_c becomes
//! u − g y_c − (1 − g) u₀, which keeps the operating point, u = y_c = u₀, and scales the loop's
//! linear gain) must have a pair of eigenvalues on the imaginary axis at ±i 2π f_m. The
//! margins are refined to 1e-9 of the frequency, so the eigenvalue must be there to about as
//! much: asked, |σ| < 1e-6 |λ| and |ω − 2π f_m| < 1e-6 · 2π f_m. Measured: |σ|/|λ| of 0.9e-10
//! to 4e-10 and the frequencies to 2.5e-10, at lower gain margins of 0.216 (front y, at
//! 8.006 Hz), 0.262 (front z, 8.935 Hz), 0.209 (back y, 8.153 Hz), 0.239 (back z, 8.943 Hz) and
//! 0.822 (the thrust bearing, 8.905 Hz: its loop may lose only 18 % of its gain). None of the
//! loops has an upper gain margin between 1 and 2000 Hz (its phase crosses −180° nowhere with
//! |L| < 1 there). The test takes 12 s in a debug build (six operating points, reductions and
//! modal analyses, five sensitivities over 400 frequencies).

mod common;

use mbd_analysis::sensitivity::{Zone, sensitivity};
use mbd_analysis::{Complex, Mode, OperatingPoint, Reduction, modes};
use mbd_runtime::contract::description::BearingId;
use mbd_runtime::{CoRotating, Integrator, Method, Model, Options, Solution, Tolerance};

/// The casing's modes as `mbd modes maglev_pump --speed 3000` lists them: frequency, Hz (to
/// the four decimals it prints), and damping ratio (to its five).
const CASING: [(f64, f64); 6] = [
    (8.2406, 0.05191),
    (11.4172, 0.08450),
    (15.6944, 0.10017),
    (18.9362, 0.12119),
    (23.2525, 0.15581),
    (27.4692, 0.17671),
];

/// The Hamilton product p ⊗ q.
fn quat_mul(p: [f64; 4], q: [f64; 4]) -> [f64; 4] {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// The eigensystem realisation algorithm (module docs): `order` exponents λ (1/s) of the
/// channels `s` (each sampled every `dt`), from their block Hankel matrix of `rows` block rows;
/// and its singular values, relative to the largest.
fn realisation(s: &[Vec<f64>], dt: f64, rows: usize, order: usize) -> (Vec<Complex>, Vec<f64>) {
    let c = s.len();
    let columns = s[0].len() - rows;
    let h = faer::Mat::<f64>::from_fn(rows * c, columns, |i, j| s[i % c][j + i / c]);
    let svd = h.svd().expect("an SVD of the Hankel matrix");
    let largest = svd.S()[0];
    let singular: Vec<f64> = (0..svd.S().dim()).map(|i| svd.S()[i] / largest).collect();
    let u = svd.U();
    let upper = faer::Mat::<f64>::from_fn((rows - 1) * c, order, |i, k| u[(i, k)]);
    let lower = faer::Mat::<f64>::from_fn((rows - 1) * c, order, |i, k| u[(i + c, k)]);
    let phi = upper.svd().expect("an SVD").pseudoinverse() * &lower;
    let z = phi.eigenvalues().expect("the eigenvalues of Φ");
    let exponents = z
        .iter()
        .map(|z| Complex::new(z.re, z.im).ln() / dt)
        .collect();
    (exponents, singular)
}

/// The pump's six casing modes on its mounts, knocked in a run, ring at the linear model's
/// frequencies (to 1e-4) and decay at its rates (to 1e-3); module docs.
#[test]
fn the_pumps_casing_rings_at_its_linear_modes_on_the_mounts() {
    // The linear side: the six modes the casing dominates, one of each pair.
    let op = OperatingPoint::find(common::pump_without_unbalances()).unwrap();
    let r = Reduction::new(&op).unwrap();
    let found = modes(&op, &r).unwrap();
    let casing: Vec<&Mode> = found
        .iter()
        .filter(|m| !m.free && &*m.dominant == "casing" && m.eigenvalue.im > 0.0)
        .collect();
    assert_eq!(casing.len(), 6, "the casing's modes");
    for (m, (hz, zeta)) in casing.iter().zip(CASING) {
        eprintln!(
            "linear: {:.6} Hz, ζ {:.7}, σ {:.5} /s, shares {:?}",
            m.hz(),
            m.damping_ratio,
            m.eigenvalue.re,
            m.shares
        );
        assert!((m.hz() - hz).abs() <= 5e-5, "{} Hz against {hz}", m.hz());
        assert!(
            (m.damping_ratio - zeta).abs() <= 5e-6,
            "ζ {}",
            m.damping_ratio
        );
    }
    // The knock.
    let d = op.model.description().unwrap();
    let body = d.bodies.iter().find(|b| &*b.name == "casing").unwrap();
    let unknowns = body.unknowns;
    let mut y = op.y.clone();
    for i in unknowns.velocity() {
        y[i] += 1e-4;
    }
    let lambda: [f64; 4] = y[unknowns.orientation()].try_into().unwrap();
    let rate = quat_mul(lambda, [0.0, 2.5e-4, 2.5e-4, 2.5e-4]);
    for (i, x) in unknowns.rates().zip(rate) {
        y[i] += x;
    }
    // The run, in the operating point's co-rotating unknowns (the same spins, from the initial
    // values).
    let model = CoRotating::described(common::pump_without_unbalances(), None).unwrap();
    assert_eq!(model.unknown_names(), op.model.unknown_names());
    let yp = common::consistent_rates(&model, 0.0, &y);
    let options = Options {
        method: Method::radau5(),
        atol: Tolerance::with_rates(&model, 1e-14, 1e-12),
        max_steps: 5_000_000,
        ..Options::with_tolerances(1e-9, 1e-14)
    };
    let (dt, start, end): (f64, f64, f64) = (2e-3, 0.05, 1.0);
    let times: Vec<f64> = (0..=((end - start) / dt).round() as usize)
        .map(|k| start + k as f64 * dt)
        .collect();
    let begun = std::time::Instant::now();
    let mut integrator = Integrator::with_initial_values(model, 0.0, &y, &yp, options).unwrap();
    let mut solution = Solution::new();
    integrator.run(&times, &mut solution, None).unwrap();
    eprintln!(
        "{end} s in {:.1} s, {} steps",
        begun.elapsed().as_secs_f64(),
        integrator.stats().steps
    );
    // The fit.
    let channels: Vec<Vec<f64>> = unknowns
        .position()
        .chain(unknowns.orientation().skip(1))
        .map(|i| solution.y.iter().map(|y| y[i] - op.y[i]).collect())
        .collect();
    let (fitted, singular) = realisation(&channels, dt, 40, 30);
    let shown: Vec<String> = singular[..20].iter().map(|s| format!("{s:.1e}")).collect();
    eprintln!("singular values: {}", shown.join(" "));
    let mut paired: Vec<Complex> = Vec::new();
    for m in &casing {
        let lambda = m.eigenvalue;
        let nearest = *fitted
            .iter()
            .min_by(|a, b| (**a - lambda).norm().total_cmp(&(**b - lambda).norm()))
            .unwrap();
        let df = (nearest.im - lambda.im) / lambda.im;
        let ds = (nearest.re - lambda.re) / lambda.re;
        eprintln!(
            "{:.4} Hz: run ω {:.6} σ {:.6} against ω {:.6} σ {:.6} (linear): {df:+.1e}, {ds:+.1e}",
            m.hz(),
            nearest.im,
            nearest.re,
            lambda.im,
            lambda.re
        );
        assert!(df.abs() < 1e-4, "{} Hz: frequency off by {df:e}", m.hz());
        assert!(ds.abs() < 1e-3, "{} Hz: decay rate off by {ds:e}", m.hz());
        assert!(!paired.contains(&nearest), "two modes took one exponent");
        paired.push(nearest);
    }
}

/// A model with one loop's linear gain scaled by `gain` (module docs): the row of its control
/// signal u, u − y_c, becomes u − g y_c − (1 − g) u₀ = g (u − y_c) + (1 − g)(u − u₀).
struct Scaled<M: Model> {
    inner: M,
    /// The row (and unknown) of the loop's control signal.
    row: usize,
    /// g.
    gain: f64,
    /// u₀, the control signal at the operating point.
    u0: f64,
    /// The pattern's entries in the row, and the one on the diagonal.
    entries: Vec<usize>,
    diagonal: usize,
}

impl<M: Model> Scaled<M> {
    fn new(inner: M, row: usize, gain: f64, u0: f64) -> Self {
        let p = inner.pattern();
        let entries: Vec<usize> = (0..p.nnz()).filter(|&k| p.row_idx()[k] == row).collect();
        let diagonal = p
            .col_range(row)
            .find(|&k| p.row_idx()[k] == row)
            .expect("the control signal's own entry");
        Scaled {
            inner,
            row,
            gain,
            u0,
            entries,
            diagonal,
        }
    }

    /// The row of `values` (∂/∂y, or ∂/∂y' with `rates`) scaled.
    fn scale(&self, values: &mut [f64], rates: bool) {
        for &k in &self.entries {
            values[k] *= self.gain;
        }
        if !rates {
            values[self.diagonal] += 1.0 - self.gain;
        }
    }
}

impl<M: Model> Model for Scaled<M> {
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        self.inner.residual(t, y, yp, r);
        let i = self.row;
        r[i] = self.gain * r[i] + (1.0 - self.gain) * (y[i] - self.u0);
    }
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        // The row has no rate (an algebraic unknown's), so ∂/∂y + cj ∂/∂y' scales as ∂/∂y.
        self.inner.jacobian(t, y, yp, cj, values);
        self.scale(values, false);
    }
    fn jacobian_parts(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        jy: &mut [f64],
        jp: &mut [f64],
    ) -> bool {
        if !self.inner.jacobian_parts(t, y, yp, jy, jp) {
            return false;
        }
        self.scale(jy, false);
        self.scale(jp, true);
        true
    }
    common::forward_all_but_equations!(inner);
}

/// The pump's closed loop at 3000 rpm is stable, `sensitivity` grades each loop as the README
/// reports, and each loop's lower gain margin is where the model with that loop's gain scaled
/// by it has a pair of eigenvalues on the imaginary axis at the margin's frequency (module
/// docs).
#[test]
fn the_pumps_closed_loop_is_stable_with_the_margins_sensitivity_reports() {
    let op = OperatingPoint::find(common::pump_without_unbalances()).unwrap();
    let r = Reduction::new(&op).unwrap();
    let found = modes(&op, &r).unwrap();
    let slowest = found
        .iter()
        .filter(|m| !m.free)
        .map(|m| m.eigenvalue.re)
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!("the slowest decaying mode: σ = {slowest:.4} /s");
    assert!(slowest < 0.0, "a mode grows: σ = {slowest}");
    let grid: Vec<f64> = (0..400)
        .map(|i| (i as f64 * 2000f64.ln() / 399.0).exp())
        .collect();
    let d = op.model.description().unwrap().clone();
    for (b, bearing) in d.bearings.iter().enumerate() {
        let s = sensitivity(&op, &r, BearingId(b as u32), &grid).unwrap();
        let db = 20.0 * s.peak.0.log10();
        let (phase, _) = s.phase_margin.expect("a phase margin");
        let (gain, at) = s.lower_gain_margin.expect("a lower gain margin");
        eprintln!(
            "{}: peak {db:.2} dB at {:.2} Hz (zone {}), phase margin {phase:.2}° , lower gain margin {gain:.4} at {at:.4} Hz, upper {:?}",
            s.bearing,
            s.peak.1,
            s.zone.name(),
            s.gain_margin
        );
        if &*bearing.name == "amb_axial" {
            assert_eq!(s.zone, Zone::C);
            assert!(
                (db - 13.6).abs() < 0.05 && (s.peak.1 - 10.0).abs() < 0.5,
                "{db} dB"
            );
        } else {
            assert_eq!(s.zone, Zone::A);
            assert!((7.55..9.55).contains(&db), "{db} dB");
            assert!((20.0..26.0).contains(&phase), "{phase}°");
        }
        assert!(gain < 1.0);
        // The loop scaled by its lower gain margin: on the edge of stability at f_m.
        let row = bearing.control;
        let scaled = Scaled::new(common::pump_without_unbalances(), row, gain, op.y[row]);
        let edge = OperatingPoint::find(scaled).unwrap();
        let moved = edge
            .y
            .iter()
            .zip(&op.y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            moved < 1e-9,
            "the scaled loop's operating point moved by {moved}"
        );
        let edge_r = Reduction::new(&edge).unwrap();
        let target = std::f64::consts::TAU * at;
        let nearest = modes(&edge, &edge_r)
            .unwrap()
            .into_iter()
            .filter(|m| !m.free)
            .min_by(|a, b| {
                (a.frequency - target)
                    .abs()
                    .total_cmp(&(b.frequency - target).abs())
            })
            .unwrap();
        let lambda = nearest.eigenvalue;
        let (ds, df) = (
            lambda.re / lambda.norm(),
            (nearest.frequency - target) / target,
        );
        eprintln!(
            "  gain × {gain:.4}: eigenvalue {:.6} {:+.6}i /s ({} dominant): σ/|λ| {ds:+.1e}, frequency {df:+.1e}",
            lambda.re, lambda.im, nearest.dominant
        );
        assert!(ds.abs() < 1e-6, "{}: σ/|λ| = {ds}", s.bearing);
        assert!(df.abs() < 1e-6, "{}: frequency off by {df}", s.bearing);
    }
}
