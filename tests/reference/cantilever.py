#!/usr/bin/env python3
"""Timoshenko cantilever references -> cantilever.toml.

Part 1, statics of a clamped-free solid circular steel beam (E = 2.1e11, G = 8.1e10, d = 0.05,
L = 0.8), loads at the free end:
  nu = E/(2G) - 1,  Cowper's shear factor for a solid circle kappa = 6(1+nu)/(7+6nu),
  A = pi d^2/4, I = pi d^4/64, J = pi d^4/32 (polar = torsion constant of a solid circle)
  tip load P = 100:  deflection  P L^3/(3EI) + P L/(kappa G A)
                     section rotation  P L^2/(2EI)  (the centreline slope is larger by P/(kappa G A))
  axial N = 1e4:     N L/(E A);    torque T = 50:  T L/(G J)
  Cross-check: one standard Timoshenko element, clamped at one end, gives exactly the same tip
  values (the element is exact for end loads).

Part 2, first bending frequency of the paper's rotating cantilever (section III.A, at rest):
  E = 211e9, nu = 0.3 (G = E/(2(1+nu))), rho = 7810, d = 0.022, L = 1.5, kappa as above.
  (a) Euler-Bernoulli: f1 = 1.8751^2/(2 pi) sqrt(E I/(rho A L^4)), 1.8751 = beta1 L the first
      root of cos(bL) cosh(bL) = -1 (also solved here to full precision).
  (b) Exact Timoshenko: the ODEs  E I psi'' + kappa G A (w' - psi) + rho I w^2 psi = 0,
      kappa G A (w'' - psi') + rho A w^2 w = 0  as a first-order system y' = B(w) y,
      y = [w, w', psi, psi']; clamped at 0 (w = psi = 0), free at L (E I psi' = 0 and
      kappa G A (w' - psi) = 0): det of the 2x2 block of expm(B L) = 0, solved with mpmath
      at 80 digits (the determinant cancels catastrophically in doubles).
  (c) FE: 40 Timoshenko elements with consistent translational and rotary mass (formulas below).
  (d) Lumped, as mbd lumps a shaft: 20 elements; massless Timoshenko beams between nodes;
      each element puts m_e/2 and half its diametral moment about its own centre,
      m_e (3 (R^2 + r^2) + L_e^2)/12 / 2, on each of its two end nodes; node 0 clamped.
  Each FE model: generalised eigenproblem K v = w^2 M v over the free nodes' lateral and
  rotational DOFs in one plane.

Timoshenko element (length l, phi = 12 E I/(kappa G A l^2)), DOFs [w1, th1, w2, th2]:
  K = E I/(l^3 (1+phi)) [[12, 6l, -12, 6l], [6l, (4+phi) l^2, -6l, (2-phi) l^2],
                         [-12, -6l, 12, -6l], [6l, (2-phi) l^2, -6l, (4+phi) l^2]]
  consistent mass (Przemieniecki; Friedman & Kosmatka 1993), translational part
  rho A l/(1+phi)^2 times
    m11 = 13/35 + 7phi/10 + phi^2/3        m12 = (11/210 + 11phi/120 + phi^2/24) l
    m13 = 9/70 + 3phi/10 + phi^2/6         m14 = -(13/420 + 3phi/40 + phi^2/24) l
    m22 = (1/105 + phi/60 + phi^2/120) l^2 m24 = -(1/140 + phi/60 + phi^2/120) l^2
    m33 = m11, m34 = -m12, m23 = -m14, m44 = m22
  and rotary part rho I/((1+phi)^2 l) times
    r11 = 6/5, r12 = (1/10 - phi/2) l, r13 = -6/5, r14 = r12,
    r22 = (2/15 + phi/6 + phi^2/3) l^2, r23 = -r12, r24 = (-1/30 - phi/6 + phi^2/6) l^2,
    r33 = 6/5, r34 = -r12, r44 = r22.
  (phi = 0 gives the Euler-Bernoulli consistent matrices rho A l/420 [156, 22l, 54, -13l, ...].)

Run from the repository root:  python3 tests/reference/cantilever.py
"""
import math
import os

import mpmath
import numpy as np
import scipy
import scipy.linalg as sla
from scipy.optimize import brentq

HERE = os.path.dirname(os.path.abspath(__file__))


