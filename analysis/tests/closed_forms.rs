//! The modes of models with closed-form answers: each expected value is derived beside it.

mod common;

use mbd_analysis::{Complex, OperatingPoint, Reduction, Whirl, modes};
use mbd_runtime::Model;

/// A model from its text, interpreted.
fn model(text: &str) -> Box<dyn Model> {
    common::interpreted(text)
}

/// The modes of `m` at its params, with the operating point.
fn modes_of(m: &dyn Model) -> Vec<mbd_analysis::Mode> {
    let op = OperatingPoint::find(m).expect("operating point");
    let r = Reduction::new(&op).expect("reduced");
    modes(&op, &r).expect("modes")
}

/// The frequencies (rad/s) of the modes that are not free motions, ascending.
fn frequencies(modes: &[mbd_analysis::Mode]) -> Vec<f64> {
    modes
        .iter()
        .filter(|m| !m.free)
        .map(|m| m.frequency)
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

// A rigid rotor (m, I_p about its axis x, I_d across it) on two isotropic spring supports of
// stiffness k at x = ±a, without damping or gravity, spinning at Ω.
//
// - The cylindrical (bounce) mode: both supports move alike, m ω² = 2k, ω_c = √(2k/m) in either
//   plane and at any speed (a forward and a backward whirl of one frequency).
// - The axial mode: ω_a = √(2k/m) as well (the supports are isotropic springs).
// - The conical modes: the tilt θ = θ_y + i θ_z obeys I_d θ̈ − i I_p Ω θ̇ + k_θ θ = 0 with
//   k_θ = 2 k a², so θ = e^{iωt} gives I_d ω² − I_p Ω ω − k_θ = 0 and
//   ω = (I_p Ω ± √(I_p² Ω² + 4 I_d k_θ)) / (2 I_d): the root with + is the forward whirl, the
//   magnitude of the other the backward one. At Ω = 0 both are √(k_θ/I_d).
// - The spin angle is free (no torque about x): a double zero eigenvalue, marked free.
use common::RIGID_ROTOR;

#[test]
fn a_rigid_rotor_splits_its_conical_modes_by_its_gyroscopic_moment() {
    let (m, ip, id, k, a) = (10.0, 0.05, 0.1, 1e6, 0.2);
    let kt = 2.0 * k * a * a;
    for rpm in [0.0, 3000.0, 12000.0] {
        let omega = rpm * std::f64::consts::PI / 30.0;
        let mut model = model(RIGID_ROTOR);
        model.set_params(&[("speed", rpm)]).unwrap();
        let found = modes_of(&*model);
        let root = (ip * ip * omega * omega + 4.0 * id * kt).sqrt();
        let (forward, backward) = (
            (ip * omega + root) / (2.0 * id),
            (root - ip * omega) / (2.0 * id),
        );
        let bounce = (2.0 * k / m).sqrt();
        let mut expected = vec![bounce, bounce, bounce, forward, backward];
        expected.sort_by(f64::total_cmp);
        let got = frequencies(&found);
        assert_eq!(got.len(), 5, "at {rpm} rpm: {got:?}");
        for (g, e) in got.iter().zip(&expected) {
            assert!(
                close(*g, *e, 1e-9),
                "at {rpm} rpm: {got:?} against {expected:?}"
            );
        }
        // Undamped: every mode on the imaginary axis.
        for mode in found.iter().filter(|m| !m.free) {
            assert!(
                mode.eigenvalue.re.abs() < 1e-7 * mode.frequency,
                "{:?}",
                mode.eigenvalue
            );
        }
        // The free spin's double zero, split by round-off into a pair or two real roots.
        let free = found.iter().filter(|m| m.free).count();
        assert!((1..=2).contains(&free), "{free} free motions");
        if rpm > 0.0 {
            let whirl_of = |f: f64| {
                found
                    .iter()
                    .find(|m| close(m.frequency, f, 1e-9))
                    .map(|m| m.whirl)
            };
            assert_eq!(whirl_of(forward), Some(Whirl::Forward));
            assert_eq!(whirl_of(backward), Some(Whirl::Backward));
        }
    }
}

/// The paper's SDOF bearing (`generated/models/sdof_amb.mbd`, Table 1): m s² X = k_x X − k_i
/// I_c, I_c = A_a G_c(s) A_s X with G_c = K_p + K_i/(1 + T_i s) + K_d s/(1 + T_d s), so the
/// closed loop's poles are the roots of
/// (m s² − k_x)(1 + T_i s)(1 + T_d s) + k_i A_a A_s [K_p (1 + T_i s)(1 + T_d s) + K_i (1 + T_d s)
/// + K_d s (1 + T_i s)], a quartic: the state space has those four eigenvalues and no others.
#[test]
fn the_sdof_bearings_poles_are_its_closed_loops() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../generated/models/sdof_amb.mbd"
    ))
    .unwrap();
    let m = model(&text);
    let op = OperatingPoint::find(&*m).unwrap();
    let r = Reduction::new(&op).unwrap();
    assert_eq!(r.states(), 4);
    let found = modes(&op, &r).unwrap();
    let (mass, kx, ki, as_, aa) = (50.0, 8.9e5, 133.0, 3.33e4, 4.0);
    let (kp, kint, ti, kd, td) = (0.25, 5.0, 1.5915, 0.001, 0.0016);
    let g = ki * aa * as_;
    // Coefficients of s⁰..s⁴.
    let p1 = [1.0, ti + td, ti * td]; // (1 + T_i s)(1 + T_d s)
    let mut c = [0.0; 5];
    for (i, x) in p1.iter().enumerate() {
        c[i] += -kx * x;
        c[i + 2] += mass * x;
        c[i] += g * kp * x;
    }
    c[0] += g * kint;
    c[1] += g * kint * td;
    c[1] += g * kd;
    c[2] += g * kd * ti;
    let roots = polynomial_roots(&c);
    let mut poles: Vec<Complex> = Vec::new();
    for mode in &found {
        poles.push(mode.eigenvalue);
        if mode.eigenvalue.im > 0.0 {
            poles.push(mode.eigenvalue.conj());
        }
    }
    assert_eq!(poles.len(), 4, "{poles:?}");
    for root in &roots {
        let nearest = poles
            .iter()
            .map(|p| (p - root).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest <= 1e-9 * root.norm(),
            "root {root:?} not among {poles:?}"
        );
    }
}

