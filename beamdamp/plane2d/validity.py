"""How far the 1D layerwise model (``beamdamp.beam1d``) is from plane elasticity, for one sandwich.

``beam1d_errors`` compares beam1d's bending modes with the exact simply supported strip
(``beamdamp.plane2d.exact``) of the same layers and length: the flexural mode n of the strip is
the lowest root of wavenumber n pi/L, the 1D one its n-th bending mode. The relative errors

    df_n = f_1D / f_exact - 1,        deta_n = eta_1D / eta_exact - 1

are what the validity map (docs/plane2d.md, ``benchmarks/validity_beam1d.py``) tabulates: stored in
``validity_map.json`` (``ValidityMap``, ``load_map``), which ``[model] kind = "auto"``
(``beamdamp.plane2d.auto``) reads for a scene's own sandwich (the simply supported equivalent: the
error of the kinematics, whatever the support).

Example::

    from beamdamp.plane2d.exact import Layer
    from beamdamp.plane2d.validity import beam1d_errors
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    core = Layer(20e-3, G=0.2e6 * (1 + 0.3j), nu=0.45, density=1000)
    err = beam1d_errors([al, core, al], length=0.2, n_flexural=4)
    err.loss_factor          # ~ [-0.0006, -0.045, -0.337, -0.732]: mode 3 of beam1d 34 % low in eta
"""

from __future__ import annotations

import json
import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beamdamp.plane2d.exact import Layer, strip_modes


@dataclass(frozen=True)
class Beam1DErrors:
    """Relative errors of beam1d's flexural modes 1..n against the exact strip: ``frequency`` and
    ``loss_factor`` (arrays, f_1D/f - 1 and eta_1D/eta - 1), with both sets of (f Hz, eta)."""

    frequency: np.ndarray
    loss_factor: np.ndarray
    exact: list[tuple[float, float]]
    beam1d: list[tuple[float, float]]


def beam1d_errors(layers: list[Layer], length: float, n_flexural: int = 4, plane: str = "stress",
                  n_elements: int = 100) -> Beam1DErrors:
    """beam1d against the exact simply supported strip for a three-layer sandwich ``layers``
    (bottom face, core, top face; faces elastic with E = 2 G (1 + nu)), ``length`` L (m), flexural
    modes 1..``n_flexural``; ``plane`` of the exact strip ("stress": a narrow beam, the 1D model's
    E); ``n_elements`` of the 1D mesh (100: converged to < 1e-6 for 4 modes)."""
    from beamdamp.analyses.modal import solve_modes
    from beamdamp.beam1d import Beam1D

    if len(layers) != 3:
        raise ValueError(f"layers must be [bottom face, core, top face] (got {len(layers)} layers)")
    bottom, core, top = layers
    if np.imag(bottom.G) != 0 or np.imag(top.G) != 0:
        raise ValueError("the faces must be elastic (real G) for beam1d")
    E = [2 * float(np.real(face.G)) * (1 + face.nu) for face in (bottom, top)]
    beam = Beam1D(length=length, width=0.01, h_bottom=bottom.thickness, h_core=core.thickness,
                  h_top=top.thickness, E_bottom=E[0], E_top=E[1], rho_bottom=bottom.density,
                  rho_core=core.density, rho_top=top.density, support="simply-supported", n_elements=n_elements)
    one_d = solve_modes(beam, core.G, n_flexural + 3)
    bending = [(float(f), float(e)) for f, e, kind in zip(one_d.frequency_hz, one_d.loss_factor, one_d.kind)
               if kind == "bending"][:n_flexural]
    if len(bending) < n_flexural:
        raise ValueError(f"n_flexural = {n_flexural}: beam1d found only {len(bending)} bending modes")
    # every exact mode up to twice the 1D mode n (the exact flexural modes lie below or near the 1D ones)
    exact = strip_modes(layers, length, plane, f_max=2 * bending[-1][0], wavenumbers=range(1, n_flexural + 1))
    flexural = {m.n: (m.frequency_hz, m.loss_factor) for m in exact if m.branch == 0 and m.n > 0}
    ref = [flexural[n] for n in range(1, n_flexural + 1)]
    df = np.array([b[0] / r[0] - 1 for b, r in zip(bending, ref)])
    de = np.array([b[1] / r[1] - 1 if r[1] != 0 else 0.0 for b, r in zip(bending, ref)])
    return Beam1DErrors(df, de, ref, bending)


