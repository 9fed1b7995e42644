//! The steady synchronous response to a model's unbalances, from its linear model at each
//! speed, and the API 617 assessment of its peaks.
//!
//! At a speed Ω the unbalances exert a load that turns with the rotor. In the co-rotating
//! unknowns of the operating point (found with the unbalances off) it is the difference of the
//! model's residuals with them off and on, Q(t) = F̃_off(t) − F̃_on(t) at the operating point,
//! exactly the model's own unbalance kernel (its m e Ω², its marker's offset and phase, its
//! moment about the node). It is synchronous: Q(t) = Re(q̂ e^{iΩt}) with
//! q̂ = Q(0) − i Q(π/2Ω), two evaluations a quarter turn apart. The response of the linear
//! model ẋ = A x + B u, y = C x + D u to it is y(t) = Re(ŷ e^{iΩt}),
//!
//! ```text
//! ŷ = G(iΩ) [1, −i]ᵀ,   G(s) = C (sI − A)⁻¹ B + D,   B = [b(Re q̂), b(−Im q̂)],
//! ```
//!
//! the two columns the cos Ωt and sin Ωt parts of the load mapped into the states
//! ([`crate::Reduction::map_input`]). Each output's amplitude is |ŷ| and its phase arg ŷ:
//! the output is |ŷ| cos(Ωt + arg ŷ), with t = 0 where each unbalance points at its `phase`.
//!
//! The peaks of an output's amplitude over the speeds are its resonances. API 617 (with API
//! 684's tutorial) judges each by its amplification factor, from the half-power points N₁ < N_c
//! < N₂ where the amplitude is the peak's 1/√2: AF = N_c/(N₂ − N₁). A peak with AF ≤ 2.5 is
//! critically damped and needs no separation margin; otherwise the margin required from the
//! operating speeds is SM = min(16, 17 (1 − 1/(AF − 1.5))) % for a peak below the minimum
//! operating speed and min(26, 10 + 17 (1 − 1/(AF − 1.5))) % above the maximum continuous
//! speed, and the actual margin is the peak's distance from that speed in percent of it. The
//! half-power points are interpolated linearly between the speeds computed, so the factor is
//! as good as the sweep resolves the peak (a peak whose half-power points fall outside the sweep
//! has no factor: the sweep must be widened).

use mbd_runtime::Model;

use mbd_runtime::ComplexSparseLu;

use crate::harmonic::Harmonic;

use crate::operating::OperatingPoint;
use crate::{Complex, Error};

/// The complex load q̂ of the model's unbalances at its operating point (module docs), in
/// the full space of the DAE's rows. The operating point's model must own its model (to
/// switch the unbalances on and off again); an error if it has no unbalances or does not
/// spin, or if its bodies spin at different speeds.
pub fn load<M: Model>(op: &mut OperatingPoint<M>) -> Result<Vec<Complex>, Error> {
    let n = op.n();
    if op.spin <= 0.0 {
        return Err(Error::new(
            "the rotor does not spin at this speed, so its unbalances exert no force",
        ));
    }
    let rates: Vec<f64> = op
        .spins
        .iter()
        .map(|w| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt())
        .filter(|&w| w > 0.0)
        .collect();
    if rates.iter().any(|w| (w - op.spin).abs() > 1e-9 * op.spin) {
        return Err(Error::new(
            "the model's bodies spin at different speeds: the synchronous response needs one speed",
        ));
    }
    let quarter = std::f64::consts::FRAC_PI_2 / op.spin;
    let zero = vec![0.0; n];
    let residuals = |op: &OperatingPoint<M>| {
        let (mut r0, mut r1) = (vec![0.0; n], vec![0.0; n]);
        op.model.residual(0.0, &op.y, &zero, &mut r0);
        op.model.residual(quarter, &op.y, &zero, &mut r1);
        (r0, r1)
    };
    let off = residuals(op);
    if !op.model.switch_unbalances(true) {
        return Err(Error::new(
            "the model has no unbalances (an `unbalance` item) to respond to",
        ));
    }
    let on = residuals(op);
    op.model.switch_unbalances(false);
    Ok((0..n)
        .map(|i| Complex::new(off.0[i] - on.0[i], -(off.1[i] - on.1[i])))
        .collect())
}