/// The roots of Σ cᵢ sⁱ, by the eigenvalues of its companion matrix.
fn polynomial_roots(c: &[f64]) -> Vec<Complex> {
    let n = c.len() - 1;
    let lead = c[n];
    let companion = faer::Mat::<f64>::from_fn(n, n, |i, j| {
        if i == 0 {
            -c[n - 1 - j] / lead
        } else if i == j + 1 {
            1.0
        } else {
            0.0
        }
    });
    companion.eigenvalues().unwrap()
}

/// A Jeffcott rotor: a disk of mass m at the middle of a light shaft (ρ = 10 kg/m³: 3.1 g of
/// shaft against 10 kg of disk) simply supported at its ends (spherical joints), spinning at Ω,
/// without gravity or damping.
///
/// A central load P deflects a simply supported Timoshenko beam by P L³/(48 E I) (bending) plus
/// P L/(4 κ G A) (shear: each half carries P/2 over L/2), and mbd's beam elements have the
/// exact static stiffness of the Timoshenko cantilever for any number of elements, so the disk
/// sees k = 1/(L³/(48EI) + L/(4κGA)), with Cowper's κ = 6(1+ν)/(7+6ν) of a solid circle. The
/// disk does not tilt in the first mode (the shape is symmetric), so its gyroscopic moment
/// does not enter: ω₁ = √(k/m_eff) forward and backward, at any speed (a double eigenvalue, so
/// the two shapes found are any two independent orbits, not the forward and backward ones: the
/// whirl is not asserted), where m_eff adds the
/// shaft's mass m_s as it moves (Rayleigh's quotient with the static shape, exact to second
/// order in m_s/m, ~1e-7): four elements lump m_s/4 at the middle and at each quarter point,
/// which moves r = 11/16 of the middle in bending (y(x) ∝ x(3L² − 4x²)) and 1/2 in shear, so
/// r = (11/16)(1 − s) + s/2 with s the shear's share of the deflection, and
/// m_eff = m + (m_s/4)(1 + 2r²) ≈ m + 0.486 m_s. The nodes' rotary inertia adds its share too:
/// each element of mass m_e = m_s/4 and length L_e = L/4 gives half of
/// I_e = m_e (d²/16 + L_e²/12) to each end node, and the sections turn with the bending slope,
/// 3(1 − s) δ/L at the supports and 2.25(1 − s) δ/L at the quarter points (none in the middle),
/// so m_eff gains I_e (1 − s)²/L² (2 · 9/2 + 2 · 2.25²) = 19.125 I_e (1 − s)²/L². The two
/// corrections lower ω₁ by 7.4e-5 and 4.0e-6 of it; the model then agrees to 3e-6, which the
/// tolerance of 1e-5 takes (first order in the shaft's mass: what is left is of the order of
/// the shapes' difference under inertial and static loads). (A lighter shaft would do without the
/// correction but make the model stiff beyond double precision: its nodes' rotary inertia of
/// 1e-10 kg m² puts modes at 1e8 rad/s, and the eigenvalues' round-off ε‖A‖ at 1 rad/s.)
const JEFFCOTT: &str = "
model jeffcott
param speed = 0 { unit = \"rpm\" }
gravity [0, 0, 0]
material light { E = 2.1e11, G = 8.1e10, rho = 10 }
shaft rotor {
  material = light
  start    = [0, 0, 0]
  axis     = [1, 0, 0]
  section { length = 0.5, diameter = 0.02, elements = 2 }
  section { length = 0.5, diameter = 0.02, elements = 2 }
  disk wheel @ 0.5 { mass = 10, ip = 0.02, id = 0.01 }
  spin = speed * 2*pi/60
}
joint left = spherical(rotor @ 0, ground @ [0, 0, 0])
joint right = spherical(rotor @ 1, ground @ [1, 0, 0])
output wheel_y = position(wheel).y
";

#[test]
fn a_jeffcott_rotor_has_the_shafts_static_stiffness_over_the_disks_mass() {
    let (e, g, l, d, m): (f64, f64, f64, f64, f64) = (2.1e11, 8.1e10, 1.0, 0.02, 10.0);
    let nu = e / (2.0 * g) - 1.0;
    let kappa = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu);
    let (area, inertia) = (
        std::f64::consts::PI * d * d / 4.0,
        std::f64::consts::PI * d.powi(4) / 64.0,
    );
    let (bending, shear) = (
        l.powi(3) / (48.0 * e * inertia),
        l / (4.0 * kappa * g * area),
    );
    let k = 1.0 / (bending + shear);
    let share = shear / (bending + shear);
    let r = 11.0 / 16.0 * (1.0 - share) + share / 2.0;
    let m_shaft = 10.0 * area * l;
    let element_inertia = m_shaft / 4.0 * (d * d / 16.0 + (l / 4.0).powi(2) / 12.0);
    let rotary = 19.125 * element_inertia * (1.0 - share).powi(2) / (l * l);
    let omega = (k / (m + m_shaft / 4.0 * (1.0 + 2.0 * r * r) + rotary)).sqrt();
    for rpm in [0.0, 3000.0] {
        let mut model = model(JEFFCOTT);
        model.set_params(&[("speed", rpm)]).unwrap();
        let found = modes_of(&*model);
        let first: Vec<&mbd_analysis::Mode> = found
            .iter()
            .filter(|m| !m.free && m.frequency > 0.0)
            .take(2)
            .collect();
        for mode in &first {
            assert!(
                close(mode.frequency, omega, 1e-5),
                "at {rpm} rpm: {} against {omega}",
                mode.frequency
            );
        }
    }
}

