"""Numba kernels of the DEM engine: contact law, neighbour list, force loops, velocity-Verlet steps.

Everything is a function of plain arrays (struct of arrays), passed in four typed records (named
tuples of arrays and scalars: :class:`Grains`, :class:`Pairs`, :class:`WallState`, :class:`Params`);
:class:`dem.Simulation` owns the arrays and builds the records. Units are SI throughout. See
docs/dem-engine.md for the equations.

Contact law (sphere i, body j; n = unit vector from i to j; delta = overlap; xi = elastic tangential
displacement of j relative to i, kept in the tangent plane):

    F_n = (4/3) E* sqrt(R* delta) delta + k_t |xi|^2 / (4 delta),   k_t = 8 G* sqrt(R* delta)
    F_t = -k_t xi  (force on j),   |k_t xi| <= mu F_n  (Coulomb, xi shortened when sliding)

i.e. the forces derive from the potential U = (8/15) E* sqrt(R*) delta^(5/2) + (1/2) k_t(delta) |xi|^2:
storing xi (not the force) rescales the stored force when k_t changes, and the small second normal
term (<= mu^2 E*/(24 G*) of F_n, 0.4 % for steel at mu = 0.15) is dU/d(delta) of the tangential
spring, without which a cycled stuck contact creates or destroys energy (tests/dem/test_contact_law.py).
The springs (:func:`hertz_springs`), the normal force (:func:`normal_force`) and the elastic energies
(:func:`hertz_energy`, :func:`shear_energy`) are written once and inlined into every path: sphere–sphere
and sphere–wall, default and Yade conventions, serial and parallel, stepping and measuring.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

# LLVM fast-math without approximate functions (sqrt stays correctly rounded): 17 % faster forces
_FAST = {"nnan", "ninf", "nsz", "arcp", "contract", "reassoc"}


# --------------------------------------------------------------------------------------------
# records (named tuples: Numba passes them as typed tuples, fields by name)
# --------------------------------------------------------------------------------------------
#: Particle state, N rows each: position x, velocity v, spin w (N, 3); radius r, mass m, 1/m,
#: 1/I (N,); contact force f and torque tq, local-damping force fd and torque tqd (N, 3);
#: positions at the last neighbour-list build x_build (N, 3).
Grains = namedtuple("Grains", "x v w r m inv_m inv_I f tq fd tqd x_build")

#: Half neighbour list in CSR form (start (N+1), js: partner j > i of each pair) with the per-pair
#: history xi (npairs, 3: elastic tangential displacement, or Yade's shear force on j) and the
#: parallel variant's private force and torque buffers fb, tb (T - 1, N, 3) of the row chunks 1..T-1
#: (chunk 0 adds into the forces themselves; T = 1 and the serial variant: shape (0, N, 3)).
Pairs = namedtuple("Pairs", "start js xi fb tb")

#: Planar walls (nw rows): reference point, normal, velocity, pivot, rotation axis, theta_m, omega,
#: motion start t0 (the motion of :func:`wall_geometry`); friction mu, Coulomb ratio slip
#: (:func:`slip_ratio`), effective moduli E, G with the grains; sphere–wall history xi (N, nw, 3);
#: outputs force, moment (nw, 3); current planes cur and those one step earlier cur_prev (nw, 10).
WallState = namedtuple("WallState", "point normal vel pivot axis theta_m omega t0 mu slip E G xi force "
                                    "moment cur cur_prev")

#: Scalars of the law and the integrator: sphere–sphere E*, G* (Pa), slip ratio and friction mu,
#: Cundall damping alpha, gravity (3,) m/s^2, list skin (m), yade (Yade's conventions), parallel.
Params = namedtuple("Params", "Estar Gstar slip mu alpha gravity skin yade parallel")


# --------------------------------------------------------------------------------------------
# contact law
# --------------------------------------------------------------------------------------------
def slip_ratio(mu: float, Estar: float, Gstar: float) -> float:
    """Length of the elastic tangential displacement at the Coulomb limit per unit overlap,
    c = |xi|_max / delta, from k_t |xi| = mu F_n with the full normal force
    F_n = (4/3) E* sqrt(R* delta) delta + k_t |xi|^2 / (4 delta):
    c = (2 / mu) (1 - sqrt(1 - mu^2 E* / (6 G*))), about mu E* / (6 G*) for small mu (0 if mu = 0).
    Requires mu < sqrt(6 G* / E*) (1.13 for steel on steel)."""
    if mu == 0.0:
        return 0.0
    q = mu * mu * Estar / (6.0 * Gstar)
    if not q < 1.0:
        raise ValueError(
            f"mu must be in [0, {math.sqrt(6.0 * Gstar / Estar):.3g}) for these elastic constants "
            f"(the Coulomb limit of the tangential spring), got {mu!r}")
    # 1 - sqrt(1 - q) written without cancellation
    return (2.0 / mu) * q / (1.0 + math.sqrt(1.0 - q))


@njit(cache=True, inline="always")
def hertz_springs(delta, Rstar, Estar, Gstar):
    """Hertz normal force F_n^H = (4/3) E* sqrt(R* delta) delta (N), its tangent stiffness
    k_n = dF_n^H/d(delta) = 2 E* sqrt(R* delta) (N/m) and Mindlin's no-slip tangential stiffness
    k_t = 8 G* sqrt(R* delta) (N/m) at overlap delta (m), effective radius R* (m), moduli E*, G* (Pa).
    Works on floats in compiled code and, as ``hertz_springs.py_func``, on NumPy arrays.

    Example: ``hertz_springs(1e-6, 5e-4, 1.13e11, 2.38e10)  # (3.37 N, 5.05e6 N/m, 4.26e6 N/m)``
    """
    sq = np.sqrt(Rstar * delta)
    return (4.0 / 3.0) * Estar * sq * delta, 2.0 * Estar * sq, 8.0 * Gstar * sq


@njit(cache=True, inline="always")
def normal_force(fn_hertz, kt, xi2, delta):
    """Normal force of the integrable law, F_n = F_n^H + k_t |xi|^2 / (4 delta) (N): the Hertz force
    plus dU/d(delta) of the tangential spring (1/2) k_t(delta) |xi|^2 (xi2 = |xi|^2 in m^2)."""
    return fn_hertz + 0.25 * kt * xi2 / delta


@njit(cache=True, inline="always")
def hertz_energy(fn_hertz, delta):
    """Elastic normal energy (8/15) E* sqrt(R*) delta^(5/2) = (2/5) F_n^H delta (J)."""
    return 0.4 * fn_hertz * delta


@njit(cache=True, inline="always")
def shear_energy(f2, kt):
    """Energy of a tangential spring of stiffness k_t (N/m) carrying a force of squared norm f2
    (N^2): |F_t|^2 / (2 k_t) (J)."""
    return 0.5 * f2 / kt


@njit(cache=True, inline="always", fastmath=_FAST)
def hertz_mindlin(delta, Rstar, Estar, Gstar, slip, nx, ny, nz, vx, vy, vz, xi0, xi1, xi2, dt_inc):
    """One Hertz–Mindlin contact update.

    delta: overlap (m, > 0); n: unit normal from body i to body j; v: velocity of j's contact point
    relative to i's (m/s); xi: stored elastic tangential displacement (m); slip: Coulomb limit
    |xi| <= slip * delta (see :func:`slip_ratio`; 0 = frictionless); dt_inc: time over which v
    acts (the step, 0 for a pure re-evaluation). Returns (F_n, Ft (3), xi_new (3), dissipated
    energy (J), sliding flag): the force on j is F_n n + Ft, the force on i its opposite.
    """
    fn_hertz, _, kt = hertz_springs(delta, Rstar, Estar, Gstar)
    if slip == 0.0:
        return fn_hertz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    # rotate the stored displacement into the current tangent plane, keeping its length
    xin = xi0 * nx + xi1 * ny + xi2 * nz
    t0 = xi0 - xin * nx
    t1 = xi1 - xin * ny
    t2 = xi2 - xin * nz
    old2 = xi0 * xi0 + xi1 * xi1 + xi2 * xi2
    new2 = t0 * t0 + t1 * t1 + t2 * t2
    if new2 > 0.0 and new2 != old2:
        s = math.sqrt(old2 / new2)
        t0 *= s
        t1 *= s
        t2 *= s
    r0, r1, r2 = t0, t1, t2
    vn = vx * nx + vy * ny + vz * nz
    t0 += (vx - vn * nx) * dt_inc
    t1 += (vy - vn * ny) * dt_inc
    t2 += (vz - vn * nz) * dt_inc
    xi2n = t0 * t0 + t1 * t1 + t2 * t2
    cap = slip * delta
    diss = 0.0
    sliding = False
    if xi2n > cap * cap:
        # return mapping onto the Coulomb cone. Dissipation: the trapezoidal work of the spring
        # force over the slip, (1/2) k_t (xi_old + xi_new) . (xi_trial - xi_new), the split of the
        # step's work that leaves (1/2) k_t (|xi_new|^2 - |xi_old|^2) exactly in the spring
        s = cap / math.sqrt(xi2n)
        diss = 0.5 * kt * (1.0 - s) * (r0 * t0 + r1 * t1 + r2 * t2 + s * xi2n)
        t0 *= s
        t1 *= s
        t2 *= s
        xi2n *= s * s
        sliding = True
    fn = normal_force(fn_hertz, kt, xi2n, delta)
    return fn, -kt * t0, -kt * t1, -kt * t2, t0, t1, t2, diss, sliding


@njit(cache=True, inline="always", fastmath=_FAST)
def _pair(i, j, x, v, w, r, xi, p, Estar, Gstar, slip, dt_inc):
    """Contact of spheres i < j with history slot p. Returns (in_contact, force on j (3),
    c = n x (k_t xi) (torque on i is a_i c, on j a_j c), a_i, a_j, dissipation)."""
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    d2 = dx * dx + dy * dy + dz * dz
    rs = r[i] + r[j]
    if d2 >= rs * rs:
        xi[p, 0] = 0.0
        xi[p, 1] = 0.0
        xi[p, 2] = 0.0
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    d = math.sqrt(d2)
    inv_d = 1.0 / d
    nx = dx * inv_d
    ny = dy * inv_d
    nz = dz * inv_d
    delta = rs - d
    ai = r[i] - 0.5 * delta
    aj = r[j] - 0.5 * delta
    # contact-point velocity of j relative to i: v_j + w_j x (-a_j n) - v_i - w_i x (a_i n)
    cwx = ai * (w[i, 1] * nz - w[i, 2] * ny) + aj * (w[j, 1] * nz - w[j, 2] * ny)
    cwy = ai * (w[i, 2] * nx - w[i, 0] * nz) + aj * (w[j, 2] * nx - w[j, 0] * nz)
    cwz = ai * (w[i, 0] * ny - w[i, 1] * nx) + aj * (w[j, 0] * ny - w[j, 1] * nx)
    vx = v[j, 0] - v[i, 0] - cwx
    vy = v[j, 1] - v[i, 1] - cwy
    vz = v[j, 2] - v[i, 2] - cwz
    Rstar = r[i] * r[j] / rs
    fn, ftx, fty, ftz, t0, t1, t2, diss, _ = hertz_mindlin(
        delta, Rstar, Estar, Gstar, slip, nx, ny, nz, vx, vy, vz, xi[p, 0], xi[p, 1], xi[p, 2], dt_inc)
    xi[p, 0] = t0
    xi[p, 1] = t1
    xi[p, 2] = t2
    # force on i is -(fn n + ft); torque on i = (a_i n) x (-ft) = a_i n x (kt xi)
    cx = -(ny * ftz - nz * fty)
    cy = -(nz * ftx - nx * ftz)
    cz = -(nx * fty - ny * ftx)
    return True, fn * nx + ftx, fn * ny + fty, fn * nz + ftz, cx, cy, cz, ai, aj, diss


@njit(cache=True, inline="always", fastmath=_FAST)
def _scatter_rows(lo, hi, x, v, w, r, start, js, xi, f, tq, Estar, Gstar, slip, dt_inc):
    """Add the contact forces and torques of the pairs in rows lo..hi-1 of the half list to f, tq
    (f[i] -= F, f[j] += F). Returns their dissipation (J)."""
    diss = 0.0
    for i in range(lo, hi):
        for p in range(start[i], start[i + 1]):
            j = js[p]
            hit, fx, fy, fz, cx, cy, cz, ai, aj, dp = _pair(i, j, x, v, w, r, xi, p, Estar, Gstar, slip, dt_inc)
            if hit:
                f[i, 0] -= fx
                f[i, 1] -= fy
                f[i, 2] -= fz
                f[j, 0] += fx
                f[j, 1] += fy
                f[j, 2] += fz
                tq[i, 0] += ai * cx
                tq[i, 1] += ai * cy
                tq[i, 2] += ai * cz
                tq[j, 0] += aj * cx
                tq[j, 1] += aj * cy
                tq[j, 2] += aj * cz
                diss += dp
    return diss


@njit(cache=True, fastmath=_FAST)
def pair_forces_serial(x, v, w, r, start, js, xi, f, tq, Estar, Gstar, slip, dt_inc):
    """Add the sphere–sphere contact forces and torques to f, tq (serial scatter over the half
    neighbour list). Returns the energy dissipated by sliding during this update (J)."""
    return _scatter_rows(0, x.shape[0], x, v, w, r, start, js, xi, f, tq, Estar, Gstar, slip, dt_inc)


@njit(cache=True)
def chunk_rows(start, nchunks):
    """Row bounds b (nchunks + 1) cutting the half list (CSR row starts `start`, N + 1) into nchunks
    contiguous row ranges b[c]..b[c+1]-1 of about equal pair counts: b[c] is the first row i with
    start[i] >= c npairs / nchunks.

    Example: ``chunk_rows(np.array([0, 3, 4, 4, 8]), 2)  # [0, 2, 4]: rows 0-1 and 2-3, 4 pairs each``
    """
    n = start.shape[0] - 1
    b = np.empty(nchunks + 1, dtype=np.int64)
    b[0] = 0
    b[nchunks] = n
    for c in range(1, nchunks):
        b[c] = min(max(np.searchsorted(start, (start[n] * c) // nchunks), b[c - 1]), n)
    return b


#: The cost of adding (and zeroing) one chunk buffer's row of a sphere in the per-sphere pass,
#: relative to the rest of that sphere's pass (its walls, two half kicks and drift); it sets where
#: :func:`sphere_ranges` cuts the pass. Measured with benchmarks/dem_parallel_timeline.py (N = 8000,
#: two threads, AMD EPYC): 0.05 left the worker's range 11 % longer than the main thread's, 0.25 the
#: main thread's 18 % longer, 0.1 balanced them (221 / 221-226 us). Only the balance of the threads
#: depends on it, never a result.
BUFFER_ROW_COST = 0.1


@njit(cache=True, inline="always")
def _sphere_cost(c):
    """The per-sphere pass's cost of a sphere of scatter chunk c (it adds c buffers), in spheres."""
    return 1.0 + c * BUFFER_ROW_COST