# ------------------------------------------------------------------ the map as data
MAP_FILE = Path(__file__).with_name("validity_map.json")
MAP_FORMAT = "beamdamp-validity-map/1"
# the sandwich family the map was measured on (benchmarks/validity_beam1d.py): symmetric aluminium
# faces, L = 0.2 m, a viscoelastic core G_c (1 + 0.3 i) of 1000 kg/m^3, beam1d with 100 elements
# against the exact plane-stress strip, flexural modes 1..4
MAP_SETTINGS = {"E_f": 70e9, "nu_f": 0.33, "rho_f": 2700.0, "length": 0.2, "eta_c": 0.3, "rho_c": 1000.0,
                "plane": "stress", "support": "simply-supported", "beam1d_elements": 100, "modes": 4}
MAP_AXES = ("h_c/L", "G_c/E_f", "nu_c", "h_f/L")
HOLDOUT_FILE = Path(__file__).with_name("validity_holdout.json")
HOLDOUT_FORMAT = "beamdamp-validity-holdout/1"
_FLOOR = 1e-7          # |error| floor of the log interpolation (below the 1D model's mesh error)


def map_point(h_ratio: float, g_ratio: float, nu_c: float, hf_ratio: float,
              settings: dict = MAP_SETTINGS) -> Beam1DErrors:
    """``beam1d_errors`` at one point of the validity map: faces h_f = hf_ratio L (E_f, nu_f, rho_f
    of ``settings``), core h_c = h_ratio L, G_c = g_ratio E_f (1 + i eta_c), nu_c, rho_c; flexural
    modes 1..settings["modes"]. Example: ``map_point(0.1, 1e-6, 0.45, 0.005).loss_factor[2]`` ~ -0.79."""
    s, L = settings, settings["length"]
    face = Layer.from_E(hf_ratio * L, E=s["E_f"], nu=s["nu_f"], density=s["rho_f"])
    core = Layer(h_ratio * L, g_ratio * s["E_f"] * (1 + 1j * s["eta_c"]), nu_c, s["rho_c"])
    return beam1d_errors([face, core, face], L, s["modes"], s["plane"], s["beam1d_elements"])


