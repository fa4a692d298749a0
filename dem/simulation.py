"""The DEM simulation object: state arrays, time stepping, measurements and checkpoints."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from constitutive.files import write_atomic
from dem.bodies import Material, Particles, Walls, effective_moduli
from dem.measure import time_step, two_body_time_step

CHECKPOINT_FORMAT = 1

#: contact-law conventions (Simulation(conventions=...)); the first is the default
CONVENTIONS = ("default", "yade")

#: state arrays saved in a checkpoint (everything the step depends on)
_STATE_ARRAYS = (
    "x", "v", "w", "r", "m", "f", "tq", "fd", "tqd", "start", "js", "xi", "x_build",
    "wpoint", "wnormal", "wvel", "wpivot", "waxis", "wtheta_m", "womega", "wt0", "wmu",
    "wE_in", "wnu_in", "wE", "wG", "xiw", "wall_force", "wall_moment", "cur", "acc", "counters",
    "gravity",
)


def rayleigh_dt_factor(nu: float) -> float:
    """Largest accepted dt_factor: the Rayleigh-wave time step across the smallest sphere,
    pi r sqrt(rho/G) / (0.1631 nu + 0.8766), divided by the P-wave transit time r sqrt(rho/M_p)."""
    M_over_G = 2.0 * (1.0 - nu) / (1.0 - 2.0 * nu)
    return math.pi * math.sqrt(M_over_G) / (0.1631 * nu + 0.8766)


class Simulation:
    """Hertz–Mindlin spheres between moving planar walls, velocity-Verlet time stepping.

    Time step (the paper's, c_dt = dt_factor): dt = c_dt min_i r_i / sqrt(M_p / rho), with
    M_p = E (1 - nu) / ((1 + nu)(1 - 2 nu)); accepted c_dt in (0, rayleigh_dt_factor(nu)]
    (= 6.08 for nu = 0.27; the paper uses 1). local_damping: Cundall coefficient alpha in [0, 1),
    force -alpha |F| sign(v) per component (preparation only; set ``sim.local_damping = 0`` before
    shearing). skin: Verlet-list skin (m), default 0.1 min r. gravity: (3,) m/s^2, default 0.
    Sphere contacts use `material` (E*, G*, mu_p); a wall's E, nu default to the grains'.
    conventions: "default" (the engine's integrable Hertz–Mindlin law, docs/dem-engine.md) or
    "yade" (Yade's Law2_ScGeom_MindlinPhys_Mindlin: incremental shear force dF_s = -k_s(delta) du_s,
    never rescaled, turned with the contact including the twist about the normal, capped at
    mu F_n^Hertz; sphere–wall Hertz radius r/2 as Yade's box–sphere contact). With "yade" the
    stored history is the shear force (N), and ``measure()["dissipated_incremental"]`` is the
    energy the non-potential spring takes out (either sign), part of the energy balance.

    Example::

        sim = Simulation(particles, Walls.box(lo, hi), steel)
        sim.run(1000)
        m = sim.measure()   # energies, wall forces, Z, ...
    """

    def __init__(self, particles: Particles, walls: Walls, material: Material, dt_factor: float = 1.0,
                 local_damping: float = 0.0, parallel: bool = False, skin: float | None = None,
                 gravity=(0.0, 0.0, 0.0), conventions: str = "default"):
        if conventions not in CONVENTIONS:
            raise ValueError(f"conventions must be one of {', '.join(CONVENTIONS)}, got {conventions!r}")
        self.conventions = conventions
        if not isinstance(material, Material):
            raise ValueError("material must be a dem.Material")
        c_max = rayleigh_dt_factor(material.nu)
        dt_factor = float(dt_factor)
        if not (0.0 < dt_factor <= c_max):
            raise ValueError(
                f"dt_factor must be in (0, {c_max:.3g}] (time step above the Rayleigh stability bound "
                f"for nu={material.nu}), got {dt_factor!r}")
        self.material = material
        self.dt_factor = dt_factor
        self.dt = float(time_step(float(particles.r.min()), material.E, material.nu, material.rho, dt_factor))
        self.parallel = bool(parallel)
        n = particles.n
        self.x = particles.x.copy()
        self.v = particles.v.copy()
        self.w = particles.w.copy()
        self.r = particles.r.copy()
        self.m = particles.m.copy()
        self.skin = 0.1 * float(self.r.min()) if skin is None else float(skin)
        if not (math.isfinite(self.skin) and self.skin > 0.0):
            raise ValueError(f"skin must be a finite length > 0 (m), got {skin!r}")
        self.gravity = np.array(gravity, dtype=np.float64).reshape(3)
        self.f = np.zeros((n, 3))
        self.tq = np.zeros((n, 3))
        self.fd = np.zeros((n, 3))
        self.tqd = np.zeros((n, 3))
        # walls
        self.wpoint = walls.point.copy()
        self.wnormal = walls.normal.copy()
        self.wvel = walls.velocity.copy()
        self.wpivot = walls.pivot.copy()
        self.waxis = walls.axis.copy()
        self.wtheta_m = walls.theta_m.copy()
        self.womega = walls.omega.copy()
        self.wt0 = np.zeros(walls.n)
        self.wmu = walls.mu.copy()
        self.wE_in = walls.E.copy()
        self.wnu_in = walls.nu.copy()
        self.wE = np.empty(walls.n)
        self.wG = np.empty(walls.n)
        for k in range(walls.n):
            Ew = material.E if np.isnan(walls.E[k]) else walls.E[k]
            nuw = material.nu if np.isnan(walls.nu[k]) else walls.nu[k]
            self.wE[k], self.wG[k] = effective_moduli(material.E, material.nu, Ew, nuw)
        self.xiw = np.zeros((n, walls.n, 3))
        self.wall_force = np.zeros((walls.n, 3))
        self.wall_moment = np.zeros((walls.n, 3))
        self.cur = np.zeros((walls.n, 10))
        self.acc = np.zeros(6)
        self.counters = np.zeros(2, dtype=np.int64)
        self._alpha = 0.0
        self.local_damping = local_damping
        self.Estar, self.Gstar = effective_moduli(material.E, material.nu, material.E, material.nu)
        self._derive_slip()
        from dem import kernels

        self.start, self.js, self.xi = kernels.build_neighbour_list(
            self.x, self.r, self.skin, np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64),
            np.zeros((0, 3)))
        self.x_build = self.x.copy()
        self._alloc_buffers()
        self._evaluate(dt_inc=0.0)
        self.acc[4] = self._power

    # ---------------------------------------------------------------- state helpers
    def _derive_slip(self):
        """Coulomb limits |xi| <= slip * delta of sphere and wall contacts (kernels.slip_ratio)."""
        from dem.kernels import slip_ratio

        self.slip = slip_ratio(self.material.mu, self.Estar, self.Gstar)
        self.wslip = np.array([slip_ratio(mu, E, G) for mu, E, G in zip(self.wmu, self.wE, self.wG)])

    def _alloc_buffers(self):
        self._chunk_buffers()
        self.cur_prev = self.cur.copy()

    def _chunk_buffers(self):
        """The parallel variant's private force/torque buffers of row chunks 1..T-1, sized to numba's
        current thread count T (kernels.pair_forces_parallel); empty when serial or T = 1."""
        import numba

        extra = numba.get_num_threads() - 1 if self.parallel else 0
        if getattr(self, "fb", None) is None or self.fb.shape[0] != extra:
            self.fb = np.zeros((extra, self.n, 3))
            self.tb = np.zeros((extra, self.n, 3))

    def records(self):
        """The compiled kernels' records over this object's arrays, (grains, pairs, walls, params):
        :class:`dem.kernels.Grains`, :class:`~dem.kernels.Pairs`, :class:`~dem.kernels.WallState`,
        :class:`~dem.kernels.Params`. No copies: the kernels update the state in place.

        Example: ``dem.kernels.contact_state(*sim.records())``  # what :meth:`measure` reads
        """
        from dem import kernels

        self._chunk_buffers()
        grains = kernels.Grains(self.x, self.v, self.w, self.r, self.m, 1.0 / self.m, 1.0 / self.I, self.f,
                                self.tq, self.fd, self.tqd, self.x_build)
        pairs = kernels.Pairs(self.start, self.js, self.xi, self.fb, self.tb)
        walls = kernels.WallState(self.wpoint, self.wnormal, self.wvel, self.wpivot, self.waxis, self.wtheta_m,
                                  self.womega, self.wt0, self.wmu, self.wslip, self.wE, self.wG, self.xiw,
                                  self.wall_force, self.wall_moment, self.cur, self.cur_prev)
        params = kernels.Params(self.Estar, self.Gstar, self.slip, self.material.mu, self._alpha, self.gravity,
                                self.skin, self.yade, self.parallel)
        return grains, pairs, walls, params

    def _evaluate(self, dt_inc: float):
        """Forces at the current state (no history increment when dt_inc = 0)."""
        from dem import kernels

        grains, pairs, walls, params = self.records()
        kernels.wall_geometry(self.t, walls)
        if self.yade:
            self.cur_prev[:] = self.cur
        _, self._power, _ = kernels.compute_forces(grains, pairs, walls, params, dt_inc)

    @property
    def yade(self) -> bool:
        """True with Yade's contact conventions (``conventions="yade"``)."""
        return self.conventions == "yade"

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def t(self) -> float:
        """Time (s) = step * dt."""
        return float(self.counters[0]) * self.dt

    @property
    def step(self) -> int:
        return int(self.counters[0])

    @property
    def n_rebuilds(self) -> int:
        """Neighbour-list rebuilds since the start (the initial build excluded)."""
        return int(self.counters[1])

    @property
    def local_damping(self) -> float:
        """Cundall local damping coefficient alpha in [0, 1); 0 = none (required while shearing)."""
        return self._alpha

    @local_damping.setter
    def local_damping(self, alpha: float):
        alpha = float(alpha)
        if not (0.0 <= alpha < 1.0):
            raise ValueError(f"local_damping must be in [0, 1), got {alpha!r}")
        self._alpha = alpha
        if alpha == 0.0:
            self.fd[:] = 0.0
            self.tqd[:] = 0.0
        elif hasattr(self, "start"):
            self._evaluate(dt_inc=0.0)

    def set_friction(self, mu: float) -> None:
        """Change the inter-particle friction coefficient mu_p from now on (e.g. a preparation
        value, then the shear value). Stored tangential displacements above the new Coulomb limit
        are brought back to it, with dissipation, at the next step."""
        import dataclasses

        material = dataclasses.replace(self.material, mu=float(mu))  # validates mu
        from dem.kernels import slip_ratio

        self.slip = slip_ratio(material.mu, self.Estar, self.Gstar)  # validates the Coulomb limit
        self.material = material

    @property
    def I(self) -> np.ndarray:  # noqa: E743
        """Moments of inertia (2/5) m r^2 (kg m^2)."""
        return 0.4 * self.m * self.r**2

    def wall_planes(self):
        """Current wall points (nw, 3), unit normals (nw, 3) and pivots (nw, 3) at time t."""
        return self.cur[:, 0:3].copy(), self.cur[:, 3:6].copy(), self.cur[:, 6:9].copy()

    def set_wall_motion(self, k: int, velocity=None, theta_m=None, omega=None, pivot=None, axis=None):
        """Prescribe a new motion for wall k from now on (t0 = t): its current plane becomes the
        reference (point, normal); unspecified motion parameters are set to rest (velocity 0,
        theta_m 0); pivot and axis keep their current values unless given.

        Example: ``sim.set_wall_motion(1, theta_m=0.1, omega=2*np.pi*50)``  # +x wall, 50 Hz shear
        """
        nw = self.wpoint.shape[0]
        if not (0 <= int(k) < nw):
            raise ValueError(f"k (wall index) must be in [0, {nw - 1}], got {k!r}")
        k = int(k)
        self.wpoint[k] = self.cur[k, 0:3]
        self.wnormal[k] = self.cur[k, 3:6]
        self.wpivot[k] = self.cur[k, 6:9] if pivot is None else np.asarray(pivot, dtype=float).reshape(3)
        if axis is not None:
            a = np.asarray(axis, dtype=float).reshape(3)
            if not np.linalg.norm(a) > 0:
                raise ValueError("axis must be a non-zero vector")
            self.waxis[k] = a / np.linalg.norm(a)
        vel = np.zeros(3) if velocity is None else np.asarray(velocity, dtype=float).reshape(3)
        th = 0.0 if theta_m is None else float(theta_m)
        om = 0.0 if omega is None else float(omega)
        if not (np.all(np.isfinite(vel)) and math.isfinite(th) and math.isfinite(om)):
            raise ValueError("velocity, theta_m, omega must be finite")
        self.wvel[k] = vel
        self.wtheta_m[k] = th
        self.womega[k] = om
        self.wt0[k] = self.t
        # the wall velocity changed: re-evaluate so that the trapezoidal wall work uses it
        self._evaluate(dt_inc=0.0)
        self.acc[4] = self._power

    def set_wall_velocities(self, velocity, walls=None) -> None:
        """Walls translate at ``velocity`` (nw, 3) m/s from now on, none rotating: the
        servo-controlled preparation's update, one force re-evaluation for all walls (the
        per-wall :meth:`set_wall_motion` costs one each). ``walls``: indices of the walls to set
        (``velocity`` then (len(walls), 3)); the others keep their motion, rotation included (the
        pressure-controlled shear servoes the y walls while the x walls rotate)."""
        k = np.arange(self.wpoint.shape[0]) if walls is None else np.asarray(walls, dtype=np.int64).reshape(-1)
        vel = np.asarray(velocity, dtype=float).reshape(k.size, 3)
        if not np.all(np.isfinite(vel)):
            raise ValueError("velocity must be finite")
        self.wpoint[k] = self.cur[k, 0:3]
        self.wnormal[k] = self.cur[k, 3:6]
        self.wpivot[k] = self.cur[k, 6:9]
        self.wvel[k] = vel
        self.wtheta_m[k] = 0.0
        self.womega[k] = 0.0
        self.wt0[k] = self.t
        self._evaluate(dt_inc=0.0)
        self.acc[4] = self._power

    def set_time_step(self, dt: float) -> None:
        """Use the time step ``dt`` (s) from now on (e.g. one from the contact stiffness, see
        :meth:`contact_time_step`). Allowed only while no wall rotates: time is step * dt, so every
        wall's motion is re-referenced to its current plane at the new time."""
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite time > 0 (s), got {dt!r}")
        if np.any(self.wtheta_m != 0.0):
            raise ValueError("set_time_step: a wall rotates; change the time step only between phases")
        velocity = self.wvel.copy()
        self.dt = dt
        self.acc[0] = self.t
        self.set_wall_velocities(velocity)

    def contact_stiffness(self):
        """Tangent stiffnesses of the current contacts, for time steps and servo gains.

        Returns ``(k_n, k_t, inv_m)`` for sphere-sphere contacts then sphere-wall contacts:
        k_n = dF_n/d delta = 2 E* sqrt(R* delta), k_t = 8 G* sqrt(R* delta) (N/m, the Hertz-Mindlin
        springs of :func:`dem.kernels.hertz_springs`), and inv_m = 1/m_i + 1/m_j (1/kg; a wall
        has infinite mass).
        """
        from dem.kernels import hertz_springs

        springs = hertz_springs.py_func  # the compiled kernels' formula, on arrays
        i, j, _, _ = self.contacts()
        d = np.linalg.norm(self.x[j] - self.x[i], axis=1)
        delta = np.maximum(self.r[i] + self.r[j] - d, 0.0)
        _, k_n, k_t = springs(delta, self.r[i] * self.r[j] / (self.r[i] + self.r[j]), self.Estar, self.Gstar)
        kn = [k_n]
        kt = [k_t]
        inv_m = [1.0 / self.m[i] + 1.0 / self.m[j]]
        points, normals, _ = self.wall_planes()
        for k in range(points.shape[0]):
            delta_w = self.r - np.einsum("ij,j->i", self.x - points[k], normals[k])
            touch = delta_w > 0.0
            _, k_n, k_t = springs(delta_w[touch], self.r[touch], self.wE[k], self.wG[k])
            kn.append(k_n)
            kt.append(k_t if self.wmu[k] > 0.0 else np.zeros_like(k_t))
            inv_m.append(1.0 / self.m[touch])
        return np.concatenate(kn), np.concatenate(kt), np.concatenate(inv_m)

    def contact_time_step(self, factor: float) -> float:
        """dt = factor * min over contacts of 2 / omega_c (s), with omega_c the larger of the
        contact's normal and tangential two-body frequencies (:func:`dem.measure.two_body_time_step`
        of :meth:`contact_stiffness`). factor = 1 is the velocity-Verlet limit of an isolated
        contact; a packing, whose particles carry several contacts, needs less (docs/dem-engine.md:
        measured). Returns inf without contacts."""
        return two_body_time_step(*self.contact_stiffness(), factor)

    # ---------------------------------------------------------------- stepping
    def run(self, n_steps: int) -> None:
        """Advance n_steps time steps (sim.t, sim.step advance)."""
        from dem import kernels

        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        if n_steps == 0:
            return
        grains, pairs, walls, params = self.records()
        self.start, self.js, self.xi, self.fb, self.tb = kernels.run_steps(n_steps, self.dt, grains, pairs, walls, params, self.acc, self.counters)

    # ---------------------------------------------------------------- measurements
    def contacts(self):
        """Sphere–sphere contacts now: (i, j, sliding) arrays, and wall-contact count per sphere."""
        from dem import kernels

        contact, slide, nwall, _, _, _, _ = self._contact_state()
        rows = np.repeat(np.arange(self.n), np.diff(self.start))
        return rows[contact], self.js[contact], slide[contact], nwall

    def _contact_state(self):
        from dem import kernels

        grains, pairs, walls, params = self.records()
        return kernels.contact_state(grains, pairs, walls, params)

    def contact_count(self) -> np.ndarray:
        """Number of contacts (spheres and walls) of each sphere."""
        i, j, _, nwall = self.contacts()
        return np.bincount(i, minlength=self.n) + np.bincount(j, minlength=self.n) + nwall

    def measure(self) -> dict:
        """Measurements at the current state (SI units).

        wall_force, wall_moment (nw, 3): force exerted by the grains on each wall and its moment
        about the wall's current pivot (N, N m). stress_sum (3, 3): Love–Weber sum
        S = sum_pairs f_ij (x) (x_j - x_i) + sum_walls f_wi (x) (x_i - x_c) (N m, compression
        positive; sigma = S / V). n_contacts (sphere–sphere), n_wall_contacts, Z = 2 n_contacts / N,
        Z_no_rattlers = 2 n_c' / N' after removing, iteratively, the rattlers (spheres with fewer than
        :func:`rattler_min_contacts` contacts at the current friction: 2 with friction, 4 without;
        walls count as contacts), n_rattlers, rattler_min_contacts, n_sliding (sphere–sphere + wall
        contacts at the Coulomb cap).
        Energies (J): kinetic_translational, kinetic_rotational, elastic_normal (sum (8/15) E*
        sqrt(R*) delta^(5/2)), elastic_tangential (sum k_t |xi|^2 / 2), potential_gravity
        (-sum m g.x), and cumulative since the start: dissipated_friction, dissipated_damping,
        work_walls (work done by the walls on the grains), dissipated_incremental (with
        conventions="yade": the energy the non-potential incremental shear spring takes out, either
        sign; 0 otherwise). Energy balance:
        E_kin + E_el + E_grav + D_friction + D_damping + D_incremental - W_walls = const.
        """
        from dem import kernels

        contact, slide, nwall, nws, un, ut, S = self._contact_state()
        rows = np.repeat(np.arange(self.n), np.diff(self.start))
        ci, cj = rows[contact], self.js[contact]
        min_contacts = rattler_min_contacts(self.material.mu)
        z_nr, n_rattlers = _z_without_rattlers(ci, cj, nwall, self.n, min_contacts)
        I = self.I
        return {
            "t": self.t,
            "step": self.step,
            "wall_force": self.wall_force.copy(),
            "wall_moment": self.wall_moment.copy(),
            "stress_sum": S,
            "n_contacts": int(contact.sum()),
            "n_wall_contacts": int(nwall.sum()),
            "Z": 2.0 * float(contact.sum()) / self.n,
            "Z_no_rattlers": z_nr,
            "n_rattlers": n_rattlers,
            "rattler_min_contacts": min_contacts,
            "n_sliding": int(slide.sum()) + int(nws),
            "kinetic_translational": float(0.5 * np.sum(self.m[:, None] * self.v**2)),
            "kinetic_rotational": float(0.5 * np.sum(I[:, None] * self.w**2)),
            "elastic_normal": float(un),
            "elastic_tangential": float(ut),
            "potential_gravity": float(-np.sum(self.m * (self.x @ self.gravity))),
            "dissipated_friction": float(self.acc[1]),
            "dissipated_damping": float(self.acc[2]),
            "work_walls": float(self.acc[3]),
            "dissipated_incremental": float(self.acc[5]),
            "conventions": self.conventions,
            "local_damping": self._alpha,
            "n_rebuilds": self.n_rebuilds,
        }

    # ---------------------------------------------------------------- checkpoints
    def save_checkpoint(self, path, extra: dict | None = None, overwrite: bool = False) -> Path:
        """Save the complete state (including tangential contact history) to one .npz file,
        atomically. `extra`: arrays the caller wants restored with it (e.g. an RNG state), read back
        as ``sim.extra``. Refuses to replace an existing file unless overwrite=True."""
        path = Path(path)
        if path.exists() and not overwrite:
            raise FileExistsError(17, "checkpoint exists (pass overwrite=True)", str(path))
        data = {name: getattr(self, name) for name in _STATE_ARRAYS}
        mat = self.material
        data["scalars"] = np.array([self.dt_factor, self.dt, self.skin, self._alpha, mat.E, mat.nu,
                                    mat.rho, mat.mu, float(self.parallel)])
        data["format"] = np.array(CHECKPOINT_FORMAT)
        data["conventions"] = np.array(self.conventions)
        for key, value in (extra or {}).items():
            data["extra__" + key] = np.asarray(value)
        return write_atomic(path, lambda handle: np.savez(handle, **data))

    @classmethod
    def load_checkpoint(cls, path, parallel: bool | None = None) -> "Simulation":
        """Restore a simulation saved by :meth:`save_checkpoint`; continuing it is bit-identical to
        never having stopped (same `parallel` setting)."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(2, "no such checkpoint", str(path))
        with np.load(path) as z:
            fmt = int(z["format"])
            if fmt != CHECKPOINT_FORMAT:
                raise ValueError(f"checkpoint format must be {CHECKPOINT_FORMAT}, got {fmt} ({path})")
            sim = cls.__new__(cls)
            for name in _STATE_ARRAYS:
                setattr(sim, name, np.array(z[name]))
            sc = z["scalars"]
            sim.extra = {k[len("extra__"):]: np.array(z[k]) for k in z.files if k.startswith("extra__")}
            # checkpoints written before the conventions existed: default conventions, 5 accumulators
            sim.conventions = str(z["conventions"]) if "conventions" in z.files else "default"
        if sim.acc.shape[0] < 6:
            sim.acc = np.concatenate([sim.acc, np.zeros(6 - sim.acc.shape[0])])
        sim.dt_factor, sim.dt, sim.skin, sim._alpha = float(sc[0]), float(sc[1]), float(sc[2]), float(sc[3])
        sim.material = Material(E=float(sc[4]), nu=float(sc[5]), rho=float(sc[6]), mu=float(sc[7]))
        sim.parallel = bool(sc[8]) if parallel is None else bool(parallel)
        sim.Estar, sim.Gstar = effective_moduli(sim.material.E, sim.material.nu, sim.material.E,
                                                sim.material.nu)
        sim._derive_slip()
        sim._alloc_buffers()
        return sim


#: The rattler rule, one for every measurement (Z without rattlers, the jammed grains' energies): a
#: rattler carries no force and is removed, iteratively, when it has fewer contacts (walls included)
#: than a force-carrying grain needs. Without friction that is d + 1 = 4 in 3D (the contact forces
#: are normal: force balance with non-coplanar normals); with friction 2 (two opposite forces
#: balance, tangential forces hold the grain). The convention of the force-carrying backbone in
#: Agnolin & Roux, Phys. Rev. E 76, 061302 (2007), and of Silbert et al., Phys. Rev. E 65, 031304
#: (2002). The frictionless threshold on a frictional packing peels it away: frictional packings
#: carry Z ~ 4-4.6 with many grains on 2-3 contacts, and once a sheared glass packing's Z fell
#: below ~4.7 the cascade removed every grain (N = 8000: Z without rattlers 0 in 62 % of the shear's
#: samples, its mean 0.57; with the frictional rule 4.90 and 438 rattlers at the same state).
RATTLER_RULE = ("rattlers removed iteratively: fewer than 2 contacts with friction (mu > 0), fewer than 4 (d + 1) "
                "without; walls count as contacts")


def rattler_min_contacts(mu: float) -> int:
    """The least number of contacts (walls included) of a force-carrying sphere at friction ``mu``:
    2 with friction (mu > 0), 4 = d + 1 without (:data:`RATTLER_RULE`).

    >>> rattler_min_contacts(0.3), rattler_min_contacts(0.0)
    (2, 4)
    """
    return 2 if mu > 0.0 else 4


def jammed_mask(ci, cj, nwall, n, min_contacts):
    """Spheres left after iteratively removing those with fewer than ``min_contacts`` contacts
    (rattlers; walls count as contacts; ``min_contacts`` from :func:`rattler_min_contacts`).
    Returns a boolean mask (n,)."""
    return _peel(ci, cj, nwall, n, min_contacts)[0]


def _peel(ci, cj, nwall, n, min_contacts):
    alive = np.ones(n, dtype=bool)
    keep = np.ones(ci.shape[0], dtype=bool)
    while True:
        deg = np.bincount(ci[keep], minlength=n) + np.bincount(cj[keep], minlength=n) + nwall
        drop = alive & (deg < min_contacts)
        if not drop.any():
            break
        alive &= ~drop
        keep &= alive[ci] & alive[cj]
    return alive, keep


def _z_without_rattlers(ci, cj, nwall, n, min_contacts):
    """(Z, rattlers) after iteratively removing spheres with fewer than ``min_contacts`` contacts."""
    alive, keep = _peel(ci, cj, nwall, n, min_contacts)
    n_alive = int(alive.sum())
    z = 2.0 * float(keep.sum()) / n_alive if n_alive else 0.0
    return z, n - n_alive
