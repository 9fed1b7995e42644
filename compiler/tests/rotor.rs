//! The rotor-bearing elements against independent references: symbolic Jacobians against
//! central differences at displaced and spinning states, Timoshenko cantilever statics, rigid
//! motion without elastic force, lumped shaft totals, the cantilever's first bending frequency
//! and the SDOF loop's poles from the Jacobian, the bearing laws' slopes, and the unbalance
//! response of a rigid rotor on bushings. Reference values computed once in Python live in
//! `tests/reference/` (scripts beside them); closed forms are derived here.

#![allow(
    clippy::needless_range_loop,
    reason = "matrix formulas read best with explicit indices"
)]

use mbd_runtime::contract::description::{Attachment, BodyPart, BodyUnknowns, UnknownOf};
use mbd_runtime::{DenseLu, LinearSolver};
use std::f64::consts::PI;

use mbd_runtime::{Integrator, Model, Options, Solution, check_jacobian};

/// A model interpreted from its tapes.
type Interpreter = mbd_runtime::Assembled<mbd_compiler::interp::Tapes>;

fn checked(name: &str, text: &str) -> mbd_compiler::CheckedModel {
    mbd_compiler::check_source(&mbd_compiler::Source::new(name, text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)))
}

fn interpreter(text: &str) -> Interpreter {
    let i =
        mbd_compiler::interpretable(&checked("test.mbd", text)).unwrap_or_else(|e| panic!("{e}"));
    mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}"))
}

