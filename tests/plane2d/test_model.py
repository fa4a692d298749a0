"""The plane2d section model against the exact strip (simply supported) and closed-form beams."""

import math

import numpy as np
import pytest

from beamdamp.plane2d.exact import Layer, strip_modes
from beamdamp.plane2d.model import Plane2D, solve_modes

AL = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
STEEL = Layer.from_E(0.5e-3, E=210e9, nu=0.3, density=7800)


def core(h, G=0.2e6 * (1 + 0.3j), nu=0.45, rho=1000.0):
    return Layer(h, G, nu, rho)


SANDWICHES = {
    # name: (layers, length, n_elements, layer_elements)
    "thin": ([AL, core(0.5e-3, G=1e6 * (1 + 0.5j)), AL], 0.3, 80, (2, 2, 2)),
    "thick": ([AL, core(20e-3), AL], 0.2, 50, (2, 4, 2)),
    "asymmetric": ([STEEL, core(5e-3, G=0.5e6 * (1 + 0.8j), nu=0.3, rho=600.0), Layer.from_E(2e-3, E=70e9, nu=0.33,
                                                                                            density=2700)],
                   0.25, 60, (2, 4, 2)),
}


@pytest.mark.parametrize("name", sorted(SANDWICHES))
def test_simply_supported_sandwich_matches_the_exact_strip(name):
    """Every mode, whatever its shape (flexural, thickness shear, core modes), in frequency order:
    f within 0.5 % and eta within 2 % (the issue's targets)."""
    layers, length, n_el, n_layer = SANDWICHES[name]
    exact = strip_modes(layers, length, "stress", n_modes=8)
    model = Plane2D(length=length, width=0.01, layers=layers, support="simply-supported",
                    n_elements=n_el, layer_elements=n_layer)
    modes = solve_modes(model, 8)
    assert modes.n_rigid == 1
    assert modes.frequency_hz == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert modes.loss_factor == pytest.approx([m.loss_factor for m in exact], rel=2e-2)


def test_plane_strain_thick_sandwich_matches_the_exact_strip():
    layers = [AL, core(20e-3), AL]
    exact = strip_modes(layers, 0.2, "strain", n_modes=5)
    model = Plane2D(length=0.2, width=0.01, layers=layers, support="simply-supported", plane="strain",
                    n_elements=40, layer_elements=(2, 4, 2))
    modes = solve_modes(model, 5)
    assert modes.frequency_hz == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert modes.loss_factor == pytest.approx([m.loss_factor for m in exact], rel=2e-2)


def test_convergence_order_along_x():
    """Biquadratic elements: eigenvalue error ~ h^4 (2p), reached from above (measured ratios per
    halving 4.5, 5.8, 8.7 from 10 to 80 elements: the faces' element aspect ratio is still
    shrinking); with the thickness resolved, 40 -> 80 elements divide the error by > 8 (order > 3)."""
    layers = [AL, core(20e-3, G=0.2e6), AL]
    exact = strip_modes(layers, 0.2, "stress", n_modes=3)[2].frequency_hz
    err = []
    for n in (40, 80):
        model = Plane2D(length=0.2, width=0.01, layers=layers, support="simply-supported", n_elements=n,
                        layer_elements=(2, 8, 2))
        err.append(solve_modes(model, 3).frequency_hz[2] / exact - 1)
    assert err[0] > err[1] > 0
    assert err[0] / err[1] > 8


# Euler–Bernoulli (beta L)_n of a uniform beam; a thin homogeneous strip in plane stress is that
# beam up to O((h/L)^2) shear and rotary-inertia corrections
BETA_L = {"cantilever": [1.8751040687, 4.6940911330, 7.8547574382],
          "clamped-clamped": [4.7300407449, 7.8532046241, 10.9956078380],
          "free-free": [4.7300407449, 7.8532046241, 10.9956078380]}
RIGID = {"cantilever": 0, "clamped-clamped": 0, "free-free": 3}


@pytest.mark.parametrize("support", sorted(BETA_L))
def test_thin_homogeneous_beam_matches_euler_bernoulli(support):
    h, L, E, rho = 2e-3, 0.2, 70e9, 2700.0
    model = Plane2D(length=L, width=0.01, layers=[Layer.from_E(h, E=E, nu=0.3, density=rho)], support=support,
                    n_elements=60, layer_elements=2)
    modes = solve_modes(model, 3)
    assert modes.n_rigid == RIGID[support]
    f_eb = np.array(BETA_L[support]) ** 2 / L**2 * math.sqrt(E * h**2 / (12 * rho)) / (2 * math.pi)
    assert modes.frequency_hz == pytest.approx(f_eb, rel=5e-3)
    if support == "free-free":      # shear and rotary inertia lower them; a clamped section (u = w = 0
        assert np.all(modes.frequency_hz < f_eb)      # over the height) also blocks Poisson's contraction
    assert modes.kind == ["bending"] * 3