@njit(cache=True)
def sphere_ranges(rows, n):
    """Bounds s (T + 1) of the per-sphere pass's T row ranges s[c]..s[c+1]-1, of about equal cost
    for the scatter chunks rows (T + 1 bounds, :func:`chunk_rows`): a sphere of scatter chunk c
    costs 1 + c BUFFER_ROW_COST (:func:`_sphere_cost`). T = 1: [0, n].

    Example: ``sphere_ranges(np.array([0, 4000, 8000]), 8000)  # [0, 4181, 8000]``
    (4000 + 181 x 1.1 = 3819 x 1.1 = 4200, half of the total 4000 + 4000 x 1.1)
    """
    T = rows.shape[0] - 1
    s = np.empty(T + 1, dtype=np.int64)
    s[0] = 0
    s[T] = n
    total = 0.0
    for c in range(T):
        total += (rows[c + 1] - rows[c]) * _sphere_cost(c)
    c = 0
    before = 0.0  # cost of the rows below rows[c]
    for k in range(1, T):
        target = total * k / T
        while c < T - 1 and before + (rows[c + 1] - rows[c]) * _sphere_cost(c) < target:
            before += (rows[c + 1] - rows[c]) * _sphere_cost(c)
            c += 1
        s[k] = min(max(rows[c] + np.int64((target - before) / _sphere_cost(c)), s[k - 1]), n)
    return s


# an ordinary call (LLVM inlines it), not IR-inlined: _add_chunks calls it in its prange body
# (numba's reduction analysis and IR-inlined prange bodies, the note above _zero_forces_of)
@njit(cache=True)
def _add_buffer_rows(fb, tb, b, lo, hi, f, tq):
    """f[i] += fb[b, i], tq[i] += tb[b, i] for i in lo..hi-1, each buffer row zeroed once added:
    the buffers are zero between an addition and the next scatter, which does not zero them."""
    for i in range(lo, hi):
        for a in range(3):
            f[i, a] += fb[b, i, a]
            tq[i, a] += tb[b, i, a]
            fb[b, i, a] = 0.0
            tb[b, i, a] = 0.0


