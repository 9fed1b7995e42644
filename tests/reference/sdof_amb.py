#!/usr/bin/env python3
"""Reference values for the SDOF magnetic bearing of the paper's section III.B (Table 1,
Eq. 10-14, 21; DESIGN.md section 6, study 1).

Writes, next to this script:
  sdof_amb_response.csv    exact LTI response of the PID-controlled loop, 0..0.2 s every 1e-4 s
  sdof_amb_equivalent.csv  the same for the equivalent spring-damper of Eq. 14 at 50 Hz
  sdof_amb_poles.csv       closed-loop poles (roots of the degree-4 characteristic polynomial)
  sdof_amb.toml            k_b, c_b (and what the paper's printed values imply), peaks, the
                           relative difference, characteristic polynomial, nonlinear-law slopes

Model (SI units):
  rotor       m x'' = F_b + f(t),  x(0) = x'(0) = 0
  bearing     F_b = kx x - ki ic          (Eq. 11 linearised; +kx is a NEGATIVE stiffness)
  control     ic = Aa Gc(s) As x,  Gc(s) = Kp + Ki/(1 + Ti s) + Kd s/(1 + Td s)
              (sensor and amplifier lags Ts = Ta = 0), controller states zero at t = 0
  excitation  f(t) = 100 [sin(2 pi 10 t - pi/6) + sin(2 pi 50 t) + sin(2 pi 100 t + pi/6)] N

PID realisation (u = As x, the sensor voltage; v the controller output, ic = Aa v):
  Ti xi' = -xi + Ki u            -> xi = Ki/(1 + Ti s) u
  Td xd' = -xd + u               -> xd = u/(1 + Td s)
  v = Kp u + xi + (Kd/Td)(u - xd)   since Kd s/(1 + Td s) = (Kd/Td)(1 - 1/(1 + Td s))

Each sinusoid sin(w t + p) is generated exactly by the 2-state oscillator
  s' = w c, c' = -w s, s(0) = sin p, c(0) = cos p   (s = sin(w t + p), c = cos(w t + p)),
so rotor + PID + generators form an autonomous linear system z' = A z and
z(t_k) = expm(A t_k) z0 is the exact solution (to round-off). Two independent cross-checks:
(a) modal/particular split: z = z_p + expm(A_cl t)(z0 - z_p(0)) with the steady state
    z_p from the frequency response (j w I - A_cl)^-1 B; (b) scipy.signal.lsim at 1e-6 s.

Run from the repository root:  python3 tests/reference/sdof_amb.py
"""
import math
import os

import mpmath
import numpy as np
import scipy
import scipy.linalg as sla
import scipy.signal as sig

HERE = os.path.dirname(os.path.abspath(__file__))

# ---- Table 1 ------------------------------------------------------------------------------
m, Kp, Ki, Ti, Kd, Td = 50.0, 0.25, 5.0, 1.5915, 0.001, 0.0016
As, Aa, ki, kx = 3.33e4, 4.0, 133.0, 8.9e5
K = ki * As * Aa  # loop gain N/m per unit of Gc
# Eq. 21: (amplitude N, frequency Hz, phase rad)
TONES = [(100.0, 10.0, -math.pi / 6), (100.0, 50.0, 0.0), (100.0, 100.0, math.pi / 6)]
T_END, DT = 0.2, 1e-4
N_OUT = int(round(T_END / DT))  # 2000 intervals, 2001 rows (t_k = k/1e4 below)


def closed_loop():
    """4-state closed loop [x, x', xi, xd] with input f (N) and outputs ic, F_b."""
    # ic = Aa [(Kp + Kd/Td) As x + xi - (Kd/Td) xd]
    c_ic = Aa * np.array([(Kp + Kd / Td) * As, 0.0, 1.0, -Kd / Td])
    c_fb = np.array([kx, 0.0, 0.0, 0.0]) - ki * c_ic  # F_b = kx x - ki ic
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, :] = c_fb / m  # x'' = (F_b + f)/m
    A[2, 0] = Ki * As / Ti  # xi' = (Ki As x - xi)/Ti
    A[2, 2] = -1.0 / Ti
    A[3, 0] = As / Td  # xd' = (As x - xd)/Td
    A[3, 3] = -1.0 / Td
    B = np.array([0.0, 1.0 / m, 0.0, 0.0])
    return A, B, c_ic, c_fb


