"""The exact layered-strip oracle against closed forms written here, independently of its code."""

import math

import numpy as np
import pytest
import scipy.optimize

from beamdamp.beam1d import Beam1D
from beamdamp.analyses.modal import solve_modes as solve_1d
from beamdamp.plane2d.exact import Layer, strip_modes

E, NU, RHO = 70e9, 0.3, 2700.0


def rayleigh_lamb_root(k, h, omega_guess):
    """Plane-strain Rayleigh–Lamb root of a free plate of thickness h nearest omega_guess, from the
    symmetric or antisymmetric dispersion relation (whichever vanishes there):
      (q^2 - k^2)^2 sin(p d) cos(q d) + 4 k^2 p q cos(p d) sin(q d) = 0     (antisymmetric)
      (q^2 - k^2)^2 cos(p d) sin(q d) + 4 k^2 p q sin(p d) cos(q d) = 0     (symmetric)
    d = h/2, p^2 = omega^2/c_L^2 - k^2, q^2 = omega^2/c_T^2 - k^2."""
    G = E / (2 * (1 + NU))
    lam = E * NU / ((1 + NU) * (1 - 2 * NU))
    cL2, cT2, d = (lam + 2 * G) / RHO, G / RHO, h / 2

    def relation(omega, symmetric):
        p = np.sqrt(complex(omega**2 / cL2 - k**2))
        q = np.sqrt(complex(omega**2 / cT2 - k**2))
        if symmetric:
            F = (q**2 - k**2) ** 2 * np.cos(p * d) * np.sin(q * d) + 4 * k**2 * p * q * np.sin(p * d) * np.cos(q * d)
        else:
            F = (q**2 - k**2) ** 2 * np.sin(p * d) * np.cos(q * d) + 4 * k**2 * p * q * np.cos(p * d) * np.sin(q * d)
        return F.real + F.imag          # one of the two is zero on either side of the wave speeds

    roots = []
    for symmetric in (False, True):
        a, b = omega_guess * 0.999, omega_guess * 1.001
        if relation(a, symmetric) * relation(b, symmetric) < 0:
            roots.append(scipy.optimize.brentq(lambda w: relation(w, symmetric), a, b, xtol=1e-13 * b))
    assert roots, "no Rayleigh–Lamb root within 0.1 % of the oracle's"
    return min(roots, key=lambda r: abs(r - omega_guess))


def test_homogeneous_thick_strip_is_rayleigh_lamb():
    h, L = 0.1, 1.0
    modes = strip_modes([Layer.from_E(h, E=E, nu=NU, density=RHO)], L, "strain", n_modes=5)
    assert [(m.n, m.branch) for m in modes][:3] == [(1, 0), (2, 0), (3, 0)]
    assert any(m.branch == 1 for m in modes)         # a second branch (extensional) is among them
    for m in modes:
        omega = 2 * math.pi * m.frequency_hz
        assert omega == pytest.approx(rayleigh_lamb_root(m.n * math.pi / L, h, omega), rel=1e-10)


@pytest.mark.parametrize("plane, E_eff", [("stress", E), ("strain", E / (1 - NU**2))])
def test_thin_strip_tends_to_euler_bernoulli(plane, E_eff):
    h, L = 2e-3, 1.0
    modes = strip_modes([Layer.from_E(h, E=E, nu=NU, density=RHO)], L, plane, n_modes=3)
    for m in modes:
        k = m.n * math.pi / L
        f_eb = k**2 * math.sqrt(E_eff * h**2 / (12 * RHO)) / (2 * math.pi)
        # Timoshenko/Rayleigh corrections lower f by O((k h)^2)
        assert 0 < 1 - m.frequency_hz / f_eb < (k * h) ** 2


def test_thickness_shear_family_is_uniform_along_x():
    """n = 0: u = U(z) uniform in x, shear waves between free surfaces: f_j = j c_T / (2 h)."""
    h, L = 0.01, 0.02          # a short strip: few wavenumbers below f_max
    layer = Layer.from_E(h, E=E, nu=NU, density=RHO)
    c_T = math.sqrt(layer.G / RHO)
    f_max = 2.5 * c_T / (2 * h)
    shear = [m for m in strip_modes([layer], L, "stress", f_max=f_max) if m.n == 0]
    assert [m.frequency_hz for m in shear] == pytest.approx([c_T / (2 * h), 2 * c_T / (2 * h)], rel=1e-12)