@njit(cache=True, fastmath=_FAST, parallel=True)
def _add_chunks(fb, tb, f, tq, rows):
    """f[i] += fb[c, i], tq[i] += tb[c, i] over the buffers c in order (deterministic), zeroing
    them (:func:`_add_buffer_rows`). Chunk c + 1 starts at row rows[c + 1] and touches only spheres
    i >= rows[c + 1] (pairs j > i), so its buffer is read from there on."""
    for i in prange(f.shape[0]):
        for c in range(fb.shape[0]):
            if i >= rows[c + 1]:
                _add_buffer_rows(fb, tb, c, i, i + 1, f, tq)


@njit(cache=True)
def pair_forces_parallel(x, v, w, r, start, js, xi, f, tq, Estar, Gstar, slip, dt_inc, fb, tb):
    """Same as :func:`pair_forces_serial` with threads: the rows are cut into T = fb.shape[0] + 1
    chunks of about equal pair counts (:func:`chunk_rows`), one per thread (:func:`scatter_parallel`);
    chunk 0 scatters into f, tq, chunk c >= 1 into its private buffers fb[c-1], tb[c-1] (N, 3),
    which are then added per sphere (:func:`_add_chunks`; each pair and its history belong to one
    chunk). Deterministic for a given T; T = 1 is the serial kernel, bit for bit. (The step does
    not call it: it adds the buffers in its per-sphere pass, :func:`sphere_pass_parallel`.)"""
    rows = chunk_rows(start, fb.shape[0] + 1)
    diss, _ = scatter_parallel(x, v, w, r, start, js, xi, f, tq, fb, tb, rows, Estar, Gstar, slip, dt_inc,
                               np.bool_(False))
    if fb.shape[0] > 0:
        _add_chunks(fb, tb, f, tq, rows)
    return diss


# --------------------------------------------------------------------------------------------
# Yade's conventions (Simulation(conventions="yade")): Law2_ScGeom_MindlinPhys_Mindlin with
# Ig2_Sphere_Sphere_ScGeom and Ig2_Box_Sphere_ScGeom geometry. The history slot holds the elastic
# shear force F_s on body j (N) instead of the elastic displacement.
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always", fastmath=_FAST)
def mindlin_incremental(delta, delta_old, Rstar, Estar, Gstar, mu, nx, ny, nz, ox, oy, oz, twist,
                        dyx, dyy, dyz, dax, day, daz, f0, f1, f2):
    """One update of Yade's incremental Hertz–Mindlin contact.

    F_n = (4/3) E* sqrt(R* delta) delta (Hertz only); the stored shear force F_s (force on j) is
    turned with the contact by Yade's first-order rotations, F -= F x (n_old x n), then
    F -= F x (twist n_old) (twist: rotation angle about the normal this step), then incremented,
    F_s -= k_s(delta) du_t with k_s = 8 G* sqrt(R* delta) and du_t the tangential part of the
    shear increment dy (m) -- never rescaled when delta changes -- and capped at |F_s| <= mu F_n.

    delta, delta_old: overlap now and one step earlier (m); n, o: unit normal (i -> j) now and one
    step earlier; da: relative displacement of j's contact point during the step with the levers
    the torques use (m), for the work the bodies do on the spring. Returns (F_n, F_s (3),
    D_slip, D_nc, sliding): D_slip >= 0 the Coulomb dissipation (trapezoidal work of the spring force
    over the slip, as :func:`hertz_mindlin`), D_nc the energy the non-potential incremental spring
    takes out this step (either sign): work done on it, less D_slip, less the change of its energy
    |F_s|^2 / (2 k_s). Zero increments (dt = 0) re-evaluate without changing anything but the cap.
    """
    fn, _, ks = hertz_springs(delta, Rstar, Estar, Gstar)
    if mu == 0.0:
        return fn, 0.0, 0.0, 0.0, 0.0, 0.0, False
    # tilt of the normal: e = o x n
    ex = oy * nz - oz * ny
    ey = oz * nx - ox * nz
    ez = ox * ny - oy * nx
    g0 = f0 - (f1 * ez - f2 * ey)
    g1 = f1 - (f2 * ex - f0 * ez)
    g2 = f2 - (f0 * ey - f1 * ex)
    # twist about the old normal
    tx = twist * ox
    ty = twist * oy
    tz = twist * oz
    h0 = g0 - (g1 * tz - g2 * ty)
    h1 = g1 - (g2 * tx - g0 * tz)
    h2 = g2 - (g0 * ty - g1 * tx)
    dn = dyx * nx + dyy * ny + dyz * nz
    s0 = h0 - ks * (dyx - dn * nx)
    s1 = h1 - ks * (dyy - dn * ny)
    s2 = h2 - ks * (dyz - dn * nz)
    trial2 = s0 * s0 + s1 * s1 + s2 * s2
    cap = mu * fn
    d_slip = 0.0
    sliding = False
    if trial2 > cap * cap:
        scale = cap / math.sqrt(trial2)
        # (1/2)(F_rot + F_new) . (F_trial - F_new) / k_s
        d_slip = 0.5 * (1.0 - scale) * (h0 * s0 + h1 * s1 + h2 * s2 + scale * trial2) / ks
        s0 *= scale
        s1 *= scale
        s2 *= scale
        sliding = True
    old2 = f0 * f0 + f1 * f1 + f2 * f2
    u_old = 0.0
    if old2 > 0.0 and delta_old > 0.0:
        u_old = shear_energy(old2, hertz_springs(delta_old, Rstar, Estar, Gstar)[2])
    u_new = shear_energy(s0 * s0 + s1 * s1 + s2 * s2, ks)
    # the bodies' work on the spring: trapezoidal in the applied force, over the lever-arm motion
    w_in = -0.5 * ((f0 + s0) * dax + (f1 + s1) * day + (f2 + s2) * daz)
    d_nc = w_in - d_slip - (u_new - u_old)
    return fn, s0, s1, s2, d_slip, d_nc, sliding


@njit(cache=True, inline="always", fastmath=_FAST)
def _pair_yade(i, j, x, v, w, r, fs, p, Estar, Gstar, mu, dt_inc):
    """:func:`_pair` with Yade's conventions (history fs: shear force on j). The previous normal
    and overlap are those of the positions before this step's drift, x - dt v (Yade keeps the
    previous normal); Yade's shear increment (avoidGranularRatcheting) uses the full radii and
    scales the translational relative velocity by (r_i + r_j) / |x_j - x_i|. Returns (in_contact,
    force on j (3), c (torque on i is a_i c, on j a_j c), a_i, a_j, D_slip, D_nc)."""
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    d2 = dx * dx + dy * dy + dz * dz
    rs = r[i] + r[j]
    if d2 >= rs * rs:
        fs[p, 0] = 0.0
        fs[p, 1] = 0.0
        fs[p, 2] = 0.0
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    d = math.sqrt(d2)
    inv_d = 1.0 / d
    nx = dx * inv_d
    ny = dy * inv_d
    nz = dz * inv_d
    delta = rs - d
    ai = r[i] - 0.5 * delta
    aj = r[j] - 0.5 * delta
    rvx = v[j, 0] - v[i, 0]
    rvy = v[j, 1] - v[i, 1]
    rvz = v[j, 2] - v[i, 2]
    qx = dx - dt_inc * rvx
    qy = dy - dt_inc * rvy
    qz = dz - dt_inc * rvz
    dq = math.sqrt(qx * qx + qy * qy + qz * qz)
    ox = qx / dq
    oy = qy / dq
    oz = qz / dq
    twist = 0.5 * dt_inc * (ox * (w[i, 0] + w[j, 0]) + oy * (w[i, 1] + w[j, 1]) + oz * (w[i, 2] + w[j, 2]))
    # w x n of each sphere
    wix = w[i, 1] * nz - w[i, 2] * ny
    wiy = w[i, 2] * nx - w[i, 0] * nz
    wiz = w[i, 0] * ny - w[i, 1] * nx
    wjx = w[j, 1] * nz - w[j, 2] * ny
    wjy = w[j, 2] * nx - w[j, 0] * nz
    wjz = w[j, 0] * ny - w[j, 1] * nx
    alpha = rs * inv_d
    yx = (alpha * rvx - r[i] * wix - r[j] * wjx) * dt_inc
    yy = (alpha * rvy - r[i] * wiy - r[j] * wjy) * dt_inc
    yz = (alpha * rvz - r[i] * wiz - r[j] * wjz) * dt_inc
    ax_ = (rvx - ai * wix - aj * wjx) * dt_inc
    ay_ = (rvy - ai * wiy - aj * wjy) * dt_inc
    az_ = (rvz - ai * wiz - aj * wjz) * dt_inc
    Rstar = r[i] * r[j] / rs
    fn, s0, s1, s2, d_slip, d_nc, _ = mindlin_incremental(
        delta, rs - dq, Rstar, Estar, Gstar, mu, nx, ny, nz, ox, oy, oz, twist, yx, yy, yz,
        ax_, ay_, az_, fs[p, 0], fs[p, 1], fs[p, 2])
    fs[p, 0] = s0
    fs[p, 1] = s1
    fs[p, 2] = s2
    cx = -(ny * s2 - nz * s1)
    cy = -(nz * s0 - nx * s2)
    cz = -(nx * s1 - ny * s0)
    return True, fn * nx + s0, fn * ny + s1, fn * nz + s2, cx, cy, cz, ai, aj, d_slip, d_nc