fn reference_model(name: &str) -> String {
    let path = format!(
        "{}/../generated/models/{name}.mbd",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// `key = value` of `[section]` (or of the `index`-th `[[section]]`) in a reference file.
fn reference_value(file: &str, section: &str, index: usize, key: &str) -> f64 {
    let path = format!("{}/../tests/reference/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let (mut current, mut seen) = (String::new(), 0usize);
    for line in text
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
    {
        if let Some(s) = line.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) {
            seen = if s == current { seen + 1 } else { 0 };
            current = s.to_string();
        } else if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            current = s.to_string();
            seen = 0;
        } else if current == section
            && seen == index
            && let Some((k, v)) = line.split_once('=')
            && k.trim() == key
        {
            return v.trim().parse().unwrap_or_else(|e| panic!("{key}: {e}"));
        }
    }
    panic!("{file}: no `{key}` in [{section}] #{index}")
}

/// A typical magnitude of each unknown, from what it belongs to: positions 5e-5 m, quaternion
/// parts 5e-5 (so a bearing's gap stays well inside the pump's 0.5 mm air gap), loop states
/// and control signals 1e-5, velocities and multipliers 1 (the residual is at most quadratic in them, so central
/// differences are exact in them for any step, and a large step keeps their round-off small).
fn scales(m: &dyn Model) -> Vec<f64> {
    let description = m.description().expect("an interpreted model is described");
    let unknowns = description.unknowns.iter();
    unknowns
        .map(|u| match u.of {
            UnknownOf::Multiplier { .. } => 1.0,
            UnknownOf::Body { part, .. } => match part {
                BodyPart::Position | BodyPart::Orientation => 5e-5,
                BodyPart::Velocity | BodyPart::Rate => 1.0,
            },
            UnknownOf::BearingState { .. }
            | UnknownOf::BearingControl { .. }
            | UnknownOf::BearingHold { .. }
            | UnknownOf::BearingCoil { .. } => 1e-5,
            UnknownOf::RaceSpeed { .. } => 1.0,
        })
        .collect()
}

/// Whether each unknown is a component of a body's quaternion.
fn quaternions(m: &dyn Model) -> Vec<bool> {
    let description = m.description().expect("an interpreted model is described");
    let unknowns = description.unknowns.iter();
    unknowns
        .map(|u| {
            matches!(
                u.of,
                UnknownOf::Body {
                    part: BodyPart::Orientation,
                    ..
                }
            )
        })
        .collect()
}

/// Every rotor-bearing element at once, between tilted, moving bodies and a moving frame: an
/// explicit hollow and an explicit-section beam, a mount with rotational terms, a linear bearing
/// with sensor and amplifier lags (a param time constant), a nonlinear one with a static
/// current, an unbalance about a tilted axis, a force that reads a bearing's force.
const ELEMENTS: &str = "model elements
param Ts = 1e-4
frame base { orientation = rot_z(0.3 * t), origin = [0, 0.01 * sin(t), 0] }
material steel { E = 2.1e11, nu = 0.3, rho = 7850 }
body a { mass = 2, inertia = [[0.1, 0.01, 0], [0.01, 0.2, 0], [0, 0, 0.3]], orientation = rot_x(0.4), angular_velocity = [3, 0, 1] }
body b { mass = 1, inertia = diag(0.02, 0.03, 0.04), position = [0.3, 0.05, 0], velocity = [0, 0.1, 0] }
body c { mass = 3, inertia = diag(0.05, 0.04, 0.03), position = [0, 0, 0.4], orientation = rot_y(0.2) }
beam ab(a @ [0.05, 0, 0], b @ [-0.05, 0, 0]) { material = steel, diameter = 0.02, inner_diameter = 0.01, damping = 1e-4 }
beam bc(b, c @ [0.1, 0, 0]) { material = steel, area = 3e-4, Iy = 2e-8, Iz = 3e-8, J = 4e-8, shear_factor = 0.8 }
mount m1 = bushing(c @ [0, 0.1, 0], base @ [0, 0.1, 0.4]) {
  stiffness = [1e5, 2e5, 3e5], damping = [10, 20, 30]
  rot_stiffness = [100, 200, 300], rot_damping = [1, 2, 3]
}
bearing lin = magnetic(a @ [0.02, 0, 0], base, axis = [0, 1, 1]) {
  sensor = 3.33e4/(1 + Ts*s), controller = 0.25 + 5/(1 + 1.6*s) + 0.001*s/(1 + 0.0016*s)
  amplifier = 4/(1 + 2e-4*s), ki = 133, kx = 8.9e5
}
bearing non = magnetic(c, base @ [0, 0, 0.4], axis = [1, 0, 0]) {
  sensor = 3.33e4, controller = 0.25 + 0.001*s/(1 + 0.0016*s), amplifier = 4
  mu0_a_n2 = 9.9e-6, bias_current = 3.3, air_gap = 5e-4, static_current = 0.2
}
unbalance u on a @ [0, 0.01, 0] { amount = 1e-3, phase = 0.7, axis = [1, 0.2, 0] }
force reaction on b = [0, 0, 0.01 * force(lin)]
output g = gap(lin)
output i = current(non)
output f = force(non)
";

/// Touchdown bearings of every kind, each in contact at the initial state (the displaced
/// states of the test stay in contact: penetrations of 3e-5 to 7e-5 m against displacements
/// of up to 5e-5 m), on a stator that moves with a moving base, the rotor spinning.
const CONTACTS: &str = "model contacts
frame base { orientation = rot_z(0.3 * t), origin = [0, 0.01 * sin(t), 0] }
body r {
  mass = 2, inertia = diag(0.02, 0.01, 0.01)
  position = [2e-4, 8e-5, -6e-5], velocity = [0.01, 0.1, -0.05], angular_velocity = [300, 1, 0]
}
body st { mass = 5, inertia = diag(0.1, 0.12, 0.14), orientation = rot_y(0.1) }
mount m = bushing(st, base) { stiffness = [1e5, 1e5, 1e5], rot_stiffness = [1e3, 1e3, 1e3] }
touchdown ring = annular(r, st, axis = [1, 0, 0]) {
  clearance = 3e-5, stiffness = 1e9, restitution = 0.9, impact_speed = 1
  friction = 0.2, radius = 0.02, slip_speed = 0.5, race_inertia = 1e-4, race_drag = 1e-5
}
touchdown faces = axial(r @ [0.1, 0, 0], st @ [0.1, 0, 0], axis = [1, 0, 0]) {
  clearance = 1e-4, stiffness = 1e9, exponent = 1.2, friction = 0.1, radius = 0.03, slip_speed = 0.5
}
touchdown stop = radial(r @ [-0.1, 0, 0], st @ [-0.1, 0, 0], axis = [0, 1, 0]) {
  clearance = 2e-5, stiffness = 1e8, exponent = 1, restitution = 0.8, impact_speed = 1
}
";

/// Bearings with every fault and limit between tilted, moving bodies and a moving frame, at
/// the test's times 0.3 s (before the faults) and 1.3 s (after them): `lin` (lags, a static
/// current of 1 A) beyond its limit of 0.5 A, with a power loss decaying at 0.5 s and a
/// sensor failure; `free` (gains) inside its limit of 1 A with a power loss at once (τ = 0);
/// `non` (nonlinear, I₀ = 3.3 A, i₀ = 1 A) with its +axis coil at 2.3 A inside the limit of
/// 3.4 A and the other at 4.3 A beyond it, a power loss decaying at 0.3 s and a sensor
/// failure; `volt`, `non` with a voltage limit, its coils' currents unknowns (its −axis coil
/// commanded 0.9 A below its current: 108 V asked of its limit of 50 V, the other within it),
/// and `free` with one, within it. (The amplifiers' lags 4/(1 + 2e-4 s) read their states,
/// displaced by up to 1e-5, as currents of up to 0.2 A, 24 V of `volt`'s current loop,
/// which the margins exceed.) A force and outputs read them.
const FAULTS: &str = "model faults
frame base { orientation = rot_z(0.3 * t), origin = [0, 0.01 * sin(t), 0] }
param t_power = 1
body a { mass = 2, inertia = [[0.1, 0.01, 0], [0.01, 0.2, 0], [0, 0, 0.3]], orientation = rot_x(0.4), angular_velocity = [3, 0, 1] }
body c { mass = 3, inertia = diag(0.05, 0.04, 0.03), position = [0, 0, 0.4], orientation = rot_y(0.2) }
bearing lin = magnetic(a @ [0.02, 0, 0], base, axis = [0, 1, 1]) {
  sensor = 3.33e4/(1 + 1e-4*s), controller = 0.25 + 5/(1 + 1.6*s) + 0.001*s/(1 + 0.0016*s)
  amplifier = 4/(1 + 2e-4*s), ki = 133, kx = 8.9e5, static_current = 1
  max_current = 0.5, power_loss = t_power, coil_time_constant = 0.5, sensor_failure = 0.8
}
bearing free = magnetic(a, base, axis = [1, 0, 0]) {
  sensor = 3.33e4, controller = 0.25 + 0.001*s/(1 + 0.0016*s), amplifier = 4
  ki = 133, kx = 8.9e5, static_current = 0.2, max_current = 1, power_loss = t_power
  max_voltage = 1, coil_inductance = 0.02, coil_resistance = 2, current_bandwidth = 6000
}
bearing non = magnetic(c, base @ [0, 0, 0.4], axis = [1, 0, 0]) {
  sensor = 3.33e4, controller = 0.25 + 0.001*s/(1 + 0.0016*s), amplifier = 4/(1 + 2e-4*s)
  mu0_a_n2 = 9.9e-6, bias_current = 3.3, air_gap = 5e-4, static_current = 1
  max_current = 3.4, power_loss = t_power, coil_time_constant = 0.3, sensor_failure = 0.8
}
bearing volt = magnetic(c @ [0, 0.1, 0], base @ [0, 0.1, 0.4], axis = [0, 1, 0]) {
  sensor = 3.33e4, controller = 0.25 + 0.001*s/(1 + 0.0016*s), amplifier = 4/(1 + 2e-4*s)
  mu0_a_n2 = 9.9e-6, bias_current = 3.3, air_gap = 5e-4, static_current = 1
  max_current = 3.4, power_loss = t_power, coil_time_constant = 0.3
  max_voltage = 50, coil_inductance = 0.02, coil_resistance = 2, current_bandwidth = 6000
}
force reaction on c = [0, 0, 0.01 * force(lin)]
output i = current(non)
output f = force(non)
output iv = current(volt)
output fv = force(volt)
";

#[test]
fn rotor_element_jacobians_equal_central_differences_at_displaced_spinning_states() {
    let models = [
        ("elements", ELEMENTS.to_string()),
        ("faults", FAULTS.to_string()),
        ("contacts", CONTACTS.to_string()),
        ("sdof_amb", reference_model("sdof_amb")),
        (
            "rotating_cantilever",
            reference_model("rotating_cantilever"),
        ),
        ("maglev_pump", reference_model("maglev_pump")),
    ];
    for (name, text) in &models {
        let m = interpreter(text);
        let n = m.n_unknowns();
        let (y0, _) = m.initial(0.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        let scale = scales(&m);
        let mut rng = mbd_runtime::Lcg(11);
        for trial in 0..2 {
            // Displaced by up to a scale, moving at up to 10 scales per second (velocities: up
            // to 1 m/s and 1/s on top of the initial spin).
            let y: Vec<f64> = (0..n).map(|i| y0[i] + scale[i] * rng.next()).collect();
            let yp: Vec<f64> = (0..n).map(|i| scale[i] * 10.0 * rng.next()).collect();
            // Steps of 3e-3 scales; quaternion components 1e-5 (and check_jacobian's second
            // step, 3e-4): an elastic element's force does not change along λ itself, so
            // near λ = (1, 0, 0, 0) the λ0 column is small and needs the larger step to rise
            // above its rows' round-off.
            let names = m.unknown_names();
            let h: Vec<f64> = scale
                .iter()
                .zip(quaternions(&m))
                .map(|(s, quaternion)| if quaternion { 1e-5 } else { 3e-3 * s })
                .collect();
            let t = 0.3 + trial as f64;
            if *name == "contacts" {
                // Every contact of the three bearings pushes: the check covers the laws.
                let mut out = vec![0.0; m.n_outputs()];
                m.outputs(t, &y, &yp, &mut out);
                let names = m.output_names();
                for (column, value) in names.iter().zip(&out) {
                    if column.ends_with(".normal_force") {
                        assert!(*value > 0.0, "{column} = {value} at trial {trial}");
                    }
                }
            }
            if *name == "faults" {
                // Before the faults at 0.3 s, after them at 1.3 s; `lin` and the −axis coils
                // of `non` and `volt` beyond their current limits, `volt`'s −axis coil beyond
                // its voltage limit, every other limit kept.
                let mut roots = vec![0.0; m.n_roots()];
                m.roots(t, &y, &yp, &mut roots);
                let after = trial == 1;
                for (root, value) in m.root_names().iter().zip(&roots) {
                    let positive = match root.as_str() {
                        "lin.power_loss" | "lin.sensor_failure" | "free.power_loss"
                        | "non.power_loss" | "non.sensor_failure" | "volt.power_loss" => after,
                        // After the power loss (every bearing's) the kinks are 1.
                        "lin.saturation+" | "non.saturation-" | "volt.saturation-"
                        | "volt.voltage_down-" => after,
                        _ => true,
                    };
                    assert_eq!(*value > 0.0, positive, "{root} = {value} at {t}");
                }
            }
            let check = check_jacobian(&m, t, &y, &yp, 40.0, &h, 1e-9);
            assert!(
                check.missing.is_empty(),
                "{name}: entries missing from the pattern: {:?}",
                &check.missing[..check.missing.len().min(5)]
            );
            eprintln!("{name}: Jacobian vs central differences {:e}", check.error);
            assert!(
                check.error <= 1e-6,
                "{name}: Jacobian vs differences {:e} at row {} column {}",
                check.error,
                names[check.at.0],
                names[check.at.1]
            );
            // The check has teeth where its round-off discount is largest: the quaternion
            // columns of stiffly connected bodies (their rows sum large elastic terms). An
            // error of 1e-5 planted in such a column's largest entry is found.
            if *name == "faults" {
                // And in the rows of a hold and of the coils, where the power loss is (after
                // it: their rows are ḣ = 0, di/dt = 0, but before it, h − i_c, di/dt the
                // current loop's): an error of 1e-5 in the largest entry of each, planted, is
                // found. (In `non.hold`'s row, h − i_c of the nonlinear law's pair, the
                // largest entry is one of the command's, among others as large, and the row's
                // round-off discount leaves a planted 1e-5 at 4.8e-7.)
                let mut values = vec![0.0; m.pattern().nnz()];
                m.jacobian(t, &y, &yp, 40.0, &mut values);
                for unknown in ["lin.hold", "volt.coil+", "volt.coil-", "free.coil"] {
                    let row = names
                        .iter()
                        .position(|n| n == unknown)
                        .expect("a hold or a coil");
                    let entry = (0..m.pattern().nnz())
                        .filter(|&k| m.pattern().row_idx()[k] == row)
                        .max_by(|&a, &b| values[a].abs().total_cmp(&values[b].abs()))
                        .expect("the hold's row has entries");
                    let skewed = Skewed {
                        inner: &m,
                        entry,
                        factor: 1.0 + 1e-5,
                    };
                    let found = check_jacobian(&skewed, t, &y, &yp, 40.0, &h, 1e-9).error;
                    assert!(
                        found > 5e-6,
                        "{name}: an error of 1e-5 in {unknown}'s row went unseen ({found:e})"
                    );
                }
            }
            if trial == 0 {
                let mut values = vec![0.0; m.pattern().nnz()];
                m.jacobian(t, &y, &yp, 40.0, &mut values);
                let description = m.description().expect("described");
                let l0 = description
                    .bodies
                    .iter()
                    .map(|b| b.unknowns.orientation().start);
                for col in l0.take(3) {
                    let entry = m
                        .pattern()
                        .col_range(col)
                        .max_by(|&a, &b| values[a].abs().total_cmp(&values[b].abs()))
                        .expect("a quaternion column has entries");
                    let skewed = Skewed {
                        inner: &m,
                        entry,
                        factor: 1.0 + 1e-5,
                    };
                    let found = check_jacobian(&skewed, t, &y, &yp, 40.0, &h, 1e-9).error;
                    assert!(
                        found > 5e-6,
                        "{name}: an error of 1e-5 in column {} went unseen ({found:e})",
                        names[col]
                    );
                }
            }
        }
    }
}

/// A model whose Jacobian has one entry scaled by `factor`: a planted error for the
/// finite-difference check to find.
struct Skewed<'a> {
    inner: &'a dyn Model,
    entry: usize,
    factor: f64,
}

impl Model for Skewed<'_> {
    fn n_unknowns(&self) -> usize {
        self.inner.n_unknowns()
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        self.inner.residual(t, y, yp, r)
    }
    fn pattern(&self) -> &mbd_runtime::CscPattern {
        self.inner.pattern()
    }
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        self.inner.jacobian(t, y, yp, cj, values);
        values[self.entry] *= self.factor;
    }
    fn differential(&self) -> &[bool] {
        self.inner.differential()
    }
    fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), mbd_runtime::ModelError> {
        self.inner.initial(t0)
    }
    fn n_outputs(&self) -> usize {
        self.inner.n_outputs()
    }
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.inner.outputs(t, y, yp, out)
    }
    fn unknown_names(&self) -> Vec<String> {
        self.inner.unknown_names()
    }
    fn output_names(&self) -> Vec<String> {
        self.inner.output_names()
    }
    fn param_names(&self) -> Vec<String> {
        self.inner.param_names()
    }
    fn description(&self) -> Option<&mbd_runtime::Description> {
        self.inner.description()
    }
    fn set_param(&mut self, name: &str, _: f64) -> Result<(), mbd_runtime::ParamError> {
        Err(mbd_runtime::ParamError::Unknown {
            name: name.to_string(),
            known: Vec::new(),
        })
    }
}