def kappa_cowper(nu):
    return 6 * (1 + nu) / (7 + 6 * nu)


def k_elem(E, G, kap, A, I, l):
    phi = 12 * E * I / (kap * G * A * l * l)
    c = E * I / (l**3 * (1 + phi))
    return c * np.array([
        [12, 6 * l, -12, 6 * l],
        [6 * l, (4 + phi) * l * l, -6 * l, (2 - phi) * l * l],
        [-12, -6 * l, 12, -6 * l],
        [6 * l, (2 - phi) * l * l, -6 * l, (4 + phi) * l * l]])


def m_elem(E, G, kap, A, I, rho, l):
    phi = 12 * E * I / (kap * G * A * l * l)
    p = phi
    m11 = 13 / 35 + 7 * p / 10 + p * p / 3
    m12 = (11 / 210 + 11 * p / 120 + p * p / 24) * l
    m13 = 9 / 70 + 3 * p / 10 + p * p / 6
    m14 = -(13 / 420 + 3 * p / 40 + p * p / 24) * l
    m22 = (1 / 105 + p / 60 + p * p / 120) * l * l
    m24 = -(1 / 140 + p / 60 + p * p / 120) * l * l
    Mt = np.array([[m11, m12, m13, m14], [m12, m22, -m14, m24],
                   [m13, -m14, m11, -m12], [m14, m24, -m12, m22]])
    r12 = (1 / 10 - p / 2) * l
    r22 = (2 / 15 + p / 6 + p * p / 3) * l * l
    r24 = (-1 / 30 - p / 6 + p * p / 6) * l * l
    Mr = np.array([[6 / 5, r12, -6 / 5, r12], [r12, r22, -r12, r24],
                   [-6 / 5, -r12, 6 / 5, -r12], [r12, r24, -r12, r22]])
    return rho * A * l / (1 + p) ** 2 * Mt + rho * I / ((1 + p) ** 2 * l) * Mr


def assemble(n, l, ke, me=None, lumped=None):
    """n elements, node 0 clamped; returns K, M over DOFs [w1, th1, ..., wn, thn]."""
    N = 2 * (n + 1)
    K, Mm = np.zeros((N, N)), np.zeros((N, N))
    for e in range(n):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        if me is not None:
            Mm[s, s] += me
    if lumped is not None:  # (mass, diametral inertia) on each end node of every element
        m_half, j_half = lumped
        for e in range(n):
            for node in (e, e + 1):
                Mm[2 * node, 2 * node] += m_half
                Mm[2 * node + 1, 2 * node + 1] += j_half
    return K[2:, 2:], Mm[2:, 2:]


def freqs(K, Mm, count=2):
    w2 = sla.eigh(K, Mm, eigvals_only=True)
    return [math.sqrt(v) / (2 * math.pi) for v in w2[:count]]


def statics():
    E, G, d, L = 2.1e11, 8.1e10, 0.05, 0.8
    P, N, T = 100.0, 1e4, 50.0
    nu = E / (2 * G) - 1
    kap = kappa_cowper(nu)
    A, I, J = math.pi * d**2 / 4, math.pi * d**4 / 64, math.pi * d**4 / 32
    bend, shear = P * L**3 / (3 * E * I), P * L / (kap * G * A)
    rot = P * L**2 / (2 * E * I)
    # cross-check: one clamped Timoshenko element, tip load P
    Kt = k_elem(E, G, kap, A, I, L)[2:, 2:]
    u = np.linalg.solve(Kt, [P, 0.0])
    check = max(abs(u[0] / (bend + shear) - 1), abs(u[1] / rot - 1))
    # tip moment M0 = 1: rotation L/(EI), deflection L^2/(2EI) (compliance, for beam tests)
    c_mm = np.linalg.solve(Kt, [0.0, 1.0])
    return dict(E=E, G=G, nu=nu, kappa=kap, d=d, L=L, A=A, I=I, J=J, P=P, N=N, T=T,
                tip_deflection=bend + shear, bending_part=bend, shear_part=shear,
                tip_rotation=rot, axial_extension=N * L / (E * A), twist=T * L / (G * J),
                element_check=check,
                moment_compliance=[L**2 / (2 * E * I), L / (E * I)],
                moment_check=max(abs(c_mm[0] / (L**2 / (2 * E * I)) - 1),
                                 abs(c_mm[1] / (L / (E * I)) - 1)))