@njit(cache=True, inline="always", fastmath=_FAST)
def _scatter_rows_yade(lo, hi, x, v, w, r, start, js, fs, f, tq, Estar, Gstar, mu, dt_inc):
    """:func:`_scatter_rows` with Yade's conventions. Returns (D_slip, D_nc) of these rows (J)."""
    diss = 0.0
    dnc = 0.0
    for i in range(lo, hi):
        for p in range(start[i], start[i + 1]):
            j = js[p]
            hit, fx, fy, fz, cx, cy, cz, ai, aj, ds, dn = _pair_yade(i, j, x, v, w, r, fs, p, Estar, Gstar,
                                                                     mu, dt_inc)
            if hit:
                f[i, 0] -= fx
                f[i, 1] -= fy
                f[i, 2] -= fz
                f[j, 0] += fx
                f[j, 1] += fy
                f[j, 2] += fz
                tq[i, 0] += ai * cx
                tq[i, 1] += ai * cy
                tq[i, 2] += ai * cz
                tq[j, 0] += aj * cx
                tq[j, 1] += aj * cy
                tq[j, 2] += aj * cz
                diss += ds
                dnc += dn
    return diss, dnc


@njit(cache=True, fastmath=_FAST)
def pair_forces_serial_yade(x, v, w, r, start, js, fs, f, tq, Estar, Gstar, mu, dt_inc):
    """:func:`pair_forces_serial` with Yade's conventions. Returns (D_slip, D_nc) of this update (J)."""
    return _scatter_rows_yade(0, x.shape[0], x, v, w, r, start, js, fs, f, tq, Estar, Gstar, mu, dt_inc)


@njit(cache=True)
def pair_forces_parallel_yade(x, v, w, r, start, js, fs, f, tq, Estar, Gstar, mu, dt_inc, fb, tb):
    """:func:`pair_forces_parallel` with Yade's conventions. Returns (D_slip, D_nc) of this update (J)."""
    rows = chunk_rows(start, fb.shape[0] + 1)
    diss, dnc = scatter_parallel(x, v, w, r, start, js, fs, f, tq, fb, tb, rows, Estar, Gstar, mu, dt_inc,
                                 np.bool_(True))
    if fb.shape[0] > 0:
        _add_chunks(fb, tb, f, tq, rows)
    return diss, dnc


# The parallel step has two parallel regions per step (a thread that loses its core on a shared
# machine stalls its partner at every region's join, so their count matters more than their size):
# the sphere-sphere scatter over row chunks (:func:`scatter_parallel`), and one per-sphere pass
# (:func:`sphere_pass_parallel`) that adds the chunk buffers, the walls, gravity and damping, the
# second half kick and the next step's first half kick, drift and zeroing. Each prange body is one
# ordinary call (LLVM inlines it), so the parfor passes see a small loop: compilation stays short.
@njit(cache=True, fastmath=_FAST)
def _scatter_chunk(c, rows, x, v, w, r, start, js, hist, f, tq, fb, tb, Estar, Gstar, law, dt_inc, yade):
    """Rows rows[c]..rows[c+1]-1 of the half list scattered into f, tq (chunk 0) or into the
    chunk's private buffers fb[c-1], tb[c-1] (zero on entry: whoever adds a buffer row zeroes it,
    so the scatter's threads do not). law: the slip ratio, or mu with Yade's conventions (yade).
    Returns (dissipation, D_nc) (J)."""
    lo, hi = rows[c], rows[c + 1]
    if c == 0:
        fc, tc = f, tq
    else:
        fc, tc = fb[c - 1], tb[c - 1]
    if yade:
        return _scatter_rows_yade(lo, hi, x, v, w, r, start, js, hist, fc, tc, Estar, Gstar, law, dt_inc)
    return _scatter_rows(lo, hi, x, v, w, r, start, js, hist, fc, tc, Estar, Gstar, law, dt_inc), 0.0


@njit(cache=True, parallel=True)
def scatter_parallel(x, v, w, r, start, js, hist, f, tq, fb, tb, rows, Estar, Gstar, law, dt_inc, yade):
    """The sphere-sphere contacts of the row chunks rows (T + 1 bounds, :func:`chunk_rows`; T =
    fb.shape[0] + 1), one chunk per prange iteration (:func:`_scatter_chunk`): chunk 0 into f, tq,
    chunk c >= 1 into fb[c-1], tb[c-1], not yet added. Returns (dissipation, D_nc) summed in chunk
    order (J)."""
    nchunks = rows.shape[0] - 1
    # np.empty, not np.zeros, in a parallel function: numba turns np.zeros into a parallel region of
    # its own (a launch and a join: ~20 us each on two threads with passive waiting)
    dc = np.empty((nchunks, 2))
    for c in prange(nchunks):
        # np.int64: numba types the prange index int64 in the parent and uint64 in the outlined
        # loop, which compiled the whole pair kernel (both conventions) twice
        d0, d1 = _scatter_chunk(np.int64(c), rows, x, v, w, r, start, js, hist, f, tq, fb, tb, Estar, Gstar, law,
                                dt_inc, yade)
        dc[c, 0] = d0
        dc[c, 1] = d1
    diss = 0.0
    dnc = 0.0
    for c in range(nchunks):
        diss += dc[c, 0]
        dnc += dc[c, 1]
    return diss, dnc


# --------------------------------------------------------------------------------------------
# walls
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _rotate(ax, ay, az, c, s, vx, vy, vz):
    """Rodrigues rotation of v about unit axis a by the angle with cosine c and sine s."""
    d = (ax * vx + ay * vy + az * vz) * (1.0 - c)
    return (vx * c + (ay * vz - az * vy) * s + ax * d,
            vy * c + (az * vx - ax * vz) * s + ay * d,
            vz * c + (ax * vy - ay * vx) * s + az * d)


@njit(cache=True)
def wall_geometry(t, walls):
    """Current wall planes at time t into walls.cur (nw, 10): point (3), normal (3), pivot (3),
    d(theta)/dt, from the reference plane (walls.point, walls.normal) rotated by
    theta = theta_m sin(omega (t - t0)) about walls.axis through the pivot, which moves at walls.vel."""
    point, normal, pivot, axis, cur = walls.point, walls.normal, walls.pivot, walls.axis, walls.cur
    for k in range(point.shape[0]):
        tau = t - walls.t0[k]
        th = walls.theta_m[k] * math.sin(walls.omega[k] * tau)
        c = math.cos(th)
        s = math.sin(th)
        ax, ay, az = axis[k, 0], axis[k, 1], axis[k, 2]
        px, py, pz = _rotate(ax, ay, az, c, s, point[k, 0] - pivot[k, 0], point[k, 1] - pivot[k, 1],
                             point[k, 2] - pivot[k, 2])
        nx, ny, nz = _rotate(ax, ay, az, c, s, normal[k, 0], normal[k, 1], normal[k, 2])
        for a in range(3):
            cur[k, 6 + a] = pivot[k, a] + walls.vel[k, a] * tau
        cur[k, 0] = px + cur[k, 6]
        cur[k, 1] = py + cur[k, 7]
        cur[k, 2] = pz + cur[k, 8]
        cur[k, 3] = nx
        cur[k, 4] = ny
        cur[k, 5] = nz
        cur[k, 9] = walls.theta_m[k] * walls.omega[k] * math.cos(walls.omega[k] * tau)


@njit(cache=True, inline="always")
def _wall_overlap(i, k, x, r, cur):
    """Overlap of sphere i with wall k's current plane and the plane's normal (into the box)."""
    nx, ny, nz = cur[k, 3], cur[k, 4], cur[k, 5]
    dist = (x[i, 0] - cur[k, 0]) * nx + (x[i, 1] - cur[k, 1]) * ny + (x[i, 2] - cur[k, 2]) * nz
    return r[i] - dist, nx, ny, nz


@njit(cache=True, inline="always")
def _wall_point(i, k, x, a, nx, ny, nz, cur, vel, axis):
    """Contact point of sphere i on wall k relative to the wall's pivot (3), and the wall's material
    velocity there, v_w + dtheta/dt axis x (x_c - pivot) (3)."""
    lx = x[i, 0] - a * nx - cur[k, 6]
    ly = x[i, 1] - a * ny - cur[k, 7]
    lz = x[i, 2] - a * nz - cur[k, 8]
    om = cur[k, 9]
    vwx = vel[k, 0] + om * (axis[k, 1] * lz - axis[k, 2] * ly)
    vwy = vel[k, 1] + om * (axis[k, 2] * lx - axis[k, 0] * lz)
    vwz = vel[k, 2] + om * (axis[k, 0] * ly - axis[k, 1] * lx)
    return lx, ly, lz, vwx, vwy, vwz