#[test]
fn reference_models_start_at_round_off() {
    for name in ["sdof_amb", "rotating_cantilever", "maglev_pump"] {
        let m = interpreter(&reference_model(name));
        let (y, yp) = m.initial(0.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut r = vec![0.0; y.len()];
        m.residual(0.0, &y, &yp, &mut r);
        let worst = r.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        assert!(worst < 1e-9, "{name}: |F(t0, y0, y0')| = {worst:e}");
    }
}

/// Each bearing's control signal u is an algebraic unknown right after its loop's states,
/// with the row u − y_c (coefficient one on u, no rate): −∂F/∂d of a disturbance d added to
/// the controller's output is the unit vector of that row. It starts at the controller's
/// output (a PID's proportional path of the initial gap), and the current and the force, in
/// the bearing's kernel and in the outputs alike, follow u rather than the controller.
#[test]
fn a_bearings_control_signal_is_the_amplifiers_input() {
    // `lin` (lagging sensor and amplifier) and `non` (gains) of ELEMENTS, and the pump's
    // radial bearing with its PID, started off centre.
    let pump =
        reference_model("maglev_pump").replace("position = [0, 0, 0]", "position = [0, 2e-5, 0]");
    for (name, text) in [("elements", ELEMENTS.to_string()), ("maglev_pump", pump)] {
        let m = interpreter(&text);
        let d = m.description().expect("described").clone();
        let n = m.n_unknowns();
        let (y, yp) = m.initial(0.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (mut jy, mut jp) = (vec![0.0; m.pattern().nnz()], vec![0.0; m.pattern().nnz()]);
        assert!(m.jacobian_parts(0.0, &y, &yp, &mut jy, &mut jp));
        let p = m.pattern();
        let mut r0 = vec![0.0; n];
        m.residual(0.0, &y, &yp, &mut r0);
        for b in d.bearings.iter() {
            let u = b.control;
            assert_eq!(u, b.states[2].end, "{name}: {} after its states", b.name);
            assert_eq!(d.unknowns[u].name, format!("{}.control", b.name));
            assert!(!m.differential()[u], "{name}: {} is algebraic", b.name);
            // Row u: +1 on u, nothing on any rate; column u: no rate anywhere.
            for col in 0..n {
                for k in p.col_range(col) {
                    let row = p.row_idx()[k];
                    if row == u {
                        assert_eq!(jp[k], 0.0, "{name}: a rate in {}'s row", b.name);
                        if col == u {
                            assert_eq!(jy[k], 1.0, "{name}: {}'s coefficient", b.name);
                        }
                    }
                    if col == u {
                        assert_eq!(jp[k], 0.0, "{name}: {}'s rate read", b.name);
                    }
                }
            }
            // Consistent: u₀ is the controller's output at the initial gap, which for the
            // off-centre pump is the proportional path's, not zero.
            assert!(
                r0[u].abs() < 1e-12,
                "{name}: {} starts at {:e}",
                b.name,
                r0[u]
            );
            if name == "maglev_pump" && b.name == "amb_front_y" {
                assert!(y[u].abs() > 1e-3, "{name}: {} starts at {}", b.name, y[u]);
            }
        }
        // The outputs read u: a disturbance δ at `non`'s amplifier input changes its current
        // by A_a δ = 4δ and its force output by what the kernel's force on the rotor (c's
        // dynamic x row, the axis along base's x at t = 0) changes.
        if name == "elements" {
            let non = &d.bearings[d.bearing("non").expect("`non`").index()];
            let out = |y: &[f64]| {
                let mut o = vec![0.0; m.n_outputs()];
                m.outputs(0.0, y, &yp, &mut o);
                o
            };
            let delta = 1e-3;
            let mut moved = y.clone();
            moved[non.control] += delta;
            let (before, after) = (out(&y), out(&moved));
            assert!(((after[1] - before[1]) / (4.0 * delta) - 1.0).abs() < 1e-12);
            let mut r1 = vec![0.0; n];
            m.residual(0.0, &moved, &yp, &mut r1);
            let Attachment::Body(rotor) = non.rotor.on else {
                panic!("`non` acts on a body")
            };
            let vx = d[rotor].unknowns.velocity().start;
            let (df, dr) = (after[2] - before[2], r1[vx] - r0[vx]);
            assert!(df.abs() > 1e-3, "the force follows u: {df:e}");
            assert!(
                (dr + df).abs() < 1e-9 * df.abs(),
                "kernel {dr:e}, output {df:e}"
            );
            assert!((r1[non.control] - r0[non.control] - delta).abs() < 1e-15);
        }
    }
}

/// The static solution of F(t, y, 0) = 0 by Newton's method from the initial values.
fn static_solution(m: &Interpreter) -> Vec<f64> {
    let n = m.n_unknowns();
    let (mut y, _) = m.initial(0.0).unwrap_or_else(|e| panic!("{e}"));
    let yp = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut values = vec![0.0; m.pattern().nnz()];
    // Converged when the update is at round-off of the positions (a residual force at
    // round-off is ~1e-7 N here: stiffnesses of 1e9 N/m times 1e-16 m).
    for _ in 0..20 {
        m.residual(0.0, &y, &yp, &mut r);
        m.jacobian(0.0, &y, &yp, 0.0, &mut values);
        let mut lu = DenseLu::new(m.pattern());
        lu.factor(&values).expect("a regular static Jacobian");
        let mut dy = r.clone();
        lu.solve(&mut dy).expect("a regular static Jacobian");
        for i in 0..n {
            y[i] -= dy[i];
        }
        if dy.iter().all(|d| d.abs() < 1e-15) {
            m.residual(0.0, &y, &yp, &mut r);
            assert!(
                r.iter().all(|x| x.abs() < 1e-6),
                "a static residual above round-off"
            );
            return y;
        }
    }
    panic!("Newton did not converge");
}

/// The unknowns of node `k` of the model's first shaft.
fn node(m: &Interpreter, k: usize) -> BodyUnknowns {
    let description = m.description().expect("an interpreted model is described");
    let body = description.shafts[0].nodes[k].body;
    description[body].unknowns
}

/// A clamped steel bar (tests/reference/cantilever.toml [statics]) of `elements` Timoshenko
/// elements with a tip load.
fn cantilever(elements: usize, load: &str) -> String {
    format!(
        "model cantilever
gravity [0, 0, 0]
material steel {{ E = 2.1e11, G = 8.1e10, rho = 7850 }}
shaft bar {{ material = steel, section {{ length = 0.8, diameter = 0.05, elements = {elements} }} }}
joint root = fixed(ground, bar @ 0)
{load}
"
    )
}

#[test]
fn timoshenko_cantilever_statics_are_exact_for_any_number_of_elements() {
    // Closed forms (tests/reference/cantilever.toml, derived in cantilever.py): a tip load P
    // gives w = P L³/(3EI) + P L/(κGA) and the section rotation θ_y = −P L²/(2EI) (z up, so
    // the section turns about −y); an axial load N gives N L/(EA); a torque T gives T L/(GJ).
    let (e, g, d, l): (f64, f64, f64, f64) = (2.1e11, 8.1e10, 0.05, 0.8);
    let nu = e / (2.0 * g) - 1.0;
    let kappa = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu);
    let (area, i) = (PI * d * d / 4.0, PI * d.powi(4) / 64.0);
    let (p, axial, torque) = (1.0, 100.0, 1.0);
    let deflection = p * l.powi(3) / (3.0 * e * i) + p * l / (kappa * g * area);
    assert!(
        (deflection / p * 100.0
            / reference_value("cantilever.toml", "statics", 0, "tip_deflection")
            - 1.0)
            .abs()
            < 1e-12,
        "the closed form and the reference file agree"
    );
    let rotation = -p * l * l / (2.0 * e * i);
    let extension = axial * l / (e * area);
    let twist = torque * l / (g * 2.0 * i);
    for elements in [1, 2, 5, 12] {
        let m = interpreter(&cantilever(elements, "force tip on bar @ 0.8 = [0, 0, 1]"));
        let y = static_solution(&m);
        let tip = node(&m, elements);
        let w = y[tip.position().start + 2];
        // λ ≈ [1, θ/2]: the small rotation about y.
        let theta = 2.0 * y[tip.orientation().start + 2];
        assert!(
            (w / deflection - 1.0).abs() < 1e-7,
            "{elements} elements: tip deflection {w:e}, exact {deflection:e}"
        );
        assert!(
            (theta / rotation - 1.0).abs() < 1e-6,
            "{elements} elements: tip rotation {theta:e}, exact {rotation:e}"
        );
        let m = interpreter(&cantilever(
            elements,
            "force pull on bar @ 0.8 = [100, 0, 0]",
        ));
        let y = static_solution(&m);
        let dx = y[node(&m, elements).position().start] - l;
        assert!(
            (dx / extension - 1.0).abs() < 1e-7,
            "{elements} elements: extension {dx:e}, exact {extension:e}"
        );
        let m = interpreter(&cantilever(
            elements,
            "torque turn on bar @ 0.8 = [1, 0, 0]",
        ));
        let y = static_solution(&m);
        let phi = 2.0 * y[node(&m, elements).orientation().start + 1];
        assert!(
            (phi / twist - 1.0).abs() < 1e-6,
            "{elements} elements: twist {phi:e}, exact {twist:e}"
        );
    }
}

/// Two bodies at rest and their elastic links, and the same bodies without them.
const LINKED: &str = "model linked
gravity [0, 0, 0]
material steel { E = 2.1e11, G = 8.1e10, rho = 7850 }
body a { mass = 2, inertia = diag(0.1, 0.2, 0.3) }
body b { mass = 1, inertia = diag(0.02, 0.03, 0.04), position = [0.3, 0.05, 0.02], orientation = rot_z(0.3) }
beam ab(a @ [0.05, 0, 0], b @ [-0.05, 0, 0]) { material = steel, diameter = 0.02, damping = 1e-3 }
mount m = bushing(a @ [0, 0.1, 0], b @ [0, 0.1, 0]) { stiffness = [1e5, 2e5, 3e5], damping = [10, 20, 30], rot_stiffness = [100, 200, 300], rot_damping = [1, 2, 3] }
";
const UNLINKED: &str = "model linked
gravity [0, 0, 0]
body a { mass = 2, inertia = diag(0.1, 0.2, 0.3) }
body b { mass = 1, inertia = diag(0.02, 0.03, 0.04), position = [0.3, 0.05, 0.02], orientation = rot_z(0.3) }
";

/// q ⊗ p for unit quaternions [w, x, y, z].
fn quat_mul(q: [f64; 4], p: [f64; 4]) -> [f64; 4] {
    [
        q[0] * p[0] - q[1] * p[1] - q[2] * p[2] - q[3] * p[3],
        q[0] * p[1] + q[1] * p[0] + q[2] * p[3] - q[3] * p[2],
        q[0] * p[2] - q[1] * p[3] + q[2] * p[0] + q[3] * p[1],
        q[0] * p[3] + q[1] * p[2] - q[2] * p[1] + q[3] * p[0],
    ]
}

fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let r = quat_mul(
        quat_mul(q, [0.0, v[0], v[1], v[2]]),
        [q[0], -q[1], -q[2], -q[3]],
    );
    [r[1], r[2], r[3]]
}