@dataclass(frozen=True)
class ValidityMap:
    """The measured errors of beam1d against plane elasticity on a grid of (h_c/L, G_c/E_f, nu_c,
    h_f/L) x flexural mode n (``validity_map.json``, written by ``benchmarks/validity_beam1d.py``
    with its provenance: command, commit, date), and the factor by which its reading between grid
    points may be low (``margin``, measured on held-out points: ``measured_margin``).

    ``expected(h_ratio, g_ratio, nu_c, hf_ratio, mode)`` interpolates linearly in (log h_c/L,
    log G_c/E_f, nu_c, log h_f/L) at flexural mode ``mode`` log |f error| and, for eta, log x with
    x = |error|/(1 - |error|) (``_log_missing``: exact for an x that is a power of those
    parameters) (the estimate), and multiplies it by ``margin`` (the bound):

        bound = margin * estimate,   margin = max(1, max over held-out points of |error| / estimate)

    (for eta at most 1: beam1d's eta lies between 0 and the exact one)
    so the bound is not below the directly measured error (>= ``MARGIN_FLOOR``) at any held-out
    point (``validity_holdout.json``: 80 random points, neither grid points nor used to choose the
    reading); outside the grid it takes
    the nearest grid value and says so (``outside``: which parameter, its value and the map's range).

    Example::

        vmap = load_map()
        e = vmap.expected(0.1, 2.9e-6, 0.45, 0.005, mode=3)
        e["loss_factor"], e["loss_factor_bound"], e["frequency"], e["outside"]
    """

    axes: dict
    frequency: np.ndarray          # (h, g, nu, hf, mode) relative errors f_1D/f - 1
    loss_factor: np.ndarray        # eta_1D/eta - 1
    provenance: dict
    settings: dict
    margin: dict = dataclasses.field(default_factory=lambda: {"loss_factor": 1.0, "frequency": 1.0})

    @classmethod
    def from_dict(cls, data: dict) -> "ValidityMap":
        if data.get("format") != MAP_FORMAT:
            raise ValueError(f"validity map: format must be {MAP_FORMAT!r} (got {data.get('format')!r}); "
                             "regenerate it with python benchmarks/validity_beam1d.py")
        axes = {name: np.asarray(data["axes"][name], dtype=float) for name in MAP_AXES}
        shape = tuple(a.size for a in axes.values()) + (int(data["settings"]["modes"]),)
        f, e = np.full(shape, np.nan), np.full(shape, np.nan)
        for row in data["rows"]:
            idx = tuple(int(np.flatnonzero(np.isclose(axes[n], row[n], rtol=1e-9))[0]) for n in MAP_AXES)
            f[idx], e[idx] = row["frequency_error"], row["loss_factor_error"]
        if np.isnan(f).any():
            raise ValueError(f"validity map: {int(np.isnan(f).sum() // shape[-1])} grid points missing; "
                             "regenerate it with python benchmarks/validity_beam1d.py")
        return cls(axes, f, e, dict(data.get("provenance", {})), dict(data["settings"]))

    @property
    def n_modes(self) -> int:
        return self.frequency.shape[-1]

    def expected(self, h_ratio: float, g_ratio: float, nu_c: float | None, hf_ratio: float, mode: int) -> dict:
        """Interpolated |f error| and |eta error| of beam1d's flexural mode ``mode`` and their bounds
        (class docstring). ``nu_c`` None: the largest over the map's nu_c. Returns {frequency,
        loss_factor, frequency_bound, loss_factor_bound, margin, outside}."""
        from scipy.interpolate import RegularGridInterpolator

        asked = {"h_c/L": h_ratio, "G_c/E_f": g_ratio, "nu_c": nu_c, "h_f/L": hf_ratio, "mode": mode}
        outside = []
        point = []
        for name in MAP_AXES:
            grid = self.axes[name]
            value = asked[name]
            if value is None:
                point.append(grid)
                continue
            if not grid[0] * (1 - 1e-9) <= value <= grid[-1] * (1 + 1e-9):
                outside.append(f"{name} = {value:.3g} outside [{grid[0]:g}, {grid[-1]:g}]")
            point.append(np.atleast_1d(np.clip(value, grid[0], grid[-1])))
        m = int(np.clip(mode, 1, self.n_modes))
        if mode > self.n_modes:
            outside.append(f"mode {mode} above the map's {self.n_modes} flexural modes")
        # axes of one value (a map measured at one h_f/L, say) drop out: the value is that slice's
        keep = [j for j, n in enumerate(MAP_AXES) if self.axes[n].size > 1]
        scale = [np.log10 if n != "nu_c" else np.asarray for n in MAP_AXES]
        coords = [scale[j](self.axes[MAP_AXES[j]]) for j in keep]
        mesh = np.meshgrid(*[scale[j](point[j]) for j in keep], indexing="ij")
        xi = np.column_stack([c.ravel() for c in mesh])
        out = {}
        for key, table in (("frequency", self.frequency), ("loss_factor", self.loss_factor)):
            to, back = _READINGS[key]
            logs = to(table[..., m - 1])
            logs = logs[tuple(slice(None) if j in keep else 0 for j in range(len(MAP_AXES)))]
            values = back(RegularGridInterpolator(coords, logs)(xi))
            out[key] = float(values.max())
            out[key + "_bound"] = self.margin[key] * out[key]
        # beam1d's eta lies between 0 and the exact eta wherever the map was measured: |error| <= 1
        out["loss_factor_bound"] = min(out["loss_factor_bound"], max(out["loss_factor"], 1.0))
        out["margin"] = dict(self.margin)
        out["outside"] = outside
        return out