def test_complex_core_modes_are_damped_and_real_core_modes_are_not():
    layers = [AL, core(5e-3), AL]
    model = Plane2D(length=0.2, width=0.01, layers=layers, support="cantilever", n_elements=30)
    damped = solve_modes(model, 4)
    elastic = solve_modes(model, 4, G_core=0.2e6)
    assert np.all(damped.loss_factor > 0) and np.all(damped.loss_factor < 0.3)
    assert np.all(elastic.loss_factor == 0)
    assert {"assembly_s", "factorisation_s", "eigensolve_s"} <= set(model.timings)


@pytest.mark.parametrize("kwargs, message", [
    ({"support": "pinned"}, "support must be one of"),
    ({"plane": "shell"}, "plane must be one of"),
    ({"n_elements": 0}, "n_elements must be an integer >= 1"),
    ({"layer_elements": (2, 2)}, "layer_elements must be"),
    ({"layers": [Layer(1e-3, 1e6, 0.5, 1000.0)]}, r"layers\[0\].nu must be in"),
    ({"layers": [AL, core(5e-3, nu=0.4999), AL], "plane": "strain"}, r"layers\[1\].nu = 0.4999 must be <= 0.499"),
])
def test_bad_parameters_are_refused_naming_them(kwargs, message):
    args = dict(length=0.2, width=0.01, layers=[AL, core(5e-3), AL], support="cantilever")
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        Plane2D(**args)


def test_near_incompressible_core_in_plane_stress_does_not_lock():
    """nu_c = 0.4999: plane stress keeps lam <= 2G (no volumetric locking); plane strain is refused."""
    layers = [AL, core(20e-3, nu=0.4999), AL]
    exact = strip_modes(layers, 0.2, "stress", n_modes=4)
    modes = solve_modes(Plane2D(length=0.2, width=0.01, layers=layers, support="simply-supported", n_elements=40), 4)
    assert modes.frequency_hz == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert modes.loss_factor == pytest.approx([m.loss_factor for m in exact], rel=2e-2)


def test_very_thin_faces_on_a_core_a_million_times_softer():
    """h_f/L = 1e-3 (elements 20 times longer than thick in the faces) and G_c = G_f/1e6: no shear
    locking of the faces, no loss of the core's damping."""
    face = Layer.from_E(0.2e-3, E=70e9, nu=0.33, density=2700)
    layers = [face, Layer(5e-3, face.G * 1e-6 * (1 + 0.3j), 0.45, 100.0), face]
    exact = strip_modes(layers, 0.2, "stress", n_modes=4)
    modes = solve_modes(Plane2D(length=0.2, width=0.01, layers=layers, support="simply-supported"), 4)
    assert modes.frequency_hz == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert modes.loss_factor == pytest.approx([m.loss_factor for m in exact], rel=2e-2)


def test_per_point_core_modulus_is_assembled_by_the_core_forms():
    """A modulus per core point (the hook for amplitude-dependent laws): uniform values reproduce the
    scalar stiffness; a core twice as stiff on its left half raises every frequency, bounded by the
    uniformly stiffer core."""
    model = Plane2D(length=0.2, width=0.01, layers=[AL, core(5e-3), AL], support="cantilever", n_elements=20)
    G = 0.2e6 * (1 + 0.3j)
    uniform = model.stiffness(np.full(model.x_core.shape, G))
    assert abs(uniform - model.stiffness(G)).max() <= 1e-12 * abs(model.stiffness(G)).max()
    f = lambda G_core: solve_modes(model, 3, G_core=G_core).frequency_hz  # noqa: E731
    half = np.where(model.x_core < 0.1, 2 * G, G)
    assert np.all(f(G) < f(half)) and np.all(f(half) < f(2 * G))
    with pytest.raises(ValueError, match="G_core must be a scalar or have shape"):
        model.stiffness(np.ones(3))