#[test]
fn a_large_rigid_motion_of_beams_and_mounts_produces_no_force() {
    let (linked, bare) = (interpreter(LINKED), interpreter(UNLINKED));
    let n = bare.n_unknowns();
    assert_eq!(linked.n_unknowns(), n);
    let (y0, _) = bare.initial(0.0).unwrap_or_else(|e| panic!("{e}"));
    // Both bodies turned by 2.1 rad about [1, 2, 3], moved by [1, -2, 0.5], and moving as one
    // rigid body with velocity V and angular velocity Ω (global).
    let axis = [1.0, 2.0, 3.0].map(|c: f64| c / 14.0_f64.sqrt());
    let half = 1.05_f64;
    let turn = [
        half.cos(),
        half.sin() * axis[0],
        half.sin() * axis[1],
        half.sin() * axis[2],
    ];
    let (shift, v, omega) = ([1.0, -2.0, 0.5], [0.3, 0.1, -0.2], [2.0, -1.0, 3.0]);
    let mut y = y0.clone();
    for body in 0..2 {
        let q = 14 * body;
        let r = rotate(turn, [y0[q], y0[q + 1], y0[q + 2]]);
        let position = [0, 1, 2].map(|k| r[k] + shift[k]);
        let lambda = quat_mul(turn, [y0[q + 3], y0[q + 4], y0[q + 5], y0[q + 6]]);
        // ṙ = V + Ω × r, λ̇ = ½ [0, Ω] ⊗ λ (global angular velocity).
        let cross = [
            omega[1] * position[2] - omega[2] * position[1],
            omega[2] * position[0] - omega[0] * position[2],
            omega[0] * position[1] - omega[1] * position[0],
        ];
        let ldot = quat_mul([0.0, omega[0], omega[1], omega[2]], lambda).map(|c| 0.5 * c);
        y[q..q + 3].copy_from_slice(&position);
        y[q + 3..q + 7].copy_from_slice(&lambda);
        for k in 0..3 {
            y[q + 7 + k] = v[k] + cross[k];
        }
        y[q + 10..q + 14].copy_from_slice(&ldot);
    }
    let yp = vec![0.0; n];
    let (mut with, mut without) = (vec![0.0; n], vec![0.0; n]);
    linked.residual(0.0, &y, &yp, &mut with);
    bare.residual(0.0, &y, &yp, &mut without);
    // The elements' share of the residual: their forces. Their stiffness is ~1e7 N/m, so a
    // strain of round-off size gives ~1e-8 N.
    let worst = with
        .iter()
        .zip(&without)
        .fold(0.0_f64, |a, (p, q)| a.max((p - q).abs()));
    assert!(
        worst < 1e-6,
        "rigid motion gives element forces of {worst:e}"
    );
}