def equivalent(kb, cb):
    """2-state spring-damper m x'' + cb x' + kb x = f; bearing force F_b = -kb x - cb x'."""
    A = np.array([[0.0, 1.0], [-kb / m, -cb / m]])
    B = np.array([0.0, 1.0 / m])
    return A, B, np.array([-kb, -cb])


def augment(A, B):
    """Append the 2-state generator of each tone; f = sum amp * s_i enters through B."""
    n = A.shape[0]
    Z = np.zeros((n + 2 * len(TONES),) * 2)
    Z[:n, :n] = A
    z0 = np.zeros(Z.shape[0])
    for i, (amp, f, p) in enumerate(TONES):
        w, j = 2 * math.pi * f, n + 2 * i
        Z[j, j + 1], Z[j + 1, j] = w, -w
        Z[:n, j] = B * amp
        z0[j], z0[j + 1] = math.sin(p), math.cos(p)
    return Z, z0


def excitation(t):
    return sum(a * np.sin(2 * math.pi * f * t + p) for a, f, p in TONES)


def exact(A, B):
    """z(t_k) = expm(A t_k) z0 for every output time (one expm per row, no accumulation)."""
    Z, z0 = augment(A, B)
    t = np.arange(N_OUT + 1) / 1e4  # k/1e4: the double nearest to k DT
    zs = np.array([sla.expm(Z * tk) @ z0 for tk in t])
    # the same by stepping with expm(A dt): agreement shows the round-off level
    E, z, step = sla.expm(Z * DT), z0.copy(), [z0]
    for _ in range(N_OUT):
        z = E @ z
        step.append(z)
    return t, zs[:, : A.shape[0]], np.array(step)[:, : A.shape[0]]


def modal(A, B, t):
    """Cross-check (a): steady state from the frequency response plus the free transient."""
    zp = np.zeros((len(t), A.shape[0]))
    zp0 = np.zeros(A.shape[0])
    for amp, f, p in TONES:
        w = 2 * math.pi * f
        # amp sin(w t + p) = Re(F e^{j w t}) with F = -j amp e^{j p}
        X = np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B * (-1j * amp * np.exp(1j * p)))
        zp += np.real(np.outer(np.exp(1j * w * t), X))
        zp0 += np.real(X)
    zh = np.array([sla.expm(A * tk) @ (-zp0) for tk in t])  # z(0) = 0
    return zp + zh


def lsim_check(A, B, states_exact):
    """Cross-check (b): scipy.signal.lsim (first-order-hold input) at 1e-6 s."""
    fine = 100  # 1e-6 s
    tf = np.arange(N_OUT * fine + 1) / 1e6
    n = A.shape[0]
    sys = sig.StateSpace(A, B.reshape(n, 1), np.eye(n), np.zeros((n, 1)))
    _, _, xs = sig.lsim(sys, excitation(tf), tf)
    return np.max(np.abs(xs[::fine] - states_exact), axis=0)


def eq14(kb_As=As, w=2 * math.pi * 50, ti=Ti, td=Td, k_x=kx):
    """Equivalent stiffness and damping, Eq. 14."""
    g = ki * kb_As * Aa
    kb = g * (Kp + Ki / (1 + ti**2 * w**2) + Kd * td * w**2 / (1 + td**2 * w**2)) - k_x
    cb = g * (Kd / (1 + td**2 * w**2) - Ki * ti / (1 + ti**2 * w**2))
    return kb, cb


def nonlinear_law():
    """Eq. 10 with i0 = 0: F = k[(I0-ic)^2/(d0-x)^2 - (I0+ic)^2/(d0+x)^2], k = mu0 A N^2/4.
    Choose d0 = 0.5 mm, I0 = d0 kx/ki, mu0 A N^2 = ki d0^2/I0; then analytically
    dF/dx = mu0AN^2 I0^2/d0^3 = ki I0/d0 = kx and dF/dic = -mu0AN^2 I0/d0^2 = -ki.
    Checked with mpmath's high-precision numerical derivative (50 digits)."""
    mpmath.mp.dps = 50
    d0 = mpmath.mpf("0.5e-3")
    I0 = d0 * mpmath.mpf(kx) / mpmath.mpf(ki)
    k = mpmath.mpf(ki) * d0**2 / I0 / 4

    def F(x, ic):
        return k * ((I0 - ic) ** 2 / (d0 - x) ** 2 - (I0 + ic) ** 2 / (d0 + x) ** 2)

    dfdx = mpmath.diff(lambda x: F(x, 0), 0)
    dfdi = mpmath.diff(lambda i: F(0, i), 0)
    samples = [(x, ic, F(mpmath.mpf(x), mpmath.mpf(ic))) for x, ic in
               [(1e-4, 0.0), (-2e-4, 0.0), (0.0, 0.5), (1e-4, 0.3), (-1e-4, -1.0)]]
    return float(d0), float(I0), float(4 * k), float(dfdx), float(dfdi), samples