def test_constant_loss_factor_of_a_homogeneous_viscoelastic_strip():
    """Every modulus scales by (1 + i eta) and the density does not: lambda = lambda_elastic (1 + i eta)
    exactly, for every mode (checks the continuation from the elastic roots)."""
    eta = 0.4
    G = E / (2 * (1 + NU))
    elastic = strip_modes([Layer(0.02, G, NU, RHO)], 0.2, "stress", n_modes=6)
    damped = strip_modes([Layer(0.02, G * (1 + 1j * eta), NU, RHO)], 0.2, "stress", n_modes=6)
    for a, b in zip(elastic, damped):
        assert (a.n, a.branch) == (b.n, b.branch)
        assert b.eigenvalue == pytest.approx(a.eigenvalue * (1 + 1j * eta), rel=1e-9)


AL = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)


def beam1d_modes(h_core, G, rho_core, length, n_modes):
    beam = Beam1D(length=length, width=0.01, h_bottom=1e-3, h_core=h_core, h_top=1e-3, E_bottom=70e9,
                  E_top=70e9, rho_bottom=2700, rho_core=rho_core, rho_top=2700, support="simply-supported",
                  n_elements=100)
    return solve_1d(beam, G, n_modes)


def test_thin_core_sandwich_agrees_with_the_mead_markus_beam():
    """A 0.2 mm viscoelastic core: the 1D layerwise model's kinematics hold; what it leaves out (face
    shear and rotary inertia, core normal and axial stresses) is O((k h)^2) ~ 1e-4 here."""
    G = 1e6 * (1 + 0.5j)
    exact = strip_modes([AL, Layer(0.2e-3, G, 0.45, 1000.0), AL], 0.3, "stress", n_modes=4)
    one_d = beam1d_modes(0.2e-3, G, 1000.0, 0.3, 4)
    assert [m.n for m in exact] == [1, 2, 3, 4]
    assert one_d.frequency_hz == pytest.approx([m.frequency_hz for m in exact], rel=1e-3)
    assert one_d.loss_factor == pytest.approx([m.loss_factor for m in exact], rel=1e-3)


def test_thick_soft_core_reproduces_the_issue_numbers():
    """Aluminium faces 1 mm, core 20 mm, G = 0.2 MPa, eta = 0.3, L = 0.2 m (core nu = 0.45,
    rho = 1000 kg/m^3, plane stress): 1D within 0.01 % on flexural mode 1, mode 3 3 % off in f and
    34 % in eta, mode 4 11 % and 3.7 x in eta; the strip's 4th mode is thickness shear (n = 0)."""
    from beamdamp.plane2d.validity import beam1d_errors

    G = 0.2e6 * (1 + 0.3j)
    layers = [AL, Layer(20e-3, G, 0.45, 1000.0), AL]
    assert strip_modes(layers, 0.2, "stress", n_modes=4)[3].n == 0
    err = beam1d_errors(layers, 0.2, n_flexural=4)
    assert abs(err.frequency[0]) < 1e-4 and abs(err.loss_factor[0]) < 1e-3
    assert err.frequency[2] == pytest.approx(0.030, abs=0.003)
    assert err.loss_factor[2] == pytest.approx(-0.337, abs=0.01)
    assert err.frequency[3] == pytest.approx(0.113, abs=0.005)
    assert err.exact[3][1] / err.beam1d[3][1] == pytest.approx(3.73, abs=0.05)


def test_additive_compound_propagates_the_two_by_two_minors():
    """exp(A^[2]) is the second compound of exp(A) (Cauchy–Binet): its (ij),(kl) entry is the minor
    of rows i, j and columns k, l of scipy's expm(A), for a random A with entries of either sign."""
    import itertools

    import scipy.linalg

    from beamdamp.plane2d.exact import _expm, additive_compound

    A = np.random.default_rng(3).normal(size=(4, 4)) * 1.5
    E4 = scipy.linalg.expm(A)
    pairs = list(itertools.combinations(range(4), 2))
    minors = np.array([[np.linalg.det(E4[np.ix_(r, c)]) for c in pairs] for r in pairs])
    assert np.allclose(_expm(additive_compound(A)), minors, rtol=1e-12, atol=1e-12 * np.abs(minors).max())