/// A shaft with hollow and solid sections and disks, for the lumping totals.
const OVERHUNG: &str = "model overhung
material steel { E = 2.1e11, G = 8.1e10, rho = 7850 }
shaft rotor {
  material = steel
  start = [0.1, 0.2, 0.3]
  axis = [0, 0, 1]
  section { length = 0.3, diameter = 0.04, elements = 6 }
  section { length = 0.1, diameter = 0.03, inner_diameter = 0.01, elements = 2 }
  disk wheel @ 0.4 { mass = 4, ip = 0.02, id = 0.011 }
  disk hub @ 0.1 { mass = 1, ip = 0.002, id = 0.0015 }
  spin = 100
}
";

#[test]
fn lumped_shaft_masses_and_inertias_add_up_to_the_shafts() {
    let model = checked("overhung.mbd", OVERHUNG);
    let dae = mbd_compiler::symbolic(&model).unwrap_or_else(|e| panic!("{e}"));
    let params = dae.defaults();
    let data = dae.data.eval(&params, 0.0);
    let body_kernel = dae
        .kernels
        .iter()
        .position(|k| k.name == "body")
        .expect("a body kernel");
    let nodes: Vec<[f64; 5]> = dae
        .instances
        .iter()
        .filter(|i| i.kernel.index() == body_kernel)
        .zip(&dae.bodies)
        .map(|(inst, body)| {
            let d = |k: usize| data[inst.data[k]];
            // mass, Jxx (polar: node x is the shaft axis), Jyy, Jzz, axial position (global z).
            [d(0), d(1), d(2), d(3), data[body.initial + 2] - 0.3]
        })
        .collect();
    assert_eq!(nodes.len(), 9);
    // Sections: (length, outer, inner, elements); element mass ρ A L_e.
    let rho = 7850.0;
    let sections = [(0.3, 0.04, 0.0, 6), (0.1, 0.03, 0.01, 2)];
    let (mut mass, mut polar, mut own_diametral, mut lumping) = (5.0, 0.022, 0.0125, 0.0);
    for (length, d, di, n) in sections {
        let m = rho * PI * (d * d - di * di) / 4.0 * length;
        mass += m;
        polar += m * (d * d + di * di) / 8.0;
        let le = length / n as f64;
        let me = m / n as f64;
        own_diametral += n as f64 * me * ((d * d + di * di) / 16.0 + le * le / 12.0);
        // Half of each element's mass at each end instead of spread along it: Σ m_e L_e²/4
        // more diametral inertia about any axis across the shaft.
        lumping += n as f64 * me * le * le / 4.0;
    }
    let sum = |f: &dyn Fn(&[f64; 5]) -> f64| nodes.iter().map(f).sum::<f64>();
    let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
    assert!(
        close(sum(&|n| n[0]), mass),
        "mass {} vs {mass}",
        sum(&|n| n[0])
    );
    assert!(
        close(sum(&|n| n[1]), polar),
        "polar {} vs {polar}",
        sum(&|n| n[1])
    );
    assert!(close(sum(&|n| n[2]), own_diametral));
    assert!(close(sum(&|n| n[3]), own_diametral));
    // About the shaft's start, across it: the continuous shaft's Σ ∫ (I_d' + x² dm) and the
    // disks' id + m x², against the nodes' I_d + m x².
    let mut exact = 0.0125 + 4.0 * 0.16 + 0.01;
    let mut x0 = 0.0;
    for (length, d, di, _) in sections {
        let a = PI * (d * d - di * di) / 4.0;
        let x1 = x0 + length;
        exact += rho * a * (length * (d * d + di * di) / 16.0 + (x1.powi(3) - x0.powi(3)) / 3.0);
        x0 = x1;
    }
    let lumped = sum(&|n| n[2] + n[0] * n[4] * n[4]);
    assert!(
        close(lumped, exact + lumping),
        "diametral about the start: lumped {lumped} vs exact {exact} + lumping {lumping}"
    );
}