def char_poly():
    """(m s^2 - kx)(1 + Ti s)(1 + Td s) + K [Kp (1+Ti s)(1+Td s) + Ki (1+Td s) + Kd s (1+Ti s)].
    numpy coefficient order: highest power first."""
    pi_, pd = [Ti, 1.0], [Td, 1.0]
    den = np.polymul(pi_, pd)
    num = np.polyadd(np.polyadd(Kp * den, Ki * np.array(pd)), Kd * np.polymul([1.0, 0.0], pi_))
    return np.polyadd(np.polymul([m, 0.0, -kx], den), K * num)


def fmt(v):
    return repr(float(v))


def write_csv(name, header, cols, comment):
    with open(os.path.join(HERE, name), "w") as f:
        for line in comment.strip("\n").split("\n"):
            f.write(("# " + line).rstrip() + "\n")
        f.write(",".join(header) + "\n")
        for row in zip(*cols):
            f.write(",".join(fmt(v) for v in row) + "\n")


def main():
    versions = f"numpy {np.__version__}, scipy {scipy.__version__}, mpmath {mpmath.__version__}"
    A, B, c_ic, c_fb = closed_loop()

    # ---- exact PID-loop response ----
    t, xs, xs_step = exact(A, B)
    ic, fb = xs @ c_ic, xs @ c_fb
    peak = np.max(np.abs(xs[:, 0]))
    d_step = np.max(np.abs(xs_step - xs), axis=0)
    d_modal = np.max(np.abs(modal(A, B, t) - xs), axis=0)
    d_lsim = lsim_check(A, B, xs)
    hdr = f"""sdof_amb_response.csv: exact LTI response of the SDOF AMB with PID control (paper III.B,
Table 1, Eq. 11, 13, 21), generated by sdof_amb.py ({versions}).
m x'' = F_b + f(t); F_b = kx x - ki ic; ic = Aa Gc(s) As x; Gc = Kp + Ki/(1+Ti s) + Kd s/(1+Td s);
f(t) = 100[sin(2pi10t - pi/6) + sin(2pi50t) + sin(2pi100t + pi/6)] N; all states zero at t = 0.
m=50 Kp=0.25 Ki=5 Ti=1.5915 Kd=0.001 Td=0.0016 As=3.33e4 Aa=4 ki=133 kx=8.9e5 (SI), Ts=Ta=0.
Values: z(t) = expm(A t) z0 of the closed loop augmented with exact sinusoid generators.
Cross-checks, max |difference| in x: stepping expm(A dt) {d_step[0]:.3e} m; steady state +
transient {d_modal[0]:.3e} m; scipy lsim at 1e-6 s {d_lsim[0]:.3e} m (peak |x| = {peak:.6e} m).
Columns: t [s], x [m], xdot [m/s], ic [A] control current, force [N] = F_b bearing force on rotor."""
    write_csv("sdof_amb_response.csv", ["t", "x", "xdot", "ic", "force"],
              [t, xs[:, 0], xs[:, 1], ic, fb], hdr)

    # ---- equivalent spring-damper at 50 Hz ----
    kb, cb = eq14()
    Ae, Be, c_fe = equivalent(kb, cb)
    _, xe, xe_step = exact(Ae, Be)
    fe = xe @ c_fe
    peak_e = np.max(np.abs(xe[:, 0]))
    de_modal = np.max(np.abs(modal(Ae, Be, t) - xe), axis=0)
    de_lsim = lsim_check(Ae, Be, xe)
    diff = np.abs(xe[:, 0] - xs[:, 0])
    k_max = int(np.argmax(diff))
    hdr = f"""sdof_amb_equivalent.csv: response of the equivalent spring-damper model of the same SDOF
rotor, m x'' + c_b x' + k_b x = f(t), x(0) = x'(0) = 0, generated by sdof_amb.py ({versions}).
k_b = {kb!r} N/m, c_b = {cb!r} N s/m from Eq. 14 at w = 2 pi 50 rad/s:
k_b = ki As Aa (Kp + Ki/(1+Ti^2w^2) + Kd Td w^2/(1+Td^2w^2)) - kx, c_b = ki As Aa (Kd/(1+Td^2w^2) - Ki Ti/(1+Ti^2w^2)).
f(t) as in sdof_amb_response.csv. Values: exact expm of the system augmented with sinusoid generators.
Cross-checks, max |difference| in x: steady state + transient {de_modal[0]:.3e} m; lsim 1e-6 s {de_lsim[0]:.3e} m.
Columns: t [s], x [m], xdot [m/s], force [N] = -k_b x - c_b xdot, the bearing force on the rotor."""
    write_csv("sdof_amb_equivalent.csv", ["t", "x", "xdot", "force"],
              [t, xe[:, 0], xe[:, 1], fe], hdr)

    # ---- poles ----
    cp = char_poly()
    roots = np.roots(cp)
    roots = roots[np.lexsort((roots.imag, roots.real))]
    eig = np.linalg.eigvals(A)
    d_eig = max(min(abs(r - e) for e in eig) / abs(r) for r in roots)
    wn = np.abs(roots)
    zeta = -roots.real / wn
    hdr = f"""sdof_amb_poles.csv: closed-loop poles of the SDOF AMB PID loop (Table 1), by sdof_amb.py ({versions}).
Roots (numpy.roots) of the characteristic polynomial, i.e. m s^2 - kx + ki As Aa Gc(s) = 0 times (1+Ti s)(1+Td s):
(m s^2 - kx)(1+Ti s)(1+Td s) + ki As Aa [Kp(1+Ti s)(1+Td s) + Ki(1+Td s) + Kd s(1+Ti s)] = 0,
coefficients s^4..s^0: {', '.join(repr(float(c)) for c in cp)}.
Cross-check: eigenvalues of the 4-state closed-loop matrix agree to {d_eig:.1e} (relative).
Columns: real [1/s], imag [rad/s], wn = |s| [rad/s], zeta = -real/|s|; sorted by real part, then imag."""
    write_csv("sdof_amb_poles.csv", ["real", "imag", "wn", "zeta"],
              [roots.real, roots.imag, wn, zeta], hdr)

    # ---- what the paper's printed k_b, c_b imply ----
    variants = [
        ("Table 1 as given, w = 2 pi 50", eq14()),
        ("w = 314 rad/s", eq14(w=314.0)),
        ("Ti = 1.6 (Ti rounded)", eq14(ti=1.6)),
        ("Ti = 1/(2 pi 0.1) = 1.59155", eq14(ti=1 / (2 * math.pi * 0.1))),
        ("As = 1e5/3 = 3.3333e4 V/m (3.33e4 a rounding of 1/30 V/um)", eq14(kb_As=1e5 / 3)),
        ("As = 1e5/3 and w = 314 rad/s", eq14(kb_As=1e5 / 3, w=314.0)),
    ]
    d0, I0, mu0AN2, dfdx, dfdi, samples = nonlinear_law()

    with open(os.path.join(HERE, "sdof_amb.toml"), "w") as f:
        f.write(f"""# sdof_amb.toml: scalar reference values of the SDOF magnetic bearing (paper III.B, Table 1),
# generated by sdof_amb.py ({versions}). Regenerate: python3 tests/reference/sdof_amb.py
# Model and derivations: see the docstring of sdof_amb.py and README.md. SI units throughout.

[parameters]  # Table 1; sensor and amplifier time constants zero
m = {m!r}
Kp = {Kp!r}
Ki = {Ki!r}
Ti = {Ti!r}
Kd = {Kd!r}
Td = {Td!r}
As = {As!r}
Aa = {Aa!r}
ki = {ki!r}
kx = {kx!r}

[equivalent]  # Eq. 14 at w = 2 pi 50 rad/s
omega = {2 * math.pi * 50!r}
k_b = {kb!r}  # N/m; the paper prints 5.779e6
c_b = {cb!r}  # N s/m; the paper prints 1.359e4
k_b_relative_to_paper = {kb / 5.779e6 - 1!r}
c_b_relative_to_paper = {cb / 1.359e4 - 1!r}
# What reproduces the printed values (k_b, c_b for each variant of the inputs):
""")
        for name, (k_, c_) in variants:
            f.write(f"#   {name:62s} k_b = {k_:.6e}  c_b = {c_:.6e}\n")
        f.write(f"""# Rounding omega to 314 rad/s moves k_b the wrong way (5.7707e6) and Ti (1.6 or 1.59155)
# changes it by a few N/m: the Ki term is ~2e-5 of Gc at 50 Hz. Neither explains the printed
# 5.779e6 (+0.12%). With As = 1e5/3 V/m (3.33e4 read as a rounding of 33 333 V/m) both printed
# values are reproduced to their four digits (5.779e6, 1.359e4), so the paper most probably
# evaluated Eq. 14 with As = 3.3333e4. With Table 1's As = 3.33e4: k_b = 5.7725e6, c_b = 1.3578e4.

[response]  # sdof_amb_response.csv (exact) vs sdof_amb_equivalent.csv, on 0 <= t <= 0.2 s
peak_x_exact = {float(peak)!r}  # m, max |x| of the PID-loop response
peak_x_equivalent = {float(peak_e)!r}  # m, max |x| of the spring-damper response
max_abs_difference = {float(diff[k_max])!r}  # m, max_k |x_eq(t_k) - x_exact(t_k)|
t_of_max_difference = {float(t[k_max])!r}  # s
relative_difference = {float(diff[k_max] / peak)!r}  # max_abs_difference / peak_x_exact
peak_x_exact_last_period = {float(np.max(np.abs(xs[t >= 0.1, 0])))!r}  # m, max |x| on 0.1..0.2 s
relative_difference_last_period = {float(np.max(diff[t >= 0.1]) / peak)!r}  # on 0.1..0.2 s
# Cross-checks of the exact PID-loop response, max |difference| per state [x, x', xi, xd]:
#   stepping with expm(A dt):        {', '.join(f'{v:.2e}' for v in d_step)}
#   steady state + free transient:   {', '.join(f'{v:.2e}' for v in d_modal)}
#   scipy.signal.lsim at 1e-6 s:     {', '.join(f'{v:.2e}' for v in d_lsim)}
# lsim interpolates the input linearly (first-order hold): its error is O((w dt)^2), ~3e-8 of
# the 100 Hz tone at dt = 1e-6 s; observed in x: {d_lsim[0] / peak:.1e} of the peak.

[poles]  # sdof_amb_poles.csv; characteristic polynomial coefficients, s^4 first
char_poly = [{', '.join(repr(float(c)) for c in cp)}]
stable = {str(bool(np.all(roots.real < 0))).lower()}

[nonlinear_law]
# Eq. 10 with i0 = 0: F = k[(I0 - ic)^2/(d0 - x)^2 - (I0 + ic)^2/(d0 + x)^2], k = mu0 A N^2 / 4
# (force on the rotor along +x). With d0 = 0.5e-3 m, I0 = d0 kx/ki, mu0AN^2 = ki d0^2/I0 the
# slopes at (0, 0) are analytically +kx and -ki; checked with mpmath.diff at 50 digits.
delta0 = {d0!r}
I0 = {I0!r}
mu0AN2 = {mu0AN2!r}
dF_dx = {dfdx!r}  # = kx
dF_dic = {dfdi!r}  # = -ki
# sample points of the nonlinear law with these constants: [x (m), ic (A), F (N)]
samples = [
""")
        for x, i_, F in samples:
            f.write(f"  [{x!r}, {i_!r}, {float(F)!r}],\n")
        f.write("]\n")

    print(f"k_b = {kb:.6e}, c_b = {cb:.6e}")
    print(f"peak exact {peak:.6e}, equivalent {peak_e:.6e}, max diff {diff[k_max]:.6e} "
          f"({diff[k_max] / peak:.3%}) at t = {t[k_max]:.4f}")
    print("checks x:", d_step[0], d_modal[0], d_lsim[0], "eq:", de_modal[0], de_lsim[0])
    for r in roots:
        print("pole", r, abs(r), -r.real / abs(r))
    print("slopes", dfdx, dfdi)
    for name, (k_, c_) in variants:
        print(f"{name:62s} {k_:.6e} {c_:.6e}")


if __name__ == "__main__":
    main()