@njit(cache=True, inline="always")
def _wall_reaction(i, k, f, sums, gx, gy, gz, lx, ly, lz, vwx, vwy, vwz):
    """Force g of wall k on sphere i into f[i]; its opposite, its moment about the pivot and the
    wall's power into sums[k, 0:7]."""
    f[i, 0] += gx
    f[i, 1] += gy
    f[i, 2] += gz
    sums[k, 0] -= gx
    sums[k, 1] -= gy
    sums[k, 2] -= gz
    sums[k, 3] -= ly * gz - lz * gy
    sums[k, 4] -= lz * gx - lx * gz
    sums[k, 5] -= lx * gy - ly * gx
    sums[k, 6] += gx * vwx + gy * vwy + gz * vwz


@njit(cache=True, inline="always")
def _sphere_point_velocity(i, v, w, a, nx, ny, nz):
    """Velocity of sphere i's material point at -a n from its centre (its contact point on a wall of
    inward normal n, lever a): v_i + w_i x (-a n) (m/s)."""
    return (v[i, 0] - a * (w[i, 1] * nz - w[i, 2] * ny),
            v[i, 1] - a * (w[i, 2] * nx - w[i, 0] * nz),
            v[i, 2] - a * (w[i, 0] * ny - w[i, 1] * nx))


@njit(cache=True, inline="always")
def _add_wall_torque(i, tq, a, nx, ny, nz, fx, fy, fz):
    """tq[i] += a n x F: the torque (-a n) x (-F) on sphere i of the tangential force -F the wall
    exerts at its contact point (F: the tangential force on the wall, N)."""
    tq[i, 0] += a * (ny * fz - nz * fy)
    tq[i, 1] += a * (nz * fx - nx * fz)
    tq[i, 2] += a * (nx * fy - ny * fx)


@njit(cache=True, inline="always", fastmath=_FAST)
def _wall_sphere(i, g, walls, sums, dt_inc):
    """Contacts of sphere i with every wall: adds to g.f[i], g.tq[i], updates walls.xi[i]; accumulates
    per wall k into sums[k]: force exerted by the grain on the wall (0:3), its moment about the
    wall's pivot (3:6), power delivered by the wall (6), dissipation (7)."""
    x, v, w, r, tq, cur, wslip, xiw = g.x, g.v, g.w, g.r, g.tq, walls.cur, walls.slip, walls.xi
    for k in range(cur.shape[0]):
        delta, nx, ny, nz = _wall_overlap(i, k, x, r, cur)
        if delta <= 0.0:
            if wslip[k] > 0.0:
                xiw[i, k, 0] = 0.0
                xiw[i, k, 1] = 0.0
                xiw[i, k, 2] = 0.0
            continue
        a = r[i] - 0.5 * delta
        lx, ly, lz, vwx, vwy, vwz = _wall_point(i, k, x, a, nx, ny, nz, cur, walls.vel, walls.axis)
        if wslip[k] > 0.0:
            # body i = sphere, body j = wall, contact normal from sphere to wall is -n
            vcx, vcy, vcz = _sphere_point_velocity(i, v, w, a, nx, ny, nz)
            fn, ftx, fty, ftz, t0, t1, t2, dd, _ = hertz_mindlin(
                delta, r[i], walls.E[k], walls.G[k], wslip[k], -nx, -ny, -nz, vwx - vcx, vwy - vcy, vwz - vcz,
                xiw[i, k, 0], xiw[i, k, 1], xiw[i, k, 2], dt_inc)
            xiw[i, k, 0] = t0
            xiw[i, k, 1] = t1
            xiw[i, k, 2] = t2
            sums[k, 7] += dd
            # force on the sphere: -(force on wall) = fn n - ft
            gx = fn * nx - ftx
            gy = fn * ny - fty
            gz = fn * nz - ftz
            _add_wall_torque(i, tq, a, nx, ny, nz, ftx, fty, ftz)
        else:
            fn = hertz_springs(delta, r[i], walls.E[k], walls.G[k])[0]
            gx = fn * nx
            gy = fn * ny
            gz = fn * nz
        _wall_reaction(i, k, g.f, sums, gx, gy, gz, lx, ly, lz, vwx, vwy, vwz)


@njit(cache=True, inline="always", fastmath=_FAST)
def _wall_sphere_yade(i, g, walls, sums, dt_inc):
    """:func:`_wall_sphere` with Yade's box–sphere conventions: Hertz radius r/2 (the box counts as a
    second sphere of radius r), incremental shear force (history walls.xi: force on the wall) rotated
    with the wall's normal (walls.cur_prev: the planes one step earlier) and twisted by the mean spin
    of sphere and wall; sums[k, 8] accumulates D_nc."""
    x, v, w, r, tq, cur, prev, wmu, xiw = g.x, g.v, g.w, g.r, g.tq, walls.cur, walls.cur_prev, walls.mu, walls.xi
    axis = walls.axis
    for k in range(cur.shape[0]):
        delta, nx, ny, nz = _wall_overlap(i, k, x, r, cur)
        if delta <= 0.0:
            if wmu[k] > 0.0:
                xiw[i, k, 0] = 0.0
                xiw[i, k, 1] = 0.0
                xiw[i, k, 2] = 0.0
            continue
        a = r[i] - 0.5 * delta
        lx, ly, lz, vwx, vwy, vwz = _wall_point(i, k, x, a, nx, ny, nz, cur, walls.vel, axis)
        om = cur[k, 9]
        if wmu[k] > 0.0:
            # body i = sphere, body j = wall, normal -n (sphere to wall), as in _wall_sphere
            vcx, vcy, vcz = _sphere_point_velocity(i, v, w, a, nx, ny, nz)
            ux = (vwx - vcx) * dt_inc
            uy = (vwy - vcy) * dt_inc
            uz = (vwz - vcz) * dt_inc
            px, py, pz = prev[k, 3], prev[k, 4], prev[k, 5]
            dist_old = ((x[i, 0] - dt_inc * v[i, 0] - prev[k, 0]) * px
                        + (x[i, 1] - dt_inc * v[i, 1] - prev[k, 1]) * py
                        + (x[i, 2] - dt_inc * v[i, 2] - prev[k, 2]) * pz)
            spin = (w[i, 0] + om * axis[k, 0]) * px + (w[i, 1] + om * axis[k, 1]) * py + (w[i, 2] + om * axis[k, 2]) * pz
            fn, s0, s1, s2, dd, dn, _ = mindlin_incremental(
                delta, r[i] - dist_old, 0.5 * r[i], walls.E[k], walls.G[k], wmu[k], -nx, -ny, -nz, -px, -py, -pz,
                -0.5 * dt_inc * spin, ux, uy, uz, ux, uy, uz, xiw[i, k, 0], xiw[i, k, 1], xiw[i, k, 2])
            xiw[i, k, 0] = s0
            xiw[i, k, 1] = s1
            xiw[i, k, 2] = s2
            sums[k, 7] += dd
            sums[k, 8] += dn
            gx = fn * nx - s0
            gy = fn * ny - s1
            gz = fn * nz - s2
            _add_wall_torque(i, tq, a, nx, ny, nz, s0, s1, s2)
        else:
            fn = hertz_springs(delta, 0.5 * r[i], walls.E[k], walls.G[k])[0]
            gx = fn * nx
            gy = fn * ny
            gz = fn * nz
        _wall_reaction(i, k, g.f, sums, gx, gy, gz, lx, ly, lz, vwx, vwy, vwz)


@njit(cache=True)
def _wall_totals(sums, wall_force, wall_moment):
    """Copy per-wall sums into wall_force, wall_moment; return (dissipation, wall power, D_nc: the
    sum of column 8 where sums has one, else 0)."""
    diss = 0.0
    power = 0.0
    dnc = 0.0
    for k in range(sums.shape[0]):
        for a in range(3):
            wall_force[k, a] = sums[k, a]
            wall_moment[k, a] = sums[k, 3 + a]
        power += sums[k, 6]
        diss += sums[k, 7]
    if sums.shape[1] > 8:
        for k in range(sums.shape[0]):
            dnc += sums[k, 8]
    return diss, power, dnc


