//! An irregular sea state against its target spectrum: a day of the synthesised motion, its
//! spectrum estimated by Welch's method (Hann windows, half overlapping), each band's power
//! within the statistical tolerance of that estimate for the record's length, and the
//! record's variance the spectrum's area m₀ = (a_s/2)².

use std::f64::consts::PI;

use mbd_runtime::contract::description::{Description, Signal, SignalLaw};
use mbd_runtime::signals::{Jonswap, Signals};

const SPEC: Jonswap = Jonswap {
    significant_amplitude: 0.2,
    peak_period: 9.0,
    gamma: 3.3,
    seed: 11.0,
    components: 400.0,
    band: [0.5, 3.0],
};

/// The model-side view: one `jonswap` signal whose data are the spec's.
fn signals(spec: &Jonswap) -> Signals {
    let description = Description {
        signals: vec![Signal {
            name: "sea".into(),
            law: SignalLaw::Jonswap,
            data: 0,
        }]
        .into(),
        ..Description::default()
    };
    let data = [
        spec.significant_amplitude,
        spec.peak_period,
        spec.gamma,
        spec.seed,
        spec.components,
        spec.band[0],
        spec.band[1],
    ];
    Signals::new(&description, &data)
}

/// The record s(k dt), k < n.
fn record(signals: &Signals, dt: f64, n: usize) -> Vec<f64> {
    let mut v = [0.0; 3];
    (0..n)
        .map(|k| {
            signals.eval(k as f64 * dt, &mut v);
            v[0]
        })
        .collect()
}

/// |X_j|² of the discrete Fourier transform X_j = Σ x_k e^{−2πi jk/n}, n a power of two
/// (iterative radix-2 Cooley–Tukey).
fn power_spectrum(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    assert!(n.is_power_of_two());
    let bits = n.trailing_zeros();
    let mut re: Vec<f64> = (0..n)
        .map(|k| x[k.reverse_bits() >> (usize::BITS - bits)])
        .collect();
    let mut im = vec![0.0; n];
    let mut len = 2;
    while len <= n {
        let (s, c) = (-2.0 * PI / len as f64).sin_cos();
        for start in (0..n).step_by(len) {
            let (mut wr, mut wi) = (1.0, 0.0);
            for k in 0..len / 2 {
                let (a, b) = (start + k, start + k + len / 2);
                let (tr, ti) = (wr * re[b] - wi * im[b], wr * im[b] + wi * re[b]);
                (re[b], im[b]) = (re[a] - tr, im[a] - ti);
                re[a] += tr;
                im[a] += ti;
                (wr, wi) = (wr * c - wi * s, wr * s + wi * c);
            }
        }
        len *= 2;
    }
    re.iter().zip(&im).map(|(r, i)| r * r + i * i).collect()
}

#[test]
fn a_sea_states_sample_spectrum_matches_its_target() {
    let (dt, n) = (0.5, 172_800); // a day
    let x = record(&signals(&SPEC), dt, n);
    let density = SPEC.density();
    // Welch: segments of L samples, each Hann-windowed, hop L/2; the one-sided density in
    // ω, S_j = 2 dt |X_j|² / (2π Σ w²) at ω_j = 2π j/(L dt).
    let l = 2048;
    let w: Vec<f64> = (0..l)
        .map(|k| 0.5 - 0.5 * (2.0 * PI * k as f64 / l as f64).cos())
        .collect();
    let w2: f64 = w.iter().map(|w| w * w).sum();
    let mut estimate = vec![0.0; l / 2];
    let mut segments = 0;
    for start in (0..=n - l).step_by(l / 2) {
        let seg: Vec<f64> = (0..l).map(|k| w[k] * x[start + k]).collect();
        for (e, p) in estimate.iter_mut().zip(power_spectrum(&seg)) {
            *e += p;
        }
        segments += 1;
    }
    let scale = 2.0 * dt / (2.0 * PI * w2 * segments as f64);
    let d_omega = 2.0 * PI / (l as f64 * dt);
    let wp = 2.0 * PI / SPEC.peak_period;
    let m0 = (SPEC.significant_amplitude / 2.0).powi(2);
    // Bands of 0.1 ω_p from 0.7 ω_p to 2.5 ω_p: the estimate's power in each against the
    // target's. A band of B bins of a Welch estimate over K half-overlapping Hann segments of
    // a Gaussian process has a relative standard deviation of about √(1.5/(0.95 K B))
    // (1.5 bins: the Hann window's noise bandwidth; 0.95: its segments' overlap gain); a
    // sum of harmonics with exact amplitudes scatters less. Four of them are the tolerance.
    let mut worst: f64 = 0.0;
    for b in 7..25 {
        let (lo, hi) = (b as f64 * 0.1 * wp, (b + 1) as f64 * 0.1 * wp);
        let bins: Vec<usize> = (1..l / 2)
            .filter(|&j| (lo..hi).contains(&(j as f64 * d_omega)))
            .collect();
        let got: f64 = bins.iter().map(|&j| estimate[j] * scale * d_omega).sum();
        let k = 400;
        let h = (hi - lo) / k as f64;
        let want: f64 = (0..k).map(|i| density(lo + (i as f64 + 0.5) * h) * h).sum();
        if want < 0.01 * m0 {
            continue;
        }
        // The bins' edges do not fall on the band's: compare with the target over the
        // bins' own span.
        let span = bins.len() as f64 * d_omega;
        let want = want * span / (hi - lo);
        let sigma = (1.5 / (0.95 * segments as f64 * bins.len() as f64)).sqrt();
        let error = (got / want - 1.0).abs();
        worst = worst.max(error / sigma);
        assert!(
            error < 4.0 * sigma,
            "band {:.1}-{:.1} ω_p: {got:.4e} against {want:.4e} ({error:.3} > 4 × {sigma:.3})",
            lo / wp,
            hi / wp
        );
    }
    eprintln!("worst band: {worst:.2} standard deviations");
    // The record's variance: the spectrum's area to its own estimator's scatter,
    // σ(σ̂²)/m₀ ≈ √((2π/T) ∫ S² dω)/m₀ for a Gaussian process over T (Var σ̂² = (2/T) ∫ R(τ)² dτ
    // and, for a one-sided density in ω, ∫ R² dτ = π ∫ S² dω).
    let mean = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    let k = 20_000;
    let [lo, hi] = SPEC.band.map(|b| b * wp);
    let h = (hi - lo) / k as f64;
    let s2: f64 = (0..k)
        .map(|i| density(lo + (i as f64 + 0.5) * h).powi(2) * h)
        .sum();
    let t = n as f64 * dt;
    let sigma = (2.0 * PI / t * s2).sqrt() / m0;
    assert!(
        (var / m0 - 1.0).abs() < 4.0 * sigma,
        "variance {var:.5e} against m0 {m0:.5e} (σ {sigma:.4})"
    );
}

