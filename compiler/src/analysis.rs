//! Analyses of a checked model that need no simulation: the equivalent stiffness and damping
//! of a magnetic bearing at a frequency (Eq. 14).
//!
//! The bearing's force for a harmonic gap x = X e^{iωt} (rotor against stator, along the
//! axis) is, linearised at x = 0, i_c = 0 (Eq. 11), F = k_x x − k_i i_c with
//! i_c = G_p G_c G_s x, so the restoring force −F = (k_b + iω c_b) x with
//!
//! ```text
//! k_b + iω c_b = k_i H(iω) − k_x,       H(s) = G_p(s) G_c(s) G_s(s).
//! ```
//!
//! For the paper's PID G_c = K_p + K_i/(1 + T_i s) + K_d s/(1 + T_d s) with pure gains A_s,
//! A_a this is Eq. 14: k_b = k_i A_s A_a (K_p + K_i/(1 + T_i²ω²) + K_d T_d ω²/(1 + T_d²ω²)) −
//! k_x and c_b = k_i A_s A_a (K_d/(1 + T_d²ω²) − K_i T_i/(1 + T_i²ω²)). For the nonlinear law
//! (Eq. 10) the slopes at the centre are k_i = μ₀AN² I₀/δ₀² and k_x = μ₀AN² (I₀² + i₀²)/δ₀³.

use std::fmt;

use crate::dag::{Dag, ExprId};
use crate::lower::LowerError;
use crate::lower::expr::{Env, Kinematics, Lowerer};
use crate::lower::rotor::{LawCoefs, bearing_coefs};
use crate::model::{CheckedModel, Marker};

/// A bearing's equivalent coefficients at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BearingCoefficients {
    /// Frequency, Hz.
    pub freq: f64,
    /// Equivalent stiffness k_b, N/m.
    pub stiffness: f64,
    /// Equivalent damping c_b, N s/m.
    pub damping: f64,
    /// The current stiffness k_i at the centre, N/A.
    pub ki: f64,
    /// The displacement stiffness k_x at the centre, N/m.
    pub kx: f64,
    /// The loop's gain H(iω) = G_p G_c G_s, A/m: (real, imaginary).
    pub loop_gain: (f64, f64),
}

/// Why the coefficients could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// No bearing of this name.
    UnknownBearing {
        /// The name asked for.
        name: String,
        /// The model's bearings.
        known: Vec<String>,
    },
    /// No param of this name.
    UnknownParam {
        /// The name.
        name: String,
        /// The model's params.
        known: Vec<String>,
    },
    /// A frequency that is negative or not finite, or a result that is not finite.
    Invalid(String),
    /// A compiler bug.
    Internal(String),
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |k: &[String]| {
            if k.is_empty() {
                "none".to_string()
            } else {
                k.join(", ")
            }
        };
        match self {
            AnalysisError::UnknownBearing { name, known } => {
                write!(f, "no bearing `{name}` (bearings: {})", list(known))
            }
            AnalysisError::UnknownParam { name, known } => {
                write!(f, "no param `{name}` (params: {})", list(known))
            }
            AnalysisError::Invalid(why) => write!(f, "{why}"),
            AnalysisError::Internal(why) => write!(f, "internal compiler error: {why}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

impl From<LowerError> for AnalysisError {
    fn from(e: LowerError) -> Self {
        AnalysisError::Internal(e.to_string())
    }
}

/// Params as constants: everything folds to numbers.
struct Constants<'v> {
    values: &'v [f64],
}

impl Env for Constants<'_> {
    fn param(&mut self, dag: &mut Dag, index: usize) -> ExprId {
        dag.constant(self.values.get(index).copied().unwrap_or(f64::NAN))
    }
    fn time(&mut self, dag: &mut Dag) -> Result<ExprId, LowerError> {
        Ok(dag.constant(0.0))
    }
    fn kinematics(
        &mut self,
        _: &mut Dag,
        _: &Lowerer<'_>,
        _: &Marker,
    ) -> Result<Kinematics, LowerError> {
        Err(LowerError::Internal(
            "motion in a bearing's coefficients".into(),
        ))
    }
}

/// A complex number (re, im) and the three operations needed here.
type C = (f64, f64);

