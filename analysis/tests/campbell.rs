//! Campbell diagrams of rotors with closed-form critical speeds and stability thresholds:
//! each expected value is derived beside it.

mod common;

use mbd_analysis::campbell::{Campbell, Settings, Speeds};
use mbd_analysis::{Error, SpeedParam, Whirl, campbell};
use mbd_runtime::Model;
use mbd_runtime::contract::description::SpinParam;

/// A model from its text, interpreted.
fn model(text: &str) -> Result<Box<dyn Model>, Error> {
    let source = mbd_compiler::Source::new("test.mbd", text);
    let checked = mbd_compiler::check_source(&source)
        .map_err(|f| Error::new(f.render(mbd_compiler::Style::Plain)))?;
    let i = mbd_compiler::interpretable(&checked).map_err(|e| Error::new(e.to_string()))?;
    let m =
        mbd_runtime::Assembled::new(i.layout, i.kernels).map_err(|e| Error::new(e.to_string()))?;
    Ok(Box::new(m))
}

/// The Campbell diagram of `text` over `speeds` with `lines` lines and `tolerance` rpm, its
/// speed set by its param `speed` in rpm.
fn sweep(text: &str, speeds: Speeds, lines: usize, tolerance: f64) -> Campbell {
    let probe = model(text).expect("the model builds");
    let description = probe.description().expect("described");
    // A rigid rotor's spin is no shaft's, which SpeedParam::find looks for.
    let speed = SpeedParam {
        name: "speed".into(),
        spin: SpinParam {
            param: description.param("speed").expect("a param `speed`"),
            slope: 1.0 / RPM,
            offset: 0.0,
        },
    };
    let settings = Settings {
        modes: lines,
        tolerance,
        ..Settings::new(speeds)
    };
    campbell(|| model(text), &speed, &settings).expect("the sweep")
}

/// A Jeffcott rotor: a disk of mass m_d at the middle of a shaft of length L on two
/// spherical joints (simply supported), the shaft of steel's stiffness but a thousandth of
/// its density, damped in its own frame (rotating, internal: the shaft's `damping` β, C = βK
/// on each element's deformation rate in the element's frame) and at the disk by a mount
/// of no stiffness (non-rotating, external damping c_e, ground-fixed axes).
///
/// The disk's lateral motion u = y + i z, inertial: the internal damper sees the velocity
/// in the rotating frame, u̇ − iΩu, so
///
/// ```text
/// m ü + (c_i + c_e) u̇ − i c_i Ω u + k u = 0,   u = e^{λt}:   m λ² + (c_i + c_e) λ − i c_i Ω + k = 0,
/// ```
///
/// with k the shaft's stiffness at the disk (Timoshenko, exact for the beam elements:
/// 1/k = L³/(48 EI) + L/(4 κ G A), Cowper's κ = 6(1 + ν)/(7 + 6ν) for the circle, G =
/// E/(2(1 + ν))) and c_i = β k (the massless shaft's damping is β times its stiffness, after
/// its end rotations are condensed: (1 + βs) K, condensed, is (1 + βs) K_condensed).
///
/// - Stability threshold: σ = 0 at λ = iω: the real part gives ω² = k/m = ω_n², the
///   imaginary part (c_i + c_e) ω = c_i Ω, so Ω_th = ω_n (1 + c_e/c_i), exactly, for the
///   forward whirl (ω > 0).
/// - Critical speeds at 1×, λ = σ ± iΩ (forward, backward): for the forward whirl the
///   imaginary part gives 2mσΩ + c_e Ω = 0, σ = −c_e/(2m), the real part −mΩ² + mσ² +
///   (c_i + c_e)σ + k = 0; for the backward whirl σ = −(2c_i + c_e)/(2m) and the same real
///   part. Both give Ω_c² = ω_n² − c_e (2c_i + c_e)/(4m²), exactly.
///
/// The lumped model's m is the disk's and the middle node's share of the shaft, m_d + ρAL/2.
/// What it has besides: the end nodes' tilt inertia J (the shaft's, ~2.8e-6 kg m² each, the
/// end slope 3u/L in the first mode), which lowers the first frequency by about
/// J(3/L)²/m = 7e-6 of itself, and with it both closed forms; by symmetry the disk does not
/// tilt in that mode, so its gyroscopic moment does not enter, nor does the shaft's axial or
/// torsional motion.
struct Jeffcott {
    /// E, ν, ρ, L, d, β, m_d, c_e/c_i.
    e: f64,
    nu: f64,
    rho: f64,
    length: f64,
    diameter: f64,
    beta: f64,
    disk: f64,
    ratio: f64,
}