@njit(cache=True, fastmath=_FAST)
def _wall_rows(lo, hi, g, walls, sums, dt_inc, yade):
    """Wall contacts of spheres lo..hi-1 (:func:`_wall_sphere`, or :func:`_wall_sphere_yade` if
    yade) with their per-wall sums into sums (nw, 8 or 9)."""
    if yade:
        for i in range(lo, hi):
            _wall_sphere_yade(i, g, walls, sums, dt_inc)
    else:
        for i in range(lo, hi):
            _wall_sphere(i, g, walls, sums, dt_inc)


@njit(cache=True, fastmath=_FAST)
def wall_forces_serial(g, walls, par, dt_inc):
    """Add sphere–wall forces to g.f, g.tq; set walls.force/walls.moment (nw, 3) to the force exerted
    by the grains on each wall and its moment about the wall's current pivot. Returns (dissipation
    (J), power delivered by the walls to the grains (W), D_nc of Yade's conventions (J, else 0))."""
    sums = np.zeros((walls.cur.shape[0], 9 if par.yade else 8))
    _wall_rows(0, g.x.shape[0], g, walls, sums, dt_inc, par.yade)
    return _wall_totals(sums, walls.force, walls.moment)


# --------------------------------------------------------------------------------------------
# neighbour list: cell list -> half Verlet list in CSR form, history carried over
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _cell_sweep(x, r, skin, cell_count, cell_items, cid, nc, start, out, fill):
    """Pairs j > i within r_i + r_j + skin from the 27 cells around each i. fill=False: counts into
    out[i + 1]; fill=True: writes row i of the list into out[start[i]:start[i+1]], sorted."""
    for i in range(x.shape[0]):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        ri = r[i] + skin
        m = start[i] if fill else 0
        row = m
        for ax in range(max(cid[i, 0] - 1, 0), min(cid[i, 0] + 2, nc[0])):
            for ay in range(max(cid[i, 1] - 1, 0), min(cid[i, 1] + 2, nc[1])):
                for az in range(max(cid[i, 2] - 1, 0), min(cid[i, 2] + 2, nc[2])):
                    c = (ax * nc[1] + ay) * nc[2] + az
                    for q in range(cell_count[c], cell_count[c + 1]):
                        j = cell_items[q]
                        if j <= i:
                            continue
                        cut = ri + r[j]
                        e0 = x[j, 0] - xi0
                        e1 = x[j, 1] - xi1
                        e2 = x[j, 2] - xi2
                        if e0 * e0 + e1 * e1 + e2 * e2 < cut * cut:
                            if fill:
                                # insertion into the sorted row
                                k = m
                                while k > row and out[k - 1] > j:
                                    out[k] = out[k - 1]
                                    k -= 1
                                out[k] = j
                            m += 1
        if not fill:
            out[i + 1] = m