def timoshenko_exact(E, G, kap, A, I, rho, L, f0):
    """Root near f0 (Hz) of the clamped-free Timoshenko frequency determinant. The shear
    branch grows like exp(L sqrt(kappa G A/(E I))) ~ 1e69 here, so the determinant cancels
    catastrophically in doubles: evaluate it with mpmath at 80 digits."""
    mpmath.mp.dps = 80
    E, G, kap, A, I, rho, L = (mpmath.mpf(v) for v in (E, G, kap, A, I, rho, L))
    kga = kap * G * A

    def det(f):
        w2 = (2 * mpmath.pi * f) ** 2
        # y = [w, w', psi, psi']: w'' = psi' - rho A w^2 w/(kGA),
        # psi'' = (-kGA (w' - psi) - rho I w^2 psi)/(E I)
        B = mpmath.matrix([[0, 1, 0, 0],
                           [-rho * A * w2 / kga, 0, 0, 1],
                           [0, 0, 0, 1],
                           [0, -kga / (E * I), (kga - rho * I * w2) / (E * I), 0]])
        T = mpmath.expm(B * L)
        # y(0) = [0, a1, 0, a2] (columns 1, 3); free end: psi'(L) = 0, w'(L) - psi(L) = 0
        return T[3, 1] * (T[1, 3] - T[2, 3]) - T[3, 3] * (T[1, 1] - T[2, 1])
    return float(mpmath.findroot(det, mpmath.mpf(f0)))


def dynamics():
    E, nu, rho, d, L = 211e9, 0.3, 7810.0, 0.022, 1.5
    G = E / (2 * (1 + nu))
    kap = kappa_cowper(nu)
    R = d / 2
    A, I = math.pi * d**2 / 4, math.pi * d**4 / 64
    beta = brentq(lambda b: math.cos(b) * math.cosh(b) + 1, 1.5, 2.5, xtol=1e-15)
    c = math.sqrt(E * I / (rho * A * L**4)) / (2 * math.pi)
    f_eb = 1.8751**2 * c
    f_eb_exact = beta**2 * c
    f_timo = timoshenko_exact(E, G, kap, A, I, rho, L, f_eb)
    out = dict(E=E, nu=nu, G=G, rho=rho, d=d, L=L, kappa=kap, A=A, I=I, beta1L=beta,
               f1_euler_bernoulli=f_eb, f1_euler_bernoulli_exact_root=f_eb_exact,
               f1_timoshenko_exact=f_timo)
    for n in (40, 80):  # consistent-mass Timoshenko FE, and its convergence
        l = L / n
        K, Mm = assemble(n, l, k_elem(E, G, kap, A, I, l), m_elem(E, G, kap, A, I, rho, l))
        out[f"fe{n}"] = freqs(K, Mm)
    n = 20
    l = L / n
    m_e = rho * A * l
    j_e = m_e * (3 * (R**2 + 0.0**2) + l**2) / 12  # diametral moment about the element centre
    K, Mm = assemble(n, l, k_elem(E, G, kap, A, I, l), lumped=(m_e / 2, j_e / 2))
    out["lumped20"] = freqs(K, Mm)
    K, Mm = assemble(n, l, k_elem(E, G, kap, A, I, l), lumped=(m_e / 2, 0.0))
    # no rotary inertia: the rotation DOFs are massless, condense them out
    Kc = K[0::2, 0::2] - K[0::2, 1::2] @ np.linalg.solve(K[1::2, 1::2], K[1::2, 0::2])
    out["lumped20_no_rotary"] = freqs(Kc, Mm[0::2, 0::2])
    out["lumped_node_mass"] = m_e  # interior node (two halves); tip node m_e/2
    out["lumped_node_inertia"] = j_e  # interior node; tip node j_e/2
    return out