const JEFFCOTT: Jeffcott = Jeffcott {
    e: 2.1e11,
    nu: 0.3,
    rho: 7.85,
    length: 0.6,
    diameter: 0.02,
    beta: 1e-4,
    disk: 10.0,
    ratio: 0.5,
};

impl Jeffcott {
    fn stiffness(&self) -> f64 {
        let pi = std::f64::consts::PI;
        let (l, d) = (self.length, self.diameter);
        let i = pi * d.powi(4) / 64.0;
        let a = pi * d * d / 4.0;
        let g = self.e / (2.0 * (1.0 + self.nu));
        let kappa = 6.0 * (1.0 + self.nu) / (7.0 + 6.0 * self.nu);
        1.0 / (l.powi(3) / (48.0 * self.e * i) + l / (4.0 * kappa * g * a))
    }

    fn mass(&self) -> f64 {
        let a = std::f64::consts::PI * self.diameter * self.diameter / 4.0;
        self.disk + self.rho * a * self.length / 2.0
    }

    fn internal(&self) -> f64 {
        self.beta * self.stiffness()
    }

    fn external(&self) -> f64 {
        self.ratio * self.internal()
    }

    fn text(&self) -> String {
        let (l, c) = (self.length, self.external());
        format!(
            "model jeffcott
param speed = 0 {{ unit = \"rpm\" }}
gravity [0, 0, 0]
material light {{ E = {e:e}, nu = {nu}, rho = {rho} }}
shaft rotor {{
  material = light
  section {{ length = {l}, diameter = {d}, elements = 2 }}
  disk wheel @ {half} {{ mass = {m}, ip = 0.05, id = 0.03 }}
  damping = {beta:e}
  spin = speed * 2*pi/60
}}
joint left = spherical(ground, rotor @ 0)
joint right = spherical(ground @ [{l}, 0, 0], rotor @ {l})
mount outside = bushing(wheel, ground @ [{half}, 0, 0]) {{ stiffness = [0, 0, 0], damping = [{c:e}, {c:e}, {c:e}] }}
output y = position(wheel).y
",
            e = self.e,
            nu = self.nu,
            rho = self.rho,
            d = self.diameter,
            half = l / 2.0,
            m = self.disk,
            beta = self.beta,
        )
    }
}

const RPM: f64 = 30.0 / std::f64::consts::PI;

#[test]
fn a_jeffcott_rotor_loses_stability_where_its_damping_says() {
    let j = JEFFCOTT;
    let (k, m, ci, ce) = (j.stiffness(), j.mass(), j.internal(), j.external());
    let omega_n = (k / m).sqrt();
    let threshold = omega_n * (1.0 + ce / ci) * RPM;
    let critical = (omega_n * omega_n - ce * (2.0 * ci + ce) / (4.0 * m * m)).sqrt() * RPM;
    // ω_n = 191.2 rad/s: the threshold at 2739 rpm, the critical speeds at 1826 rpm.
    let tolerance = 0.01;
    let c = sweep(
        &j.text(),
        Speeds::new(0.0, 4000.0, 41).unwrap(),
        4,
        tolerance,
    );
    // Bounds: the end nodes' tilt inertia (7e-6, above) and the bracket.
    let bound = |x: f64| 1e-5 * x + tolerance;
    let onsets: Vec<_> = c.thresholds.iter().filter(|t| t.onset).collect();
    assert_eq!(onsets.len(), 1, "{:?}", c.thresholds);
    let onset = onsets[0];
    assert!(
        (onset.rpm - threshold).abs() <= bound(threshold),
        "threshold {} rpm against {threshold}",
        onset.rpm
    );
    assert_eq!(onset.whirl, Whirl::Forward);
    assert!(onset.bracket[1] - onset.bracket[0] <= tolerance);
    // At the threshold the forward whirl's frequency is ω_n.
    assert!(
        (onset.hz * std::f64::consts::TAU - omega_n).abs() <= 1e-4 * omega_n,
        "{} Hz against {}",
        onset.hz,
        omega_n / std::f64::consts::TAU
    );
    let first: Vec<_> = c
        .criticals
        .iter()
        .filter(|x| x.rpm < 3000.0 && x.harmonic == 1.0)
        .collect();
    assert_eq!(first.len(), 2, "{:?}", c.criticals);
    let whirls: Vec<Whirl> = first.iter().map(|x| x.whirl).collect();
    assert!(
        whirls.contains(&Whirl::Forward) && whirls.contains(&Whirl::Backward),
        "{whirls:?}"
    );
    for x in &first {
        assert!(
            (x.rpm - critical).abs() <= bound(critical),
            "{:?} critical {} rpm against {critical}",
            x.whirl,
            x.rpm
        );
    }
    eprintln!(
        "Jeffcott: threshold {:.5} rpm (closed form {threshold:.5}), criticals {:.5} and {:.5} rpm (closed form {critical:.5}), {} refinements",
        onset.rpm, first[0].rpm, first[1].rpm, c.refinements
    );
}

// The rigid rotor of closed_forms.rs: m = 10 kg, I_p = 0.05, I_d = 0.1 kg m², supports of
// k = 1e6 N/m at ±a = ±0.2 m, undamped. Its conical whirls obey I_d ω² ∓ I_p Ω ω − k_θ = 0
// with k_θ = 2 k a² (forward with −, the magnitude of the backward root with +). A whirl
// meets the 1× line where ω = Ω: forward (I_d − I_p) Ω² = k_θ, Ω_c = √(k_θ/(I_d − I_p)) =
// 1264.9 rad/s = 12079 rpm (a root since I_d > I_p); backward Ω = √(k_θ/(I_d + I_p)) =
// 730.3 rad/s = 6974 rpm. The bounce and axial modes, √(2k/m) = 447.2 rad/s at any speed,
// meet it at 4270.4 rpm. Undamped, no mode's σ leaves round-off: no threshold.
use common::RIGID_ROTOR;

#[test]
fn a_rigid_rotors_forward_conical_whirl_meets_1x_where_its_inertia_says() {
    let (m, ip, id, k, a): (f64, f64, f64, f64, f64) = (10.0, 0.05, 0.1, 1e6, 0.2);
    let kt = 2.0 * k * a * a;
    let forward = (kt / (id - ip)).sqrt() * RPM;
    let backward = (kt / (id + ip)).sqrt() * RPM;
    let bounce = (2.0 * k / m).sqrt() * RPM;
    let tolerance = 0.01;
    let c = sweep(
        RIGID_ROTOR,
        Speeds::new(0.0, 15000.0, 31).unwrap(),
        5,
        tolerance,
    );
    assert!(c.thresholds.is_empty(), "{:?}", c.thresholds);
    let near = |rpm: f64| {
        c.criticals
            .iter()
            .filter(|x| (x.rpm - rpm).abs() < 50.0)
            .collect::<Vec<_>>()
    };
    let f = near(forward);
    assert_eq!(f.len(), 1, "{:?}", c.criticals);
    assert_eq!(f[0].whirl, Whirl::Forward);
    // Undamped and exact: only the bracket's width and round-off remain.
    assert!(
        (f[0].rpm - forward).abs() <= tolerance,
        "forward conical critical {} rpm against {forward}",
        f[0].rpm
    );
    let b = near(backward);
    assert_eq!(b.len(), 1, "{:?}", c.criticals);
    assert_eq!(b[0].whirl, Whirl::Backward);
    assert!(
        (b[0].rpm - backward).abs() <= tolerance,
        "{} against {backward}",
        b[0].rpm
    );
    // Three modes of one frequency (y, z and axial) meet 1× at the same speed.
    for x in near(bounce) {
        assert!(
            (x.rpm - bounce).abs() <= tolerance,
            "{} against {bounce}",
            x.rpm
        );
    }
    eprintln!(
        "rigid rotor: forward conical critical {:.6} rpm (closed form {forward:.6}), backward {:.6} ({backward:.6}), {} at the bounce frequency, {} refinements",
        f[0].rpm,
        b[0].rpm,
        near(bounce).len(),
        c.refinements
    );
}
