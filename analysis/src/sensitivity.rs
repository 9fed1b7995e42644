//! The sensitivity function of a magnetic bearing's loop at its control input, its peak and
//! ISO 14839-3 zone, and the loop's gain and phase margins.
//!
//! A disturbance d added to a bearing's control signal u (the amplifier's input: the
//! controller's output plus d, an unknown of the model whose row is u − y_c − d = 0) goes
//! round the loop and comes back: u = d + y_c, and with the loop broken there (every other
//! loop closed), y_c = −L u, so
//!
//! ```text
//! S(iω) = u/d = 1/(1 + L(iω)),   L = 1/S − 1,
//! ```
//!
//! from the linear model: S(iω) = û for d = 1 in the linearised DAE's harmonic response
//! (iωE + A) x̂ = e_u (the injection at u's row), one sparse LU per frequency; the reduced
//! state space gives the same as p_u (iωI − A_r)⁻¹ b + q_u ([`crate::Reduction`]) at the cost
//! of a dense k × k solve. ISO 14839-3 grades
//! a loop by the peak of |S| over frequency: zone A below 3 (9.5 dB), B to 4 (12 dB), C to 5
//! (14 dB), D above: a newly commissioned machine should be in A or B. The gain margins are
//! 1/|L| where the phase of L crosses −180°: above one, the factor by which the loop's gain may
//! grow before it goes unstable; below one (a loop that must hold up an unstable plant, as a
//! magnet's negative stiffness makes it, also has crossings where |L| > 1), the factor by
//! which it may shrink. The phase margin is 180° + arg L where |L| crosses 1. All are found on the
//! frequency grid and refined by bisection to 1e-9 of the frequency, and the smallest of each
//! is reported. They presume a stable closed loop (margins of an unstable one mean nothing),
//! which is checked first.

use std::cell::RefCell;

use mbd_runtime::Model;
use mbd_runtime::contract::description::BearingId;

use crate::harmonic::Harmonic;
use crate::modes::modes;
use crate::operating::{OperatingPoint, shown};
use crate::reduce::Reduction;
use crate::{Complex, Error};

/// ISO 14839-3's zones of a loop's peak sensitivity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Zone {
    /// |S| < 3 (9.5 dB): newly commissioned machines.
    A,
    /// 3 ≤ |S| < 4 (12 dB): unrestricted long-term operation.
    B,
    /// 4 ≤ |S| < 5 (14 dB): restricted operation.
    C,
    /// |S| ≥ 5: enough to damage the machine.
    D,
}

impl Zone {
    /// The zone of a peak sensitivity |S|.
    pub fn of(peak: f64) -> Zone {
        if peak < 3.0 {
            Zone::A
        } else if peak < 4.0 {
            Zone::B
        } else if peak < 5.0 {
            Zone::C
        } else {
            Zone::D
        }
    }

    /// Its letter.
    pub fn name(self) -> &'static str {
        match self {
            Zone::A => "A",
            Zone::B => "B",
            Zone::C => "C",
            Zone::D => "D",
        }
    }
}

/// A loop's sensitivity over frequency and what it says (module docs).
#[derive(Clone, Debug)]
pub struct Sensitivity {
    /// The bearing's name.
    pub bearing: String,
    /// The frequencies, Hz.
    pub frequencies: Vec<f64>,
    /// S(iω) at each.
    pub values: Vec<Complex>,
    /// The peak |S| over the frequencies and where, Hz.
    pub peak: (f64, f64),
    /// The peak's zone.
    pub zone: Zone,
    /// The upper gain margin: by how much the loop's gain may grow before it goes unstable (a
    /// factor > 1, the smallest 1/|L| where the phase of L crosses −180° with |L| < 1) and its
    /// frequency, Hz; `None` when there is no such crossing in the range.
    pub gain_margin: Option<(f64, f64)>,
    /// The lower gain margin of a loop that stabilises an unstable plant (a magnetic bearing's
    /// negative stiffness): by how much its gain may shrink (a factor < 1, the largest 1/|L|
    /// where the phase crosses −180° with |L| > 1) and its frequency, Hz.
    pub lower_gain_margin: Option<(f64, f64)>,
    /// The smallest phase margin, degrees, and its frequency, Hz; `None` when |L| never
    /// crosses 1 in the range.
    pub phase_margin: Option<(f64, f64)>,
}

/// The sensitivity of bearing `bearing`'s loop at the frequencies `hz` (module docs). An error
/// when the closed loop is unstable at the operating point.
pub fn sensitivity<M: Model>(
    op: &OperatingPoint<M>,
    reduction: &Reduction,
    bearing: BearingId,
    hz: &[f64],
) -> Result<Sensitivity, Error> {
    let mut found = sensitivities(op, reduction, &[bearing], hz)?;
    Ok(found.remove(0))
}