@njit(cache=True)
def build_neighbour_list(x, r, skin, old_start, old_js, old_xi):
    """Half Verlet list of pairs i < j with |x_j - x_i| < r_i + r_j + skin, rows sorted by j, built
    with a cell list; the tangential history of pairs present in the old list is carried over.
    Returns (start (N+1), js, xi (npairs, 3))."""
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, r[i])
    cell = 2.0 * rmax + skin
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = x[0, a]
        hi[a] = x[0, a]
    for i in range(n):
        for a in range(3):
            lo[a] = min(lo[a], x[i, a])
            hi[a] = max(hi[a], x[i, a])
    nc = np.empty(3, dtype=np.int64)
    # cap the grid at ~ 4 N cells so a stray particle cannot blow up memory
    ncap = max(1, int(round((4.0 * n) ** (1.0 / 3.0))) + 1)
    for a in range(3):
        # floor: every cell at least `cell` wide, so neighbours are in adjacent cells
        nc[a] = max(1, min(ncap * 4, int((hi[a] - lo[a]) / cell)))
    while nc[0] * nc[1] * nc[2] > 8 * n + 64:
        for a in range(3):
            nc[a] = max(1, (nc[a] + 1) // 2)
    size = np.empty(3)
    for a in range(3):
        size[a] = max((hi[a] - lo[a]) / nc[a], 1e-300)
    ncell = nc[0] * nc[1] * nc[2]
    cid = np.empty((n, 3), dtype=np.int64)
    cell_count = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        for a in range(3):
            c = int((x[i, a] - lo[a]) / size[a])
            cid[i, a] = min(max(c, 0), nc[a] - 1)
        cell_count[(cid[i, 0] * nc[1] + cid[i, 1]) * nc[2] + cid[i, 2] + 1] += 1
    for c in range(ncell):
        cell_count[c + 1] += cell_count[c]
    cell_items = np.empty(n, dtype=np.int64)
    fill = cell_count[:-1].copy()
    for i in range(n):
        c = (cid[i, 0] * nc[1] + cid[i, 1]) * nc[2] + cid[i, 2]
        cell_items[fill[c]] = i
        fill[c] += 1
    # two sweeps of the cells, counting then filling (no array is reallocated inside a loop)
    start = np.zeros(n + 1, dtype=np.int64)
    _cell_sweep(x, r, skin, cell_count, cell_items, cid, nc, start, start, False)
    for i in range(n):
        start[i + 1] += start[i]
    js = np.empty(start[n], dtype=np.int64)
    _cell_sweep(x, r, skin, cell_count, cell_items, cid, nc, start, js, True)
    xi = np.zeros((js.shape[0], 3))
    for i in range(n):
        q = old_start[i]
        qend = old_start[i + 1]
        for p in range(start[i], start[i + 1]):
            while q < qend and old_js[q] < js[p]:
                q += 1
            if q < qend and old_js[q] == js[p]:
                xi[p, 0] = old_xi[q, 0]
                xi[p, 1] = old_xi[q, 1]
                xi[p, 2] = old_xi[q, 2]
    return start, js, xi


# --------------------------------------------------------------------------------------------
# time stepping
# --------------------------------------------------------------------------------------------
# copies as loops: a slice assignment compiles its shape-mismatch error message (string
# formatting), a large part of the first-run compilation
@njit(cache=True, inline="always")
def _copy(src, dst):
    for i in range(src.shape[0]):
        for k in range(src.shape[1]):
            dst[i, k] = src[i, k]


# The per-sphere helpers below take arrays, not records, and those that run inside a prange body are
# ordinary calls (LLVM inlines them): a record's field written in an IR-inlined prange body was not
# written back (numba 0.68), and an IR-inlined accumulator there breaks numba's reduction analysis
# ("unexpected cycle in lookup").
@njit(cache=True, inline="always")
def _zero_forces_of(i, f, tq):
    """f[i] = tq[i] = 0: sphere i's contact force and torque before they are summed."""
    for a in range(3):
        f[i, a] = 0.0
        tq[i, a] = 0.0


@njit(cache=True)
def zero_forces_serial(g):
    """g.f = g.tq = 0."""
    f, tq = g.f, g.tq
    for i in range(f.shape[0]):
        _zero_forces_of(i, f, tq)


@njit(cache=True, inline="always")
def _load_of(i, v, w, m, f, tq, fd, tqd, alpha, gravity, gravitating):
    """Gravity m_i g added to f[i] (if gravitating); Cundall's local damping of sphere i,
    fd = -alpha |f| sign(v) and tqd = -alpha |tq| sign(w) per component (if alpha > 0)."""
    if gravitating:
        for a in range(3):
            f[i, a] += m[i] * gravity[a]
    if alpha > 0.0:
        for a in range(3):
            fd[i, a] = -alpha * abs(f[i, a]) * np.sign(v[i, a])
            tqd[i, a] = -alpha * abs(tq[i, a]) * np.sign(w[i, a])


@njit(cache=True)
def gravity_and_damping_serial(g, alpha, gravity):
    """Add gravity m g to g.f; set the Cundall local damping g.fd, g.tqd from the contact forces."""
    v, w, m, f, tq, fd, tqd = g.v, g.w, g.m, g.f, g.tq, g.fd, g.tqd
    gravitating = gravity[0] != 0.0 or gravity[1] != 0.0 or gravity[2] != 0.0
    for i in range(f.shape[0]):
        _load_of(i, v, w, m, f, tq, fd, tqd, alpha, gravity, gravitating)


@njit(cache=True, inline="always")
def _loaded(par):
    """Whether there is gravity or local damping to apply (the shear has neither: skipped)."""
    return par.alpha > 0.0 or par.gravity[0] != 0.0 or par.gravity[1] != 0.0 or par.gravity[2] != 0.0


@njit(cache=True)
def compute_forces_serial(g, pairs, walls, par, dt_inc):
    """Total contact force/torque (g.f, g.tq), local damping force (g.fd, g.tqd) and gravity at the
    current positions, with the history advanced over dt_inc (0: re-evaluation only). Returns
    (friction dissipation (J), wall power (W), energy taken out by Yade's non-potential incremental
    spring (J), 0 with the default conventions)."""
    x, v, w, r, f, tq, start, js, xi = g.x, g.v, g.w, g.r, g.f, g.tq, pairs.start, pairs.js, pairs.xi
    E, G = par.Estar, par.Gstar
    dnc = 0.0
    zero_forces_serial(g)
    if par.yade:
        diss, dnc = pair_forces_serial_yade(x, v, w, r, start, js, xi, f, tq, E, G, par.mu, dt_inc)
    else:
        diss = pair_forces_serial(x, v, w, r, start, js, xi, f, tq, E, G, par.slip, dt_inc)
    dw, power, dncw = wall_forces_serial(g, walls, par, dt_inc)
    if _loaded(par):
        gravity_and_damping_serial(g, par.alpha, par.gravity)
    return diss + dw, power, dnc + dncw


@njit(cache=True, inline="always")
def _pair_law(par):
    """The pair kernels' friction argument: mu with Yade's conventions, else the slip ratio."""
    return par.mu if par.yade else par.slip


@njit(cache=True)
def compute_forces_parallel(g, pairs, walls, par, dt_inc):
    """:func:`compute_forces_serial` with the parallel step's two regions (T = pairs.fb.shape[0] + 1
    chunks): :func:`scatter_parallel`, then :func:`sphere_pass_parallel` without kicks (the zeroing
    before them is serial: this is the measurement path, not the step's)."""
    zero_forces_serial(g)
    rows = chunk_rows(pairs.start, pairs.fb.shape[0] + 1)
    diss, dnc = scatter_parallel(g.x, g.v, g.w, g.r, pairs.start, pairs.js, pairs.xi, g.f, g.tq, pairs.fb, pairs.tb,
                                 rows, par.Estar, par.Gstar, _pair_law(par), dt_inc, par.yade)
    # the flags as np.bool_: a literal True/False is part of the signature, and each combination
    # compiled the pass again
    dw, power, dncw, _, _, _ = sphere_pass_parallel(g, walls, par, pairs, rows, dt_inc, 0.0, 0.0, np.bool_(True),
                                                    np.bool_(False), np.bool_(False))
    return diss + dw, power, dnc + dncw


def compute_forces(g, pairs, walls, par, dt_inc):
    """:func:`compute_forces_parallel` if par.parallel else :func:`compute_forces_serial` (the
    choice made in Python, so that a process compiles only the variant it runs)."""
    return (compute_forces_parallel if par.parallel else compute_forces_serial)(g, pairs, walls, par, dt_inc)


@njit(cache=True)
def _kick_of(i, g, h, damped):
    """Half kick of sphere i, v += h (f + fd)/m, w += h (tq + tqd)/I. Returns the work of its
    damping forces (J)."""
    v, w, f, tq, fd, tqd, inv_m, inv_I = g.v, g.w, g.f, g.tq, g.fd, g.tqd, g.inv_m, g.inv_I
    work = 0.0
    for a in range(3):
        if damped:
            vn = v[i, a] + h * (f[i, a] + fd[i, a]) * inv_m[i]
            wn = w[i, a] + h * (tq[i, a] + tqd[i, a]) * inv_I[i]
            work += 0.5 * h * (fd[i, a] * (v[i, a] + vn) + tqd[i, a] * (w[i, a] + wn))
            v[i, a] = vn
            w[i, a] = wn
        else:
            v[i, a] += h * f[i, a] * inv_m[i]
            w[i, a] += h * tq[i, a] * inv_I[i]
    return work


@njit(cache=True)
def _drift_of(i, g, dt):
    """x[i] += dt v[i]. Returns its squared displacement since the last list build (m^2)."""
    d2 = 0.0
    for a in range(3):
        g.x[i, a] += dt * g.v[i, a]
        e = g.x[i, a] - g.x_build[i, a]
        d2 += e * e
    return d2


@njit(cache=True)
def kick_serial(g, h, damped):
    """The half kick of every sphere (:func:`_kick_of`). Returns the damping work (J)."""
    work = 0.0
    for i in range(g.x.shape[0]):
        work += _kick_of(i, g, h, damped)
    return work


@njit(cache=True)
def kick_drift_serial(g, h, dt, damped):
    """The first half kick and the drift, sphere by sphere in one pass. Returns (damping work (J),
    largest squared displacement since the last list build (m^2))."""
    work = 0.0
    dmax2 = 0.0
    for i in range(g.x.shape[0]):
        work += _kick_of(i, g, h, damped)
        dmax2 = max(dmax2, _drift_of(i, g, dt))
    return work, dmax2


@njit(cache=True)
def _sphere_rows(lo, hi, g, walls, par, pairs, rows, sums, out, dt_inc, h, dt, forces, kick, advance):
    """Spheres lo..hi-1 of the parallel step's per-sphere pass: if forces, their chunk buffers
    added in chunk order and zeroed (buffer b from row rows[b + 1] on, :func:`_add_buffer_rows`),
    their wall contacts (per-wall sums into sums, zeroed first; one call for the range: a call per
    sphere passes both records, ~30 arrays, and cost more than the walls) and gravity/damping; if
    kick, the second half kick; if advance, the next step's first half kick, the drift and the
    zeroing of f, tq.
    Each sphere sees the serial step's operations in the serial step's order. Writes out =
    (second-kick damping work, first-kick damping work (J), largest squared displacement since the
    list build (m^2)). Compiled without fast math, like the serial kicks (same rounding)."""
    sums[:, :] = 0.0
    f, tq, fb, tb = g.f, g.tq, pairs.fb, pairs.tb
    v, w, m, fd, tqd = g.v, g.w, g.m, g.fd, g.tqd
    damped = par.alpha > 0.0
    gravitating = par.gravity[0] != 0.0 or par.gravity[1] != 0.0 or par.gravity[2] != 0.0
    if forces:
        for b in range(fb.shape[0]):
            _add_buffer_rows(fb, tb, b, max(lo, rows[b + 1]), hi, f, tq)
        _wall_rows(lo, hi, g, walls, sums, dt_inc, par.yade)
        if _loaded(par):
            for i in range(lo, hi):
                _load_of(i, v, w, m, f, tq, fd, tqd, par.alpha, par.gravity, gravitating)
    w2 = 0.0
    w1 = 0.0
    dmax2 = 0.0
    for i in range(lo, hi):
        if kick:
            w2 += _kick_of(i, g, h, damped)
        if advance:
            w1 += _kick_of(i, g, h, damped)
            dmax2 = max(dmax2, _drift_of(i, g, dt))
            _zero_forces_of(i, f, tq)
    out[0] = w2
    out[1] = w1
    out[2] = dmax2


@njit(cache=True, parallel=True)
def sphere_pass_parallel(g, walls, par, pairs, rows, dt_inc, h, dt, forces, kick, advance):
    """The per-sphere pass of the parallel step (:func:`_sphere_rows`) on T = pairs.fb.shape[0] + 1
    row ranges of about equal cost (:func:`sphere_ranges`), one per prange iteration, with
    per-range wall sums and work added in range order (deterministic for a given T; T = 1 does what
    the serial step does, in its order).
    Returns (wall dissipation (J), wall power (W), Yade's wall D_nc (J), second-kick damping work,
    first-kick damping work (J), largest squared displacement since the list build (m^2)); the
    wall sums are written to walls.force, walls.moment when forces."""
    n = g.x.shape[0]
    nchunks = pairs.fb.shape[0] + 1
    # np.empty (zeroed per chunk in _sphere_rows): np.zeros here would be two more parallel regions
    sums = np.empty((nchunks, walls.cur.shape[0], 9 if par.yade else 8))
    out = np.empty((nchunks, 3))
    bounds = sphere_ranges(rows, n)
    for c in prange(nchunks):
        _sphere_rows(bounds[c], bounds[c + 1], g, walls, par, pairs, rows, sums[c], out[c], dt_inc, h, dt, forces,
                     kick, advance)
    w2 = out[0, 0]
    w1 = out[0, 1]
    dmax2 = out[0, 2]
    for c in range(1, nchunks):
        w2 += out[c, 0]
        w1 += out[c, 1]
        dmax2 = max(dmax2, out[c, 2])
        for k in range(sums.shape[1]):
            for q in range(sums.shape[2]):
                sums[0, k, q] += sums[c, k, q]
    dw = 0.0
    power = 0.0
    dnc = 0.0
    if forces:
        dw, power, dnc = _wall_totals(sums[0], walls.force, walls.moment)
    return dw, power, dnc, w2, w1, dmax2


@njit(cache=True)
def rebuild_pairs(g, pairs, par):
    """A new neighbour list at the current positions (history carried over, g.x_build updated; the
    parallel buffers, per sphere, are kept). Returns the new :class:`Pairs`."""
    start, js, xi = build_neighbour_list(g.x, g.r, par.skin, pairs.start, pairs.js, pairs.xi)
    _copy(g.x, g.x_build)
    return Pairs(start, js, xi, pairs.fb, pairs.tb)


@njit(cache=True)
def run_steps_serial(n_steps, dt, g, pairs, walls, par, acc, counters):
    """Advance n_steps velocity-Verlet steps (translation + rotation) of the records g
    (:class:`Grains`), pairs (:class:`Pairs`), walls (:class:`WallState`) with the parameters par
    (:class:`Params`).

    acc (float64[6]): t, dissipated_friction, dissipated_damping, work_walls, wall power at t,
    dissipated_incremental (Yade's conventions only). counters (int64[2]): step, number of
    neighbour-list rebuilds. Wall work is the trapezoidal integral of the wall power, the damping
    work is exact per half kick, friction dissipation is the spring energy removed by the Coulomb
    return mapping. Returns the (possibly rebuilt) :class:`Pairs`.
    """
    h = 0.5 * dt
    half_skin2 = 0.25 * par.skin * par.skin
    damped = par.alpha > 0.0
    for _ in range(n_steps):
        work, dmax2 = kick_drift_serial(g, h, dt, damped)
        acc[2] -= work
        acc[0] = (counters[0] + 1) * dt
        if dmax2 > half_skin2:
            pairs = rebuild_pairs(g, pairs, par)
            counters[1] += 1
        if par.yade:
            _copy(walls.cur, walls.cur_prev)
        wall_geometry(acc[0], walls)
        diss, power, dnc = compute_forces_serial(g, pairs, walls, par, dt)
        if par.yade:
            acc[5] += dnc
        acc[1] += diss
        acc[3] += h * (acc[4] + power)
        acc[4] = power
        acc[2] -= kick_serial(g, h, damped)
        counters[0] += 1
    return pairs


@njit(cache=True)
def run_steps_parallel(n_steps, dt, g, pairs, walls, par, acc, counters):
    """:func:`run_steps_serial` with threads, two parallel regions per step: the sphere-sphere
    scatter on T = pairs.fb.shape[0] + 1 row chunks (:func:`scatter_parallel`), then one per-sphere
    pass on T row ranges (:func:`sphere_pass_parallel`: chunk buffers, walls, gravity/damping,
    second half kick, and the next step's first half kick, drift and zeroing); one more pass before
    the first step. The same operations per sphere in the same order as the serial step, so
    deterministic for a given T and T = 1 is the serial variant bit for bit; the neighbour-list
    build and the wall planes stay serial."""
    h = 0.5 * dt
    half_skin2 = 0.25 * par.skin * par.skin
    law = _pair_law(par)
    rows = chunk_rows(pairs.start, pairs.fb.shape[0] + 1)
    _, _, _, _, work, dmax2 = sphere_pass_parallel(g, walls, par, pairs, rows, dt, h, dt, np.bool_(False),
                                                   np.bool_(False), np.bool_(True))
    for s in range(n_steps):
        acc[2] -= work
        acc[0] = (counters[0] + 1) * dt
        if dmax2 > half_skin2:
            pairs = rebuild_pairs(g, pairs, par)
            rows = chunk_rows(pairs.start, pairs.fb.shape[0] + 1)
            counters[1] += 1
        if par.yade:
            _copy(walls.cur, walls.cur_prev)
        wall_geometry(acc[0], walls)
        diss, dnc = scatter_parallel(g.x, g.v, g.w, g.r, pairs.start, pairs.js, pairs.xi, g.f, g.tq, pairs.fb,
                                     pairs.tb, rows, par.Estar, par.Gstar, law, dt, par.yade)
        dw, power, dncw, work2, work, dmax2 = sphere_pass_parallel(g, walls, par, pairs, rows, dt, h, dt,
                                                                   np.bool_(True), np.bool_(True), s + 1 < n_steps)
        if par.yade:
            acc[5] += dnc + dncw
        acc[1] += diss + dw
        acc[3] += h * (acc[4] + power)
        acc[4] = power
        acc[2] -= work2
        counters[0] += 1
    return pairs


def run_steps(n_steps, dt, g, pairs, walls, par, acc, counters):
    """:func:`run_steps_parallel` if par.parallel else :func:`run_steps_serial`, chosen in Python so
    that a process compiles only the variant it runs (example: ``pairs = run_steps(100, sim.dt,
    *sim.records(), sim.acc, sim.counters)``)."""
    return (run_steps_parallel if par.parallel else run_steps_serial)(n_steps, dt, g, pairs, walls, par, acc,
                                                                      counters)


# --------------------------------------------------------------------------------------------
# measurements (evaluated from the state, without advancing it)
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _stored_contact(delta, Rstar, Estar, Gstar, slip, mu, h0, h1, h2, yade):
    """A contact evaluated from its stored history h (no increment). Returns (F_n (N), c (the
    tangential force on body j is c h), elastic normal and tangential energies (J), at the Coulomb
    cap). Default: h = xi, c = -k_t; Yade's conventions: h = F_s, c = 1, F_n = F_n^H."""
    fh, _, kt = hertz_springs(delta, Rstar, Estar, Gstar)
    h2sum = h0 ** 2 + h1 ** 2 + h2 ** 2
    un = hertz_energy(fh, delta)
    if yade:
        ut = 0.0
        sliding = False
        if mu > 0.0:
            ut = shear_energy(h2sum, kt)
            sliding = h2sum >= (mu * fh) ** 2 * (1.0 - 1e-9)
        return fh, 1.0, un, ut, sliding
    sliding = slip > 0.0 and h2sum >= (slip * delta) ** 2 * (1.0 - 1e-9)
    return normal_force(fh, kt, h2sum, delta), -kt, un, 0.5 * kt * h2sum, sliding


@njit(cache=True)
def contact_state(g, pairs, walls, par):
    """Contacts at the current state. Returns (pair index of each sphere contact, sliding flag of
    each, wall-contact count per sphere, number of sliding wall contacts, elastic normal energy (J),
    elastic tangential energy (J), Love–Weber sum S (3, 3) in N m, compression positive):

        S = sum_pairs f_(i->j) (x) (x_j - x_i) + sum_walls f_(wall->i) (x) (x_i - x_c).

    With Yade's conventions (par.yade) the histories are shear forces (on j, on the wall), the
    sphere–wall Hertz radius is r/2, the elastic tangential energy |F_s|^2 / (2 k_s) and sliding is
    |F_s| = mu F_n.
    """
    x, r, start, js, xi, cur, xiw = g.x, g.r, pairs.start, pairs.js, pairs.xi, walls.cur, walls.xi
    yade = par.yade
    n = x.shape[0]
    npair = js.shape[0]
    contact = np.zeros(npair, dtype=np.bool_)
    slide = np.zeros(npair, dtype=np.bool_)
    nwall = np.zeros(n, dtype=np.int64)
    S = np.zeros((3, 3))
    un = 0.0
    ut = 0.0
    nws = 0
    for i in range(n):
        for p in range(start[i], start[i + 1]):
            j = js[p]
            b = np.empty(3)
            for a in range(3):
                b[a] = x[j, a] - x[i, a]
            d = math.sqrt(b[0] ** 2 + b[1] ** 2 + b[2] ** 2)
            delta = r[i] + r[j] - d
            if delta <= 0.0:
                continue
            contact[p] = True
            Rstar = r[i] * r[j] / (r[i] + r[j])
            fn, c, dun, dut, sliding = _stored_contact(delta, Rstar, par.Estar, par.Gstar, par.slip, par.mu,
                                                       xi[p, 0], xi[p, 1], xi[p, 2], yade)
            un += dun
            ut += dut
            slide[p] = sliding
            for a in range(3):
                fa = fn * b[a] / d + c * xi[p, a]
                for q in range(3):
                    S[a, q] += fa * b[q]
    for i in range(n):
        for k in range(cur.shape[0]):
            delta, _, _, _ = _wall_overlap(i, k, x, r, cur)
            if delta <= 0.0:
                continue
            nrm = cur[k, 3:6]
            nwall[i] += 1
            Rstar = 0.5 * r[i] if yade else r[i]
            fn, c, dun, dut, sliding = _stored_contact(delta, Rstar, walls.E[k], walls.G[k], walls.slip[k],
                                                       walls.mu[k], xiw[i, k, 0], xiw[i, k, 1], xiw[i, k, 2],
                                                       yade)
            un += dun
            ut += dut
            nws += sliding
            a_i = r[i] - 0.5 * delta
            for a in range(3):
                # force of the wall on the sphere: fn n - (tangential force on the wall)
                fa = fn * nrm[a] - c * xiw[i, k, a]
                for q in range(3):
                    S[a, q] += fa * (a_i * nrm[q])
    return contact, slide, nwall, nws, un, ut, S