#[test]
fn the_cantilevers_first_bending_frequency_from_its_jacobian() {
    // At rest (spin = 0) the clamped cantilever's lowest eigenvalue pair of the linearised DAE
    // is its first bending mode (twice, y and z). tests/reference/cantilever.toml: 7.0975 Hz
    // for the same lumping of 20 elements (an independent numpy model), 7.1091 Hz for the
    // continuous Timoshenko beam, 7.1099 Hz for Euler-Bernoulli; the paper's 7.1 Hz.
    let mut m = interpreter(&reference_model("rotating_cantilever"));
    m.set_param("spin", 0.0).expect("spin is a param");
    let (y, yp) = m.initial(0.0).unwrap_or_else(|e| panic!("{e}"));
    let lambda = mbd_runtime::linearise::eigenvalues(&m, 0.0, &y, &yp, 0.37, 1e4)
        .unwrap_or_else(|e| panic!("{e}"));
    let first = lambda
        .iter()
        .filter(|l| l.im > 1.0)
        .map(|l| l.norm() / (2.0 * PI))
        .fold(f64::INFINITY, f64::min);
    let lumped = reference_value("cantilever.toml", "rotating_cantilever", 0, "f1_lumped20");
    assert!(
        (first / lumped - 1.0).abs() < 1e-4,
        "first bending frequency {first} Hz vs the lumped reference {lumped} Hz"
    );
    assert!(
        (first / 7.1 - 1.0).abs() < 0.01,
        "{first} Hz is not within 1% of 7.1 Hz"
    );
}