@pytest.mark.parametrize("support", ["cantilever", "clamped-clamped", "free-free"])
def test_thin_core_agrees_with_beam1d_on_every_support(support):
    """Where the 1D kinematics hold (core 0.5 mm), the two models agree to the 1D model's own
    accuracy (4e-4 against the exact strip when simply supported; a clamped 2D section is slightly
    stiffer than a clamped beam cross-section: measured up to 0.22 % in f, 0.4 % in eta)."""
    from beamdamp.analyses.modal import solve_modes as solve_1d
    from beamdamp.beam1d import Beam1D

    G = 1e6 * (1 + 0.5j)
    model = Plane2D(length=0.3, width=0.01, layers=[AL, core(0.5e-3, G=G), AL], support=support,
                    n_elements=60, layer_elements=(2, 2, 2))
    two_d = solve_modes(model, 4)
    beam = Beam1D(length=0.3, width=0.01, h_bottom=1e-3, h_core=0.5e-3, h_top=1e-3, E_bottom=70e9, E_top=70e9,
                  rho_bottom=2700, rho_core=1000, rho_top=2700, support=support, n_elements=60)
    one_d = solve_1d(beam, G, 4)
    assert two_d.kind == one_d.kind == ["bending"] * 4
    assert two_d.n_rigid == one_d.n_rigid
    assert two_d.frequency_hz == pytest.approx(one_d.frequency_hz, rel=5e-3)
    assert two_d.loss_factor == pytest.approx(one_d.loss_factor, rel=1e-2)


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_cell_fields_of_uniform_strains_match_hookes_law(plane):
    """Homogeneous fields on a free-free viscoelastic block: uniaxial stress (u = eps x, w = -nu' eps z,
    nu' = nu (stress) or nu/(1 - nu) (strain)) gives sigma_xx = E' eps, sigma_zz = 0 (E' = E or
    E/(1 - nu^2)); simple shear u = gamma z gives tau = G* gamma and D = pi G'' gamma^2 per cycle."""
    G, nu = 1e6 * (1 + 0.4j), 0.3
    E = 2 * G * (1 + nu)
    model = Plane2D(length=0.1, width=0.01, layers=[Layer(0.01, G, nu, 1000.0)], support="free-free", plane=plane,
                    n_elements=4, layer_elements=2)
    x, z = model.basis.doflocs
    eps, gamma = 1e-4, 2e-4
    nu_p, E_p = (nu, E) if plane == "stress" else (nu / (1 - nu), E / (1 - nu**2))
    uni = model.cell_fields(np.concatenate([eps * x, -nu_p * eps * z])[model.free_dofs])
    assert uni["stress"][:, 0] == pytest.approx(np.full(model.mesh.nelements, E_p * eps), rel=1e-10)
    assert np.abs(uni["stress"][:, 1:]).max() < 1e-9 * abs(E * eps)
    s_yy = 0.0 if plane == "stress" else nu * E_p * eps          # plane strain: sigma_yy = nu (sxx + szz)
    assert uni["mean_stress"] == pytest.approx(np.full(model.mesh.nelements, -(E_p * eps + s_yy) / 3), rel=1e-10)
    shear = model.cell_fields(np.concatenate([gamma * z, 0 * x])[model.free_dofs])
    assert shear["stress"][:, 2] == pytest.approx(np.full(model.mesh.nelements, G * gamma), rel=1e-10)
    assert shear["dissipation_density"] == pytest.approx(np.full(model.mesh.nelements, math.pi * G.imag * gamma**2),
                                                         rel=1e-10)


def test_thick_soft_core_with_stiff_faces_matches_the_exact_strip():
    """The validity map's h_c/L = 0.1, G_c/E_f = 1e-6, h_f/L = 0.01 point (faces 2 mm, core 20 mm of
    70 kPa (1 + 0.3i), nu_c = 0.3): the map point converges (it scanned every wavenumber below twice
    beam1d's 4th mode and stalled at n ~ 88, tests/plane2d/test_exact.py; now n = 1-4), and the
    strip's eight lowest modes (the
    flexural n = 1 at 70 Hz, thickness shear, core modes from 208 Hz on) are the 2D model's, f within
    0.5 % and eta within 2 % (measured at 40 x (2, 6, 2): 2.1e-4 and 4.6e-4)."""
    from beamdamp.plane2d.validity import map_point

    face = Layer.from_E(2e-3, E=70e9, nu=0.33, density=2700)
    layers = [face, core(20e-3, G=70e3 * (1 + 0.3j), nu=0.3), face]
    exact = strip_modes(layers, 0.2, "stress", n_modes=8)
    modes = solve_modes(Plane2D(length=0.2, width=0.01, layers=layers, support="simply-supported",
                                n_elements=40, layer_elements=(2, 6, 2)), 8)
    assert modes.frequency_hz == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert modes.loss_factor == pytest.approx([m.loss_factor for m in exact], rel=2e-2)
    point = map_point(0.1, 1e-6, 0.3, 0.01)
    flexural = [(m.frequency_hz, m.loss_factor) for m in sorted(exact, key=lambda m: m.n) if m.branch == 0 and m.n > 0]
    assert np.ravel(point.exact) == pytest.approx(np.ravel(flexural), rel=1e-9)


@pytest.mark.slow
def test_thick_soft_core_at_high_wavenumber_matches_the_exact_strip():
    """The same sandwich at k = 88 pi/0.2 (k h_c = 27.6, where the exact strip's transfer-matrix minor
    lost ~1e12 of its digits), as the n = 1 modes of a strip 0.2/88 m long: its 13 modes below 2 kHz
    (thickness shear n = 0 and the core modes n = 1) against the 2D model at 8 x (2, 30, 2), f within
    0.5 % and eta within 2 % (measured 5.4e-4, 1.6e-7; ~40 s)."""
    face = Layer.from_E(2e-3, E=70e9, nu=0.33, density=2700)
    layers = [face, core(20e-3, G=70e3 * (1 + 0.3j), nu=0.3), face]
    exact = strip_modes(layers, 0.2 / 88, "stress", f_max=2000)
    assert len(exact) == 13 and sum(m.n == 1 for m in exact) == 3
    modes = solve_modes(Plane2D(length=0.2 / 88, width=0.01, layers=layers, support="simply-supported",
                                n_elements=8, layer_elements=(2, 30, 2)), len(exact))
    assert modes.frequency_hz == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert modes.loss_factor == pytest.approx([m.loss_factor for m in exact], rel=2e-2)