def _log_missing(e):
    """log10 x, x = |e|/(1 - |e|): for an eta error e = eta_1D/eta - 1 < 0, x = eta/eta_1D - 1, the
    damping beam1d misses over the damping it has, which grows as a power of the thickness-stretch
    group without the saturation of |e| at 1 (docs/plane2d.md)."""
    a = np.minimum(np.maximum(np.abs(e), _FLOOR), 1.0 - 1e-9)
    return np.log10(a / (1.0 - a))


def _from_log_missing(y):
    x = 10.0 ** np.asarray(y)
    return x / (1.0 + x)


# how each error is read between grid points: (to the interpolated variable, back)
_READINGS = {"frequency": (lambda e: np.log10(np.maximum(np.abs(e), _FLOOR)), lambda y: 10.0 ** np.asarray(y)),
             "loss_factor": (_log_missing, _from_log_missing)}


MARGIN_FLOOR = 1e-3     # errors below it do not set the margin: the smallest eta_tolerance accepted


def measured_margin(vmap: ValidityMap, rows: list[dict], floor: float = MARGIN_FLOOR) -> dict:
    """{loss_factor, frequency}: the factor ``margin`` that lifts ``vmap``'s estimate to the
    directly measured |error| at every (point, mode) of ``rows`` (held-out rows of
    ``validity_holdout.json``) where that error is at least ``floor``: max(1, max |error| / estimate).
    A bound on ``rows`` then holds for every tolerance >= ``floor``. Example:
    ``measured_margin(load_map(holdout=None), holdout_rows("seed1"))["loss_factor"]``."""
    worst = {"loss_factor": 1.0, "frequency": 1.0}
    for row in rows:
        point = [row[n] for n in MAP_AXES]
        if not all(vmap.axes[n][0] <= row[n] <= vmap.axes[n][-1] for n in MAP_AXES):
            continue
        for n in range(1, vmap.n_modes + 1):
            e = vmap.expected(*point, mode=n)
            for key in worst:
                direct = abs(row[key + "_error"][n - 1])
                if direct >= floor:
                    worst[key] = max(worst[key], direct / e[key])
    return worst


def holdout_rows(name: str | None = None, path=HOLDOUT_FILE) -> list[dict]:
    """The rows of held-out set ``name`` ("seed1", "seed2"; None: all) of ``validity_holdout.json``."""
    data = json.loads(Path(path).read_text())
    if data.get("format") != HOLDOUT_FORMAT or data.get("settings") != MAP_SETTINGS:
        raise ValueError(f"{path}: not a {HOLDOUT_FORMAT!r} file of the map's settings; regenerate it with "
                         "python benchmarks/validity_beam1d.py --holdout")
    return [r for key, rows in data["sets"].items() if name in (None, key) for r in rows["rows"]]


def load_map(path=MAP_FILE, holdout=HOLDOUT_FILE) -> ValidityMap:
    """The committed validity map (``ValidityMap``) with its ``margin`` measured on every held-out
    point of ``holdout`` (None: margin 1, the bare interpolation); ValueError when missing or of
    another format. Read once per (path, holdout, their modification times)."""
    path = Path(path)
    stamp = tuple(Path(p).stat().st_mtime_ns if p is not None and Path(p).is_file() else None for p in (path, holdout))
    return _load_map(path, None if holdout is None else Path(holdout), stamp)


@functools.lru_cache(maxsize=8)
def _load_map(path: Path, holdout: Path | None, stamp: tuple) -> ValidityMap:
    if not path.is_file():
        raise ValueError(f"{path}: no validity map; generate it with python benchmarks/validity_beam1d.py")
    vmap = ValidityMap.from_dict(json.loads(path.read_text()))
    if holdout is None:
        return vmap
    if not Path(holdout).is_file():
        raise ValueError(f"{holdout}: no held-out points; generate them with python benchmarks/validity_beam1d.py --holdout")
    return dataclasses.replace(vmap, margin=measured_margin(vmap, holdout_rows(path=holdout)))