/// The synchronous response ŷ of every output at the operating point's speed to the load
/// `q` (module docs), from the linearised DAE itself: its steady solution at Ω,
///
/// ```text
/// (iΩ E + A) x̂ = q̂,   ŷ = g_y x̂ + g_y' iΩ x̂_d,
/// ```
///
/// solved by a complex sparse LU of the model's size (the crate's `harmonic` module). It is the
/// state space's C (iΩI − A_r)⁻¹ B + D of the module docs without forming it: the multipliers and control
/// signals are solved with the motion, and the output's derivatives g_y, g_y' are two
/// directional ones (along Re and Im of (x̂, iΩ x̂_d), the algebraic unknowns' rates zero as in
/// [`crate::Reduction::rates`]) by fourth-order central differences, where C takes one per
/// state. Its cost is that of one complex sparse LU of the model's size.
pub fn response<M: Model>(op: &OperatingPoint<M>, q: &[Complex]) -> Result<Vec<Complex>, Error> {
    Sweep::default().response(op, q)
}

/// [`response`] speed after speed on one model, its LU's ordering and symbolic analysis kept
/// from the first speed (the pattern is the model's at every speed).
#[derive(Default)]
pub struct Sweep {
    lu: Option<ComplexSparseLu>,
}

impl Sweep {
    /// [`response`] at `op`, whose model is the sweep's.
    pub fn response<M: Model>(
        &mut self,
        op: &OperatingPoint<M>,
        q: &[Complex],
    ) -> Result<Vec<Complex>, Error> {
        let n = op.n();
        if q.len() != n {
            return Err(Error::new(format!(
                "a load has {} values for the model's {n} rows",
                q.len()
            )));
        }
        let omega = op.spin;
        let mut harmonic = Harmonic::at(op, self.lu.take());
        let mut re: Vec<f64> = q.iter().map(|z| z.re).collect();
        let mut im: Vec<f64> = q.iter().map(|z| z.im).collect();
        let solved = harmonic.solve(op, omega, &mut re, &mut im);
        self.lu = harmonic.into_lu();
        solved?;
        let differential = op.model.differential();
        let rate = |v: &[f64], factor: f64| -> Vec<f64> {
            v.iter()
                .zip(differential)
                .map(|(v, d)| if *d { factor * v } else { 0.0 })
                .collect()
        };
        // ẋ̂ = iΩ x̂: Re ẋ̂ = −Ω Im x̂, Im ẋ̂ = Ω Re x̂.
        let real = crate::statespace::output_derivative(op, &re, &rate(&im, -omega));
        let imaginary = crate::statespace::output_derivative(op, &im, &rate(&re, omega));
        Ok(real
            .into_iter()
            .zip(imaginary)
            .map(|(a, b)| Complex::new(a, b))
            .collect())
    }
}

/// A peak of an output's amplitude over the speeds, with API 617's assessment (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Peak {
    /// The speed of the peak, rpm (the speed computed with the largest amplitude, refined by a
    /// parabola through it and its neighbours).
    pub speed: f64,
    /// The peak amplitude, in the output's unit.
    pub amplitude: f64,
    /// The half-power speeds N₁, N₂, rpm, when the sweep holds both.
    pub half_power: Option<(f64, f64)>,
    /// AF = N_c/(N₂ − N₁).
    pub amplification: Option<f64>,
    /// The separation margin API 617 requires, %: `None` when the peak is critically damped
    /// (AF ≤ 2.5), inside the operating range, or without a factor or an operating range.
    pub required_margin: Option<f64>,
    /// The peak's distance from the operating range, % of its nearer limit (negative inside).
    pub actual_margin: Option<f64>,
}