#[test]
fn a_sea_state_is_its_seeds_and_its_rates_are_its_values_derivatives() {
    let a = signals(&SPEC);
    let b = signals(&SPEC);
    let c = signals(&Jonswap { seed: 12.0, ..SPEC });
    let (mut va, mut vb, mut vc) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    for t in [0.0, 17.3, 1234.5] {
        a.eval(t, &mut va);
        b.eval(t, &mut vb);
        c.eval(t, &mut vc);
        assert_eq!(va, vb);
        assert_ne!(va[0], vc[0]);
        // Central differences of the value and the rate, O(h²).
        let h = 1e-3;
        let (mut p, mut m) = ([0.0; 3], [0.0; 3]);
        a.eval(t + h, &mut p);
        a.eval(t - h, &mut m);
        let scale = SPEC.significant_amplitude * (2.0 * PI / SPEC.peak_period).powi(2);
        assert!(((p[0] - m[0]) / (2.0 * h) - va[1]).abs() < 1e-5 * scale);
        assert!(((p[1] - m[1]) / (2.0 * h) - va[2]).abs() < 1e-5 * scale);
    }
    // Data the rules refuse give no harmonics (and the signal is then not a number).
    for bad in [
        Jonswap { seed: 1.5, ..SPEC },
        Jonswap {
            components: 0.0,
            ..SPEC
        },
        Jonswap { gamma: 0.5, ..SPEC },
        Jonswap {
            band: [2.0, 1.0],
            ..SPEC
        },
        Jonswap {
            peak_period: 0.0,
            ..SPEC
        },
    ] {
        assert!(bad.harmonics().is_none(), "{bad:?}");
        signals(&bad).eval(1.0, &mut va);
        assert!(va[0].is_nan());
    }
}

#[test]
fn the_spectrum_is_pierson_moskowitz_at_gamma_one_and_goda_s_peak_above() {
    // γ = 1 over a band wide enough to hold all but 1e-4 of its area: the Pierson–Moskowitz
    // spectrum of significant height H_s = 4σ = 2 a_s, S(ω) = 5/16 H_s² ω_p⁴ ω⁻⁵
    // exp(−5/4 (ω_p/ω)⁴) (DNV-RP-C205 eq. 3.5.5.1), whose area over (0, ∞) is H_s²/16 = m₀.
    let pm = Jonswap {
        gamma: 1.0,
        band: [0.3, 12.0],
        ..SPEC
    };
    let density = pm.density();
    let hs = 2.0 * pm.significant_amplitude;
    let wp = 2.0 * PI / pm.peak_period;
    let closed =
        |w: f64| 5.0 / 16.0 * hs * hs * wp.powi(4) * w.powi(-5) * (-1.25 * (wp / w).powi(4)).exp();
    for f in [0.5, 0.8, 1.0, 1.3, 2.0, 4.0] {
        let w = f * wp;
        let ratio = density(w) / closed(w);
        // The band leaves out the tail beyond 12 ω_p: ∫ ω⁻⁵ there is 1/(4 (12 ω_p)⁴), a
        // fraction 1.2e-5 of the area, which the normalisation spreads over the band.
        assert!((ratio - 1.0).abs() < 1e-4, "at {f} ω_p: {ratio}");
    }
    // γ = 3.3 with the same area: the peak is γ C(γ) times Pierson–Moskowitz's, with Goda's
    // normalisation C(γ) = 1 − 0.287 ln γ (DNV-RP-C205 eq. 3.5.5.4; an approximation within
    // about 1 % for γ up to 7).
    let jonswap = Jonswap {
        band: [0.3, 12.0],
        ..SPEC
    };
    let peak = jonswap.density()(wp) / closed(wp);
    let goda = SPEC.gamma * (1.0 - 0.287 * SPEC.gamma.ln());
    assert!((peak / goda - 1.0).abs() < 0.01, "{peak} against {goda}");
}