def test_thick_soft_core_at_high_wavenumber_keeps_its_roots():
    """Faces 2 mm, core 20 mm of G_c = 1e-6 E_f (the validity map's h_c/L = 0.1, h_f/L = 0.01
    corner) at k = 88 pi/0.2 (k h_c = 27.6; here the n = 1 mode of a strip 0.2/88 m long): the
    transfer matrix's two columns both grow as exp(k h_c) and their minor lost ~1e12 of its
    digits, so the complex roots stalled (RuntimeError before the compound-matrix propagation);
    and the core modes there are 2-4 % apart, so fixed continuation steps of 4 % in eta landed on
    a neighbour (n = 1, branch 0 at 2680 Hz instead of 1854 Hz). Oracle: the faces hardly move
    in these core modes, so every modulus scaling by (1 + i eta_c) scales lambda by it too."""
    face = Layer.from_E(2e-3, E=70e9, nu=0.33, density=2700)
    G = 70e3
    elastic = strip_modes([face, Layer(20e-3, G, 0.3, 1000.0), face], 0.2 / 88, "stress", f_max=2000)
    damped = strip_modes([face, Layer(20e-3, G * (1 + 0.3j), 0.3, 1000.0), face], 0.2 / 88, "stress", f_max=2000)
    assert [(m.n, m.branch) for m in damped] == [(m.n, m.branch) for m in elastic]
    assert sum(m.n == 1 for m in damped) == 3 and elastic[9].n == 1 and elastic[9].frequency_hz == pytest.approx(1854.0, abs=0.1)
    for a, b in zip(elastic, damped):
        assert b.eigenvalue == pytest.approx(a.eigenvalue * (1 + 0.3j), rel=1e-5)      # measured 1.0e-7


def test_thin_faces_on_a_core_a_million_times_softer_at_high_wavenumber():
    """The issue's extreme in the oracle itself: faces h_f/L = 1e-3 (0.2 mm at L = 0.2 m) on a 20 mm
    core with G_c = G_f/1e6 (26 kPa, 100 kg/m^3), at k = 100 pi/0.2 (k h_c = 31; the n = 1 modes of
    a strip 0.2/100 m long). The 4 x 4 product lost the elastic roots' 5th digit there (4145.11
    against 4145.03 Hz) and its continuation stalled; the propagated minors keep
    lambda = lambda_elastic (1 + 0.3i) for the 22 modes below 5.5 kHz (measured 2.3e-6)."""
    face = Layer.from_E(0.2e-3, E=70e9, nu=0.33, density=2700)
    G = face.G * 1e-6
    elastic = strip_modes([face, Layer(20e-3, G, 0.45, 100.0), face], 0.2 / 100, "stress", f_max=5500)
    damped = strip_modes([face, Layer(20e-3, G * (1 + 0.3j), 0.45, 100.0), face], 0.2 / 100, "stress", f_max=5500)
    assert [(m.n, m.branch) for m in damped] == [(m.n, m.branch) for m in elastic] and len(elastic) == 22
    assert [m.frequency_hz for m in elastic if m.n == 1][:2] == pytest.approx([4078.13, 4145.03], abs=0.01)
    for a, b in zip(elastic, damped):
        assert b.eigenvalue == pytest.approx(a.eigenvalue * (1 + 0.3j), rel=1e-5)
    # the same core as four glued sublayers: the same strip, the same roots (the product's varied
    # by 2e-5 with the split)
    split = strip_modes([face] + [Layer(5e-3, G, 0.45, 100.0)] * 4 + [face], 0.2 / 100, "stress", f_max=5500,
                        wavenumbers=[1])
    assert [m.eigenvalue for m in split] == pytest.approx([m.eigenvalue for m in elastic if m.n == 1], rel=1e-9)


def _stability_benchmark():
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "strip_response_stability.py"
    spec = importlib.util.spec_from_file_location("_strip_response_stability", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("f_hz, n", [(500.0, 51), (5000.0, 201), (5000.0, 251)])
def test_forced_response_term_keeps_its_digits_at_large_k_h(f_hz, n):
    """One sine term of ``strip_response`` (the map's corner sandwich, elastic core of 70 kPa,
    k h_c = 16, 63, 79) against the defining 4 x 4 product and 2 x 2 solve carried out in 80-digit
    decimal arithmetic (benchmarks/strip_response_stability.py): within 1e-10 (measured <= 8e-13;
    the same product in floats is 0.4 and 1.6 off at 5 kHz, n = 201, 251: it cancels the
    digits that the propagated minors keep)."""
    bench = _stability_benchmark()
    ref = bench.reference_term(n, f_hz)
    assert bench.minors_term(n, f_hz) == pytest.approx(ref, rel=1e-10)
    if f_hz == 5000.0:
        assert abs(bench.product_term(n, f_hz) / ref - 1) > 0.1      # the former code: the reason for the change