/// The rigid rotor's state space from a force on it along y to its position y: at zero
/// frequency, G(0) = D − C A⁻¹ B = 1/(2k), the two supports in parallel (0.5 µm/N), at any
/// speed (gyroscopic moments need a tilt, which a force at the centre of mass does not cause).
#[test]
fn a_forces_static_gain_is_the_supports_compliance() {
    use faer::linalg::solvers::Solve;
    for rpm in [0.0, 6000.0] {
        let mut model = model(RIGID_ROTOR);
        model.set_params(&[("speed", rpm)]).unwrap();
        let op = OperatingPoint::find(&*model).unwrap();
        let r = Reduction::new(&op).unwrap();
        let body = mbd_runtime::contract::description::BodyId(0);
        let input = mbd_analysis::Input::Force {
            body,
            direction: [0.0, 1.0, 0.0],
            name: "force(rotor).y".into(),
        };
        let ss = mbd_analysis::StateSpace::new(&op, &r, &[input]).unwrap();
        assert_eq!(ss.outputs, ["y"]);
        // A is singular (the free spin's zero eigenvalues), so solve (A − εI) x = B with a
        // shift far below the supports' frequencies: the spin does not move y.
        let k = ss.a.nrows();
        let shifted = &ss.a - faer::Mat::<f64>::identity(k, k) * faer::Scale(1e-9);
        let x = shifted.partial_piv_lu().solve(&ss.b);
        let gain = ss.d[(0, 0)] - (&ss.c * &x)[(0, 0)];
        assert!(close(gain, 1.0 / 2e6, 1e-6), "at {rpm} rpm: {gain}");
    }
}