#[test]
fn the_sdof_loops_poles_from_the_jacobian_are_the_characteristic_roots() {
    // tests/reference/sdof_amb_poles.csv: the roots of (m s² − k_x)(1 + T_i s)(1 + T_d s)
    // + k_i A_s A_a [K_p (1 + T_i s)(1 + T_d s) + K_i (1 + T_d s) + K_d s (1 + T_i s)].
    let m = interpreter(&reference_model("sdof_amb"));
    let (y, yp) = m.initial(0.0).unwrap_or_else(|e| panic!("{e}"));
    let lambda = mbd_runtime::linearise::eigenvalues(&m, 0.0, &y, &yp, 1.3, 1e5)
        .unwrap_or_else(|e| panic!("{e}"));
    let path = format!(
        "{}/../tests/reference/sdof_amb_poles.csv",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let roots: Vec<(f64, f64)> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("real"))
        .map(|l| {
            let mut f = l.split(',').map(|x| x.parse::<f64>().expect("a number"));
            (f.next().expect("real"), f.next().expect("imag"))
        })
        .collect();
    assert_eq!(lambda.len(), roots.len(), "finite poles {lambda:?}");
    for (re, im) in roots {
        let nearest = lambda
            .iter()
            .map(|l| ((l.re - re).powi(2) + (l.im - im).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 1e-8 * (re * re + im * im).sqrt(),
            "root {re} + {im}i is {nearest:e} from the nearest pole of {lambda:?}"
        );
    }
}

/// A rotor on a slide with one bearing axis of the nonlinear law and a pure gain `g` as the
/// whole loop, i_c = g x.
fn gain_bearing(g: f64, law: &str) -> String {
    format!(
        "model gain
const gap0 = 0.5e-3
const I0 = gap0 * 8.9e5 / 133
body rotor {{ mass = 50, inertia = diag(1, 1, 1) }}
joint slide = prismatic(ground, rotor, axis = [1, 0, 0])
bearing amb = magnetic(rotor, ground, axis = [1, 0, 0]) {{
  controller = {g}
  {law}mu0_a_n2 = 133 * gap0^2 / I0, bias_current = I0, air_gap = gap0, static_current = 0.05
}}
output f = force(amb)
"
    )
}

#[test]
fn the_bearing_laws_agree_at_the_centre_with_the_slopes_of_eq_11_and_12() {
    // With μ₀AN² = k_i δ₀²/I₀ and I₀ = δ₀ k_x/k_i (Eq. 11-12), Eq. 10 at x = 0, i_c = 0 gives
    // F = −k_i i₀, ∂F/∂x = μ₀AN²(I₀² + i₀²)/δ₀³ = k_x (1 + (i₀/I₀)²) and ∂F/∂i_c = −k_i.
    let (kx, ki, i0, gap0): (f64, f64, f64, f64) = (8.9e5, 133.0, 0.05, 0.5e-3);
    let bias = gap0 * kx / ki;
    let kx_exact = kx * (1.0 + (i0 / bias).powi(2));
    // The force at gap x with the loop's control signal at the gain's output, u = g x (the
    // current follows u, the amplifier's input).
    let force_at = |g: f64, law: &str, x: f64| {
        let m = interpreter(&gain_bearing(g, law));
        let (mut y, yp) = m.initial(0.0).unwrap_or_else(|e| panic!("{e}"));
        let control = m.description().expect("described").bearings[0].control;
        y[0] = x;
        y[control] = g * x;
        let mut out = vec![0.0; 1];
        m.outputs(0.0, &y, &yp, &mut out);
        out[0]
    };
    let h = 1e-7;
    for law in ["", "law = linear, "] {
        let f0 = force_at(0.0, law, 0.0);
        assert!(
            (f0 / (-ki * i0) - 1.0).abs() < 1e-12,
            "{law}: F(0, 0) = {f0}"
        );
        let slope_x = (force_at(0.0, law, h) - force_at(0.0, law, -h)) / (2.0 * h);
        let slope_xi = (force_at(1.0, law, h) - force_at(1.0, law, -h)) / (2.0 * h);
        assert!(
            (slope_x / kx_exact - 1.0).abs() < 1e-6,
            "{law}: dF/dx = {slope_x}, expected {kx_exact}"
        );
        // With i_c = x: dF/dx = k_x − k_i.
        assert!(
            ((slope_x - slope_xi) / ki - 1.0).abs() < 1e-5,
            "{law}: dF/di_c = {}, expected {}",
            slope_xi - slope_x,
            -ki
        );
    }
}

/// The rigid rotor of tests/reference/jeffcott.toml on two bushings, spun at `spin`.
fn jeffcott(spin: f64) -> String {
    format!(
        "model jeffcott
gravity [0, 0, 0]
body rotor {{ mass = 10, inertia = diag(0.05, 0.5, 0.5), angular_velocity = [{spin}, 0, 0] }}
mount left = bushing(rotor @ [-0.2, 0, 0], ground @ [-0.2, 0, 0]) {{ stiffness = [1e5, 1e5, 1e5], damping = [50, 50, 50] }}
mount right = bushing(rotor @ [0.2, 0, 0], ground @ [0.2, 0, 0]) {{ stiffness = [1e5, 1e5, 1e5], damping = [50, 50, 50] }}
unbalance u on rotor {{ amount = 1e-4, axis = [1, 0, 0] }}
output y = position(rotor).y
output z = position(rotor).z
"
    )
}

#[test]
fn a_rigid_rotor_on_bushings_whirls_with_the_analytic_unbalance_amplitude() {
    // r = m e Ω² / |2k − M Ω² + i 2c Ω| (cylindrical mode, derived in jeffcott.py).
    for (case, spin) in [(0, 100.0), (2, 200.0)] {
        let expected = reference_value("jeffcott.toml", "case", case, "radius");
        assert_eq!(reference_value("jeffcott.toml", "case", case, "spin"), spin);
        let m = interpreter(&jeffcott(spin));
        // The transient decays as exp(−ζ ω_n t), ζ ω_n = 2c/(2M) = 5 /s: 4 s leaves 2e-9.
        let times: Vec<f64> = (0..=4000).map(|k| k as f64 * 1e-3).collect();
        let mut integrator = Integrator::new(m, 0.0, Options::with_tolerances(1e-9, 1e-13))
            .unwrap_or_else(|e| panic!("{e}"));
        let mut solution = Solution::new();
        integrator
            .run(&times, &mut solution, None)
            .unwrap_or_else(|e| panic!("{e}"));
        let radius: Vec<f64> = solution
            .outputs
            .iter()
            .skip(3500)
            .map(|row| (row[0] * row[0] + row[1] * row[1]).sqrt())
            .collect();
        for r in radius {
            assert!(
                (r / expected - 1.0).abs() < 1e-4,
                "Ω = {spin}: whirl radius {r:e}, analytic {expected:e}"
            );
        }
    }
}

#[test]
fn a_param_that_zeroes_a_leading_denominator_coefficient_is_refused() {
    // The PID's denominator (1 + T_i s)(1 + T_d s) has the leading coefficient T_i T_d: with
    // T_d = 0 the controller's order would drop from 2, which its fixed states cannot follow.
    let mut m = interpreter(&reference_model("sdof_amb"));
    let err = m.set_param("Td", 0.0).expect_err("T_d = 0 is refused");
    let text = err.to_string();
    assert!(
        text.contains("bearing `amb` (line")
            && text.contains("the leading denominator coefficient of `controller` is 0"),
        "{text}"
    );
    // The model keeps its previous value and still runs.
    assert!(m.initial(0.0).is_ok());
    m.set_param("Td", 0.002).expect("another T_d is fine");
    assert!(m.initial(0.0).is_ok());
}