fn mul(a: C, b: C) -> C {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn div(a: C, b: C) -> C {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

/// The value of the polynomial with coefficients `c` (constant term first) at `s`.
fn poly(c: &[f64], s: C) -> C {
    c.iter().rev().fold((0.0, 0.0), |acc, &k| {
        let m = mul(acc, s);
        (m.0 + k, m.1)
    })
}

/// The equivalent coefficients of bearing `bearing` at each of `freqs` (Hz), with the params
/// at their defaults except those in `set` (module docs).
pub fn bearing_coefficients(
    model: &CheckedModel,
    bearing: &str,
    freqs: &[f64],
    set: &[(String, f64)],
) -> Result<Vec<BearingCoefficients>, AnalysisError> {
    let index = model
        .bearings
        .iter()
        .position(|b| b.name == bearing)
        .ok_or_else(|| AnalysisError::UnknownBearing {
            name: bearing.to_string(),
            known: model.bearings.iter().map(|b| b.name.clone()).collect(),
        })?;
    let mut values: Vec<f64> = model.params.iter().map(|p| p.default).collect();
    for (name, value) in set {
        let i = model
            .params
            .iter()
            .position(|p| &p.name == name)
            .ok_or_else(|| AnalysisError::UnknownParam {
                name: name.clone(),
                known: model.params.iter().map(|p| p.name.clone()).collect(),
            })?;
        values[i] = *value;
    }
    let mut dag = Dag::new();
    let lower = Lowerer { model };
    let coefs = bearing_coefs(&lower, &mut dag, &mut Constants { values: &values }, index)?;
    let number = |e: ExprId| {
        dag.as_const(e)
            .ok_or_else(|| AnalysisError::Internal("a coefficient that did not fold".into()))
    };
    let (ki, kx) = match coefs.law {
        LawCoefs::Linear { kx, ki, .. } => (number(ki)?, number(kx)?),
        LawCoefs::Nonlinear {
            k,
            bias,
            offset,
            gap,
        } => {
            let (k, bias, offset, gap) = (number(k)?, number(bias)?, number(offset)?, number(gap)?);
            (
                4.0 * k * bias / gap.powi(2),
                4.0 * k * (bias * bias + offset * offset) / gap.powi(3),
            )
        }
    };
    let stages = coefs
        .stages
        .iter()
        .map(|st| {
            let den = st
                .den
                .iter()
                .map(|&e| number(e))
                .collect::<Result<Vec<_>, _>>()?;
            let c =
                st.c.iter()
                    .map(|&e| number(e))
                    .collect::<Result<Vec<_>, _>>()?;
            Ok((den, c, number(st.d)?))
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    freqs
        .iter()
        .map(|&freq| {
            if !(freq.is_finite() && freq >= 0.0) {
                return Err(AnalysisError::Invalid(format!(
                    "the frequency must be finite and >= 0, got {freq}"
                )));
            }
            let w = 2.0 * std::f64::consts::PI * freq;
            let s = (0.0, w);
            // Each stage: C(sI − A)⁻¹B + D = (Σ c_k s^k)/(s^n + Σ a_k s^k) + d.
            let gain = stages.iter().fold((1.0, 0.0), |acc, (den, c, d)| {
                let mut monic = den.clone();
                monic.push(1.0);
                let g = div(poly(c, s), poly(&monic, s));
                mul(acc, (g.0 + d, g.1))
            });
            let stiffness = ki * gain.0 - kx;
            let damping = if w > 0.0 { ki * gain.1 / w } else { 0.0 };
            if !(stiffness.is_finite() && damping.is_finite()) {
                return Err(AnalysisError::Invalid(format!(
                    "the loop gain of `{bearing}` is not finite at {freq} Hz"
                )));
            }
            Ok(BearingCoefficients {
                freq,
                stiffness,
                damping,
                ki,
                kx,
                loop_gain: gain,
            })
        })
        .collect()
}

/// The touchdown `clearance` of bearing `bearing` at the params' defaults, if it gives one.
pub fn bearing_clearance(
    model: &CheckedModel,
    bearing: &str,
) -> Result<Option<f64>, AnalysisError> {
    let unknown = || AnalysisError::UnknownBearing {
        name: bearing.to_string(),
        known: model.bearings.iter().map(|b| b.name.clone()).collect(),
    };
    let item = model
        .file
        .items
        .iter()
        .find(|i| {
            i.kind == mbd_dsl::ast::ItemKind::Bearing
                && i.name.as_ref().is_some_and(|n| n.text == bearing)
        })
        .ok_or_else(unknown)?;
    let Some(field) = item.fields().find(|f| f.name.text == "clearance") else {
        return Ok(None);
    };
    let values: Vec<f64> = model.params.iter().map(|p| p.default).collect();
    let mut dag = Dag::new();
    let lower = Lowerer { model };
    match lower.value(&mut dag, &mut Constants { values: &values }, &field.value)? {
        crate::lower::expr::SymVal::Scalar(x) => Ok(dag.as_const(x)),
        _ => Err(AnalysisError::Internal(
            "a clearance that is no scalar".into(),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(text: &str) -> CheckedModel {
        crate::check_source(&crate::Source::new("test.mbd", text))
            .unwrap_or_else(|f| panic!("{}", f.render(crate::Style::Plain)))
    }

    const SDOF: &str = include_str!("../../generated/models/sdof_amb.mbd");

    #[test]
    fn table_1_at_50_hz_gives_the_papers_coefficients_up_to_its_sensor_gain() {
        // Eq. 14 by hand at ω = 2π·50 (Table 1): k_i A_s A_a = 133 · 3.33e4 · 4 = 1.77156e7;
        // T_i ω = 499.98, T_d ω = 0.50265; Re G_c = 0.25 + 5/(1 + 499.98²) + 0.001 · 0.0016 ω²
        // /(1 + 0.50265²) = 0.25 + 2.0e-5 + 0.126062 = 0.376082, so k_b = 1.77156e7 · 0.376082
        // − 8.9e5 = 5.7725e6 N/m; likewise c_b = 1.3578e4 N s/m. tests/reference/sdof_amb.toml
        // (an independent numpy evaluation) has the same. The paper prints 5.779e6 and
        // 1.359e4: rounding ω or T_i does not explain that, but A_s = 1e5/3 V/m instead of
        // Table 1's 3.33e4 reproduces all four digits of both (checked below).
        let m = model(SDOF);
        let c = bearing_coefficients(&m, "amb", &[50.0], &[]).expect("coefficients")[0];
        let w = 2.0 * std::f64::consts::PI * 50.0;
        let (kp, ki_, ti, kd, td) = (0.25, 5.0, 1.5915, 0.001, 0.0016);
        let g = 133.0 * 3.33e4 * 4.0;
        let kb = g
            * (kp + ki_ / (1.0 + (ti * w).powi(2)) + kd * td * w * w / (1.0 + (td * w).powi(2)))
            - 8.9e5;
        let cb = g * (kd / (1.0 + (td * w).powi(2)) - ki_ * ti / (1.0 + (ti * w).powi(2)));
        assert!(
            (c.stiffness / kb - 1.0).abs() < 1e-12,
            "{} vs {kb}",
            c.stiffness
        );
        assert!(
            (c.damping / cb - 1.0).abs() < 1e-12,
            "{} vs {cb}",
            c.damping
        );
        assert_eq!(
            format!("{:.4e} {:.4e}", c.stiffness, c.damping),
            "5.7725e6 1.3578e4"
        );
        // The paper's figures, with A_s = 1e5/3.
        let paper = kb + 8.9e5;
        let paper_kb = paper * (1e5 / 3.0) / 3.33e4 - 8.9e5;
        let paper_cb = cb * (1e5 / 3.0) / 3.33e4;
        assert_eq!(
            format!("{:.3e} {:.3e}", paper_kb, paper_cb),
            "5.779e6 1.359e4"
        );
    }

    #[test]
    fn params_nonlinear_magnets_and_dynamic_stages_enter_the_coefficients() {
        // A nonlinear magnet with a static current and lags in sensor and amplifier: compare
        // with the formula evaluated directly in complex arithmetic.
        let m = model(
            "model lagged
param Kp = 0.5
param Ts = 1e-4
const gap0 = 5e-4
body rotor { mass = 10, inertia = diag(1, 1, 1) }
joint slide = prismatic(ground, rotor, axis = [1, 0, 0])
bearing amb = magnetic(rotor, ground, axis = [1, 0, 0]) {
  sensor = 3e4/(1 + Ts*s), controller = Kp + 0.002*s/(1 + 0.001*s), amplifier = 2/(1 + 3e-4*s)
  mu0_a_n2 = 1e-5, bias_current = 2, air_gap = gap0, static_current = 0.3
}
",
        );
        let set = [("Kp".to_string(), 0.7)];
        let c = bearing_coefficients(&m, "amb", &[0.0, 120.0], &set).expect("coefficients");
        let (k4, i0, bias, gap): (f64, f64, f64, f64) = (1e-5, 0.3, 2.0, 5e-4);
        let (ki, kx) = (
            k4 * bias / (gap * gap),
            k4 * (bias * bias + i0 * i0) / gap.powi(3),
        );
        assert!((c[1].ki / ki - 1.0).abs() < 1e-14 && (c[1].kx / kx - 1.0).abs() < 1e-14);
        for cc in &c {
            let w = 2.0 * std::f64::consts::PI * cc.freq;
            let s = (0.0, w);
            let lag = |k: f64, t: f64| div((k, 0.0), (1.0, t * w));
            let ctrl = {
                let d = div(mul((0.002, 0.0), s), (1.0, 0.001 * w));
                (0.7 + d.0, d.1)
            };
            let h = mul(mul(lag(3e4, 1e-4), ctrl), lag(2.0, 3e-4));
            assert!((cc.stiffness / (ki * h.0 - kx) - 1.0).abs() < 1e-12);
            if w > 0.0 {
                assert!((cc.damping / (ki * h.1 / w) - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_pumps_clearance_is_read_from_its_model() {
        let m = model(include_str!("../../generated/models/maglev_pump.mbd"));
        assert_eq!(bearing_clearance(&m, "amb_back_z"), Ok(Some(0.25e-3)));
        assert_eq!(bearing_clearance(&model(SDOF), "amb"), Ok(None));
    }

    #[test]
    fn bad_names_and_frequencies_are_errors() {
        let m = model(SDOF);
        assert!(matches!(
            bearing_coefficients(&m, "nope", &[50.0], &[]),
            Err(AnalysisError::UnknownBearing { .. })
        ));
        assert!(matches!(
            bearing_coefficients(&m, "amb", &[50.0], &[("Kq".into(), 1.0)]),
            Err(AnalysisError::UnknownParam { .. })
        ));
        assert!(matches!(
            bearing_coefficients(&m, "amb", &[-1.0], &[]),
            Err(AnalysisError::Invalid(_))
        ));
    }
}