/// The SDOF bearing's sensitivity at its control input: with the plant m s² X = k_x X + F,
/// the force F = −k_i i_c, the current i_c = A_a u and the control signal u = G_c A_s X + d,
/// u = d − G_c A_s k_i A_a u/(m s² − k_x), so S = u/d = 1/(1 + L) with
/// L(s) = k_i A_a A_s G_c(s)/(m s² − k_x): the model's S against it at frequencies across the
/// loop's range, and the zone of its peak.
#[test]
fn the_sdof_loops_sensitivity_is_one_over_one_plus_its_loop_gain() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../generated/models/sdof_amb.mbd"
    ))
    .unwrap();
    let m = model(&text);
    let op = OperatingPoint::find(&*m).unwrap();
    let r = Reduction::new(&op).unwrap();
    let hz: Vec<f64> = (0..200).map(|i| 0.5 * 1.04f64.powi(i)).collect();
    let bearing = mbd_runtime::contract::description::BearingId(0);
    let s = mbd_analysis::sensitivity::sensitivity(&op, &r, bearing, &hz).unwrap();
    let (mass, kx, ki, as_, aa) = (50.0, 8.9e5, 133.0, 3.33e4, 4.0);
    let (kp, kint, ti, kd, td) = (0.25, 5.0, 1.5915, 0.001, 0.0016);
    let one = Complex::new(1.0, 0.0);
    let mut peak: f64 = 0.0;
    for (f, got) in hz.iter().zip(&s.values) {
        let w = Complex::new(0.0, std::f64::consts::TAU * f);
        let gc = one * kp + one * kint / (one + w * ti) + w * kd / (one + w * td);
        let loop_gain = gc * (ki * aa * as_) / (w * w * mass - one * kx);
        let expected = (one + loop_gain).inv();
        assert!(
            (got - expected).norm() < 1e-9 * expected.norm(),
            "{f} Hz: {got} against {expected}"
        );
        peak = peak.max(expected.norm());
    }
    assert!((s.peak.0 - peak).abs() < 1e-9 * peak);
    assert_eq!(s.zone, mbd_analysis::sensitivity::Zone::of(peak));
}