def main():
    s, dyn = statics(), dynamics()
    r = repr
    txt = f"""# cantilever.toml: Timoshenko cantilever references, generated by cantilever.py
# (numpy {np.__version__}, scipy {scipy.__version__}, mpmath {mpmath.__version__}). Regenerate: python3 tests/reference/cantilever.py
# Formulas: docstring of cantilever.py and README.md. SI units; clamped at x = 0, free at x = L.

[statics]  # solid circular steel beam, loads at the free end
E = {r(s['E'])}
G = {r(s['G'])}
nu = {r(s['nu'])}  # E/(2G) - 1
kappa = {r(s['kappa'])}  # Cowper, solid circle: 6(1+nu)/(7+6nu)
diameter = {r(s['d'])}
length = {r(s['L'])}
area = {r(s['A'])}  # pi d^2/4
second_moment = {r(s['I'])}  # pi d^4/64
polar_moment = {r(s['J'])}  # pi d^4/32, torsion constant
tip_load = {r(s['P'])}  # N, transverse
tip_deflection = {r(s['tip_deflection'])}  # m, P L^3/(3EI) + P L/(kappa G A)
bending_part = {r(s['bending_part'])}  # m, P L^3/(3EI)
shear_part = {r(s['shear_part'])}  # m, P L/(kappa G A)
tip_rotation = {r(s['tip_rotation'])}  # rad, section rotation P L^2/(2EI)
centreline_slope = {r(s['tip_rotation'] + s['P'] / (s['kappa'] * s['G'] * s['A']))}  # rad, dw/dx = P L^2/(2EI) + P/(kappa G A)
axial_load = {r(s['N'])}  # N
axial_extension = {r(s['axial_extension'])}  # m, N L/(E A)
torque = {r(s['T'])}  # N m
twist = {r(s['twist'])}  # rad, T L/(G J)
# unit tip moment: deflection L^2/(2EI), rotation L/(EI)
moment_compliance = [{r(s['moment_compliance'][0])}, {r(s['moment_compliance'][1])}]
# one Timoshenko element reproduces the tip values to {max(s['element_check'], s['moment_check']):.1e} (relative)

[rotating_cantilever]  # the paper's section III.A shaft, at rest (no spin)
E = {r(dyn['E'])}
nu = {r(dyn['nu'])}
G = {r(dyn['G'])}  # E/(2(1+nu))
rho = {r(dyn['rho'])}
diameter = {r(dyn['d'])}
length = {r(dyn['L'])}
kappa = {r(dyn['kappa'])}  # Cowper, 6(1+nu)/(7+6nu)
area = {r(dyn['A'])}
second_moment = {r(dyn['I'])}
beta1L = {r(dyn['beta1L'])}  # first root of cos(b) cosh(b) = -1
f1_euler_bernoulli = {r(dyn['f1_euler_bernoulli'])}  # Hz, 1.8751^2/(2pi) sqrt(EI/(rho A L^4))
f1_euler_bernoulli_exact_root = {r(dyn['f1_euler_bernoulli_exact_root'])}  # Hz, with beta1L above
f1_timoshenko_exact = {r(dyn['f1_timoshenko_exact'])}  # Hz, root of the exact Timoshenko frequency equation
f1_timoshenko_fe40 = {r(dyn['fe40'][0])}  # Hz, 40 elements, consistent + rotary mass
f2_timoshenko_fe40 = {r(dyn['fe40'][1])}  # Hz, second bending mode
f1_timoshenko_fe80 = {r(dyn['fe80'][0])}  # Hz, 80 elements (convergence)
# Lumped as mbd lumps a shaft: 20 elements, massless Timoshenko beams, per element m_e/2 and
# m_e (3 R^2 + L_e^2)/24 on each end node; node 0 clamped. What mbd's model should reproduce
# from its Jacobian (non-rotating; spin splits it into forward and backward whirl).
lumped_elements = 20
lumped_node_mass = {r(dyn['lumped_node_mass'])}  # kg, interior node (tip node half of it)
lumped_node_inertia = {r(dyn['lumped_node_inertia'])}  # kg m^2, diametral, interior node (tip half)
f1_lumped20 = {r(dyn['lumped20'][0])}  # Hz
f2_lumped20 = {r(dyn['lumped20'][1])}  # Hz
f1_lumped20_no_rotary = {r(dyn['lumped20_no_rotary'][0])}  # Hz, same without the nodal diametral inertia
"""
    with open(os.path.join(HERE, "cantilever.toml"), "w") as f:
        f.write(txt)
    for key in ("tip_deflection", "bending_part", "shear_part", "tip_rotation",
                "axial_extension", "twist", "element_check", "moment_check", "kappa"):
        print(key, s[key])
    for key, v in dyn.items():
        print(key, v)


if __name__ == "__main__":
    main()