/// The peaks of `amplitude` over `speeds` (rpm, ascending): the interior local maxima whose
/// amplitude falls to 1/√2 of theirs on one flank at least before it rises above theirs,
/// each with its half-power points and, given the operating range (rpm), the margins.
pub fn peaks(speeds: &[f64], amplitude: &[f64], operating: Option<(f64, f64)>) -> Vec<Peak> {
    let n = speeds.len().min(amplitude.len());
    let mut out = Vec::new();
    for i in 1..n.saturating_sub(1) {
        let a = amplitude[i];
        if !(a > amplitude[i - 1] && a >= amplitude[i + 1]) {
            continue;
        }
        // The peak by a parabola through the three points.
        let (x0, x1, x2) = (speeds[i - 1], speeds[i], speeds[i + 1]);
        let (y0, y1, y2) = (amplitude[i - 1], a, amplitude[i + 1]);
        let denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
        let (mut speed, mut top) = (x1, a);
        if denom != 0.0 {
            let pa = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
            let pb = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
            if pa < 0.0 {
                let xv = -pb / (2.0 * pa);
                if (x0..=x2).contains(&xv) {
                    speed = xv;
                    // The parabola's value at its vertex.
                    let c = y1 - pa * x1 * x1 - pb * x1;
                    top = pa * xv * xv + pb * xv + c;
                }
            }
        }
        let half = top / std::f64::consts::SQRT_2;
        // The half-power points on the peak's own flanks: the first speed each way where the
        // amplitude falls to half power before it rises above the peak (past which the
        // curve belongs to a larger peak).
        let flank = |mut j: usize, step: isize| -> Option<usize> {
            loop {
                if amplitude[j] > top {
                    return None;
                }
                if amplitude[j] <= half {
                    return Some(j);
                }
                j = j.checked_add_signed(step).filter(|&j| j < n)?;
            }
        };
        let below = flank(i - 1, -1).map(|j| {
            let (xa, xb, ya, yb) = (speeds[j], speeds[j + 1], amplitude[j], amplitude[j + 1]);
            xa + (half - ya) * (xb - xa) / (yb - ya)
        });
        let above = flank(i + 1, 1).map(|j| {
            let (xa, xb, ya, yb) = (speeds[j - 1], speeds[j], amplitude[j - 1], amplitude[j]);
            xa + (half - ya) * (xb - xa) / (yb - ya)
        });
        // A local maximum that falls to half power on neither of its flanks is a shoulder
        // (or a ripple on another peak's flank), not a resonance.
        if below.is_none() && above.is_none() {
            continue;
        }
        let half_power = below.zip(above);
        let amplification = half_power.map(|(n1, n2)| speed / (n2 - n1));
        let (required_margin, actual_margin) = match operating {
            None => (None, None),
            Some((min, max)) => {
                let actual = if speed < min {
                    100.0 * (min - speed) / min
                } else if speed > max {
                    100.0 * (speed - max) / max
                } else {
                    -100.0 * ((speed - min) / min).min((max - speed) / max)
                };
                let required = amplification.filter(|&af| af > 2.5).and_then(|af| {
                    let base = 17.0 * (1.0 - 1.0 / (af - 1.5));
                    if speed < min {
                        Some(base.min(16.0))
                    } else if speed > max {
                        Some((10.0 + base).min(26.0))
                    } else {
                        None
                    }
                });
                (required, Some(actual))
            }
        };
        out.push(Peak {
            speed,
            amplitude: top,
            half_power,
            amplification,
            required_margin,
            actual_margin,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::peaks;

    /// |1/(1 − r² + 2iζr)| for r = N/1000: one resonance at 1000 rpm of AF ≈ 1/(2ζ) = 10,
    /// its half-power points where the amplitude is 1/√2 of the peak's.
    fn resonance(rpm: f64) -> f64 {
        let r = rpm / 1000.0;
        1.0 / ((1.0 - r * r).powi(2) + (0.1 * r).powi(2)).sqrt()
    }

    #[test]
    fn a_resonance_is_one_peak_and_a_ripple_on_its_flank_none() {
        let speeds: Vec<f64> = (0..=400).map(|i| 200.0 + 5.0 * i as f64).collect();
        // A ripple of 1e-3 far out on the falling flank: local maxima that never fall to
        // half power before the curve rises above them (towards the resonance on one side).
        let amplitude: Vec<f64> = speeds
            .iter()
            .map(|&s| resonance(s) * (1.0 + 1e-3 * (s / 7.0).sin()))
            .collect();
        let found = peaks(&speeds, &amplitude, Some((1500.0, 1800.0)));
        assert_eq!(found.len(), 1, "{found:?}");
        let p = &found[0];
        assert!((p.speed - 1000.0).abs() < 5.0, "{}", p.speed);
        // AF = N_c/(N₂ − N₁) ≈ 1/(2ζ) = 10 for ζ = 0.05 (to O(ζ) and the 5 rpm sampling).
        let af = p.amplification.unwrap();
        assert!((af - 10.0).abs() < 0.6, "AF {af}");
        // Below the operating range: SM = min(16, 17(1 − 1/(AF − 1.5))) %.
        let required = 17.0 * (1.0 - 1.0 / (af - 1.5));
        assert!((p.required_margin.unwrap() - required.min(16.0)).abs() < 1e-12);
        assert!((p.actual_margin.unwrap() - 100.0 * (1500.0 - p.speed) / 1500.0).abs() < 1e-9);
    }
}