/// [`sensitivity`] of each of `bearings`, the closed loop's stability checked and the
/// Jacobians and the LU's symbolic analysis taken once for all of them.
pub fn sensitivities<M: Model>(
    op: &OperatingPoint<M>,
    reduction: &Reduction,
    bearings: &[BearingId],
    hz: &[f64],
) -> Result<Vec<Sensitivity>, Error> {
    if let Some(m) = modes(op, reduction)?
        .iter()
        .find(|m| m.unstable() && !m.free)
    {
        return Err(Error::new(format!(
            "the closed loop is unstable at this operating point (a mode at {} Hz grows at σ = {} /s, {} taking part most): a sensitivity function and stability margins presume a stable loop",
            shown(m.hz()),
            shown(m.eigenvalue.re),
            m.dominant
        )));
    }
    let harmonic = RefCell::new(Harmonic::at(op, None));
    bearings
        .iter()
        .map(|&b| of_loop(op, &harmonic, b, hz))
        .collect()
}

/// One loop's sensitivity, the closed loop known to be stable.
fn of_loop<M: Model>(
    op: &OperatingPoint<M>,
    harmonic: &RefCell<Harmonic>,
    bearing: BearingId,
    hz: &[f64],
) -> Result<Sensitivity, Error> {
    let d = op
        .model
        .description()
        .ok_or_else(|| Error::new("the model has no description to find its bearings in"))?;
    let b = d
        .bearings
        .get(bearing.index())
        .ok_or_else(|| Error::new("no such bearing"))?;
    let row = b.control;
    let n = op.n();
    // u at the control unknown for d = e^{iωt} injected at its row (−∂F/∂d = 1 there).
    let at = |f: f64| -> Result<Complex, Error> {
        let (mut re, mut im) = (vec![0.0; n], vec![0.0; n]);
        re[row] = 1.0;
        harmonic
            .borrow_mut()
            .solve(op, std::f64::consts::TAU * f, &mut re, &mut im)?;
        Ok(Complex::new(re[row], im[row]))
    };
    let values: Vec<Complex> = hz.iter().map(|&f| at(f)).collect::<Result<_, _>>()?;
    let (peak_at, peak) = hz
        .iter()
        .zip(&values)
        .map(|(f, s)| (*f, s.norm()))
        .fold((0.0, 0.0), |best, x| if x.1 > best.1 { x } else { best });
    let open = |s: Complex| s.inv() - Complex::new(1.0, 0.0);
    // Crossings on the grid, refined by bisection on the frequency.
    let refine = |mut lo: f64, mut hi: f64, sign: &dyn Fn(Complex) -> f64| -> Result<f64, Error> {
        let mut s_lo = sign(open(at(lo)?));
        for _ in 0..200 {
            if (hi - lo) <= 1e-9 * hi {
                break;
            }
            let mid = 0.5 * (lo + hi);
            let s_mid = sign(open(at(mid)?));
            if (s_mid > 0.0) == (s_lo > 0.0) {
                lo = mid;
                s_lo = s_mid;
            } else {
                hi = mid;
            }
        }
        Ok(0.5 * (lo + hi))
    };
    let mut gain_margin: Option<(f64, f64)> = None;
    let mut lower_gain_margin: Option<(f64, f64)> = None;
    let mut phase_margin: Option<(f64, f64)> = None;
    for i in 1..hz.len() {
        let (la, lb) = (open(values[i - 1]), open(values[i]));
        // Phase crossover: Im L changes sign with Re L < 0 (arg L = ±180°).
        if (la.im > 0.0) != (lb.im > 0.0) && la.re < 0.0 && lb.re < 0.0 {
            let f = refine(hz[i - 1], hz[i], &|l: Complex| l.im)?;
            let margin = 1.0 / open(at(f)?).norm();
            if margin > 1.0 {
                if gain_margin.is_none_or(|(g, _)| margin < g) {
                    gain_margin = Some((margin, f));
                }
            } else if lower_gain_margin.is_none_or(|(g, _)| margin > g) {
                lower_gain_margin = Some((margin, f));
            }
        }
        // Gain crossover: |L| crosses 1.
        if (la.norm() > 1.0) != (lb.norm() > 1.0) {
            let f = refine(hz[i - 1], hz[i], &|l: Complex| l.norm() - 1.0)?;
            let l = open(at(f)?);
            let margin = 180.0 + l.arg().to_degrees();
            let margin = if margin > 180.0 {
                margin - 360.0
            } else {
                margin
            };
            if phase_margin.is_none_or(|(p, _)| margin.abs() < p.abs()) {
                phase_margin = Some((margin, f));
            }
        }
    }
    Ok(Sensitivity {
        bearing: b.name.to_string(),
        frequencies: hz.to_vec(),
        values,
        peak: (peak, peak_at),
        zone: Zone::of(peak),
        gain_margin,
        lower_gain_margin,
        phase_margin,
    })
}
