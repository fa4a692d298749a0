"""DEM engine speed: particle-steps per second in a dense confined packing, side by side with peers.

    python benchmarks/bench_dem.py                   # N = 1000 and 8000, serial and 2 threads
    python benchmarks/bench_dem.py --n 1000 --steps 2000 --peers yade liggghts
    python benchmarks/bench_dem.py --profile         # per-step cost breakdown (list, forces, integration)

Packing: polydisperse steel spheres (r = 1 +- 0.25 mm, mu_p = 0.15, frictionless walls) compressed
isotropically (walls at 1 m/s, local damping 0.3 during preparation) to phi = 0.66 and relaxed
(cached under --cache). Modes: `static` (walls at rest) and `shear` (the two x walls rotate,
theta_m = gamma_m = 0.1, at the paper's fastest rate, inertial number I = 1e-4: 2 pi gamma_m
sqrt(M_p / P) / I steps per cycle; list rebuilds included). Peers (if installed, skipped with a
message otherwise): Yade (`yade -n -x`, Law2_ScGeom_MindlinPhys_Mindlin, one thread) and LIGGGHTS
(`pair_style gran model hertz tangential history`, one core) on the same packing and time step.
Prints a Markdown table; the figures are machine- and load-dependent: compare ratios measured in
the same run (the load average is printed with them).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STEEL = dict(E=210e9, nu=0.27, rho=7850.0, mu=0.15)


def make_packing(n_side: int, phi_target: float, cache: Path, seed: int = 0):
    """Dense packing of n_side^3 spheres: lattice -> isotropic compression -> relaxation."""
    import dem

    path = cache / f"packing_{n_side}_{phi_target:.3f}_{seed}.npz"
    if path.exists():
        return dem.Simulation.load_checkpoint(path)
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = g * 2.6e-3 + 1.5e-3
    r = rng.uniform(0.75e-3, 1.25e-3, len(x))
    mat = dem.Material(**STEEL)
    side = (n_side - 1) * 2.6e-3 + 3.0e-3
    sim = dem.Simulation(dem.Particles.from_positions(x, r, mat), dem.Walls.box([0, 0, 0], [side] * 3),
                         mat, local_damping=0.3)
    v_spheres = float(np.sum(4 / 3 * np.pi * r**3))
    for k in range(6):
        sim.set_wall_motion(k, velocity=sim.wall_planes()[1][k] * 1.0)
    while True:
        pts = sim.wall_planes()[0]
        box = pts[1::2] - pts[0::2]
        phi = v_spheres / (box[0, 0] * box[1, 1] * box[2, 2])
        if phi >= phi_target:
            break
        sim.run(500)
    for k in range(6):
        sim.set_wall_motion(k)
    sim.run(5000)
    sim.local_damping = 0.0
    sim.run(2000)
    cache.mkdir(parents=True, exist_ok=True)
    sim.save_checkpoint(path)
    return dem.Simulation.load_checkpoint(path)


GAMMA_M, INERTIAL_NUMBER = 0.1, 1e-4
#: numba threading layer of the timed cases (--threading-layer): TBB starts slowly but runs fastest
THREADING_LAYER = "omp"


def wall_pressure(sim) -> float:
    """P = trace/3 of the wall stresses (Pa)."""
    lo, hi = box_of(sim)
    side = np.diag(hi - lo)
    f = sim.measure()["wall_force"]
    sigma = [(abs(f[2 * k, k]) + abs(f[2 * k + 1, k])) / (2 * side[(k + 1) % 3] * side[(k + 2) % 3])
             for k in range(3)]
    return float(np.mean(sigma))


def steps_per_cycle(sim) -> int:
    """Paper's shear rate: 2 pi gamma_m sqrt(M_p / P) / (I c_dt) steps per cycle at I = 1e-4."""
    P = wall_pressure(sim)
    return int(2 * np.pi * GAMMA_M * math.sqrt(sim.material.M_p / P) / (INERTIAL_NUMBER * sim.dt_factor))


def box_of(sim):
    pts = sim.wall_planes()[0]
    return pts[0::2].copy(), pts[1::2].copy()


def time_engine(packing: Path, mode: str, parallel: bool, threads: int, n_steps: int, chunks: int = 5):
    """Seconds per step of the engine after a warm-up: the fastest of `chunks` consecutive chunks
    (wall clock; on a shared machine the fastest chunk is the least disturbed one) and the CPU time
    per step (serial: of the calling thread, immune to time-slicing; parallel: of the whole process,
    all threads, i.e. the work of the parallel variant, spin-waiting included). Also the rebuilds."""
    import numba

    import dem

    numba.set_num_threads(threads)
    sim = dem.Simulation.load_checkpoint(packing, parallel=parallel)
    if mode == "shear":
        for k in (0, 1):
            sim.set_wall_motion(k, theta_m=GAMMA_M, omega=2 * np.pi / (steps_per_cycle(sim) * sim.dt))
    sim.run(20)  # compile / warm caches
    r0 = sim.n_rebuilds
    per = max(1, n_steps // chunks)
    walls, cpus = [], []
    clock = time.process_time if parallel else time.thread_time
    for _ in range(chunks):
        t0, c0 = time.perf_counter(), clock()
        sim.run(per)
        walls.append((time.perf_counter() - t0) / per)
        cpus.append((clock() - c0) / per)
    return min(walls), min(cpus), sim.n_rebuilds - r0, sim.measure()


def time_engine_isolated(packing: Path, mode: str, parallel: bool, threads: int, n_steps: int):
    """:func:`time_engine` in a fresh process, so that thread pools of earlier cases (which keep
    spinning for a while) neither steal CPU from nor add CPU time to this case."""
    code = ("import sys, json; sys.path.insert(0, %r); import bench_dem as b; from pathlib import Path; "
            "s, c, r, _ = b.time_engine(Path(%r), %r, %r, %d, %d); print('RESULT', json.dumps([s, c, r]))"
            % (str(Path(__file__).parent), str(packing), mode, parallel, threads, n_steps))
    env = dict(os.environ, NUMBA_THREADING_LAYER=THREADING_LAYER)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    import json

    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("RESULT"))
    return tuple(json.loads(line.split(" ", 1)[1]))


def profile(packing: Path, n_steps: int):
    """Per-step cost of the parts of a step, timed separately with the same kernels (CPU time of
    this thread, so that other processes on a loaded machine do not count)."""
    import dem
    from dem import kernels as K

    sim = dem.Simulation.load_checkpoint(packing)
    sim.run(10)
    grains, pairs, walls, params = sim.records()
    params = params._replace(alpha=0.0)
    out = {}
    K.compute_forces(grains, pairs, walls, params, 0.0)
    t0 = time.thread_time()
    for _ in range(n_steps):
        K.pair_forces_serial(sim.x, sim.v, sim.w, sim.r, sim.start, sim.js, sim.xi, sim.f, sim.tq,
                             sim.Estar, sim.Gstar, sim.slip, 0.0)
    out["sphere-sphere forces"] = (time.thread_time() - t0) / n_steps
    t0 = time.thread_time()
    for _ in range(n_steps):
        K.wall_forces_serial(grains, walls, params, 0.0)
    out["wall forces"] = (time.thread_time() - t0) / n_steps
    n_build = max(3, n_steps // 50)
    t0 = time.thread_time()
    for _ in range(n_build):
        K.build_neighbour_list(sim.x, sim.r, sim.skin, sim.start, sim.js, sim.xi)
    out["neighbour-list build (one)"] = (time.thread_time() - t0) / n_build
    t0 = time.thread_time()
    for _ in range(n_steps):
        # h = 0: the arithmetic of two half kicks without moving the packing
        K.kick_serial(grains, 0.0, False)
        K.kick_serial(grains, 0.0, False)
    out["integration (2 half kicks)"] = (time.thread_time() - t0) / n_steps
    step, cpu, _, _ = time_engine(packing, "static", False, 1, n_steps)
    out["whole step (static)"] = step
    out["whole step (static), thread CPU time"] = cpu
    return out


# ------------------------------------------------------------------------------------------ peers
YADE_SCRIPT = """
import time, numpy as np
d = np.loadtxt({data!r})
lo, hi = np.array({lo}), np.array({hi})
mat = O.materials.append(FrictMat(young={E}, poisson={nu}, density={rho}, frictionAngle=atan({mu})))
wmat = O.materials.append(FrictMat(young={E}, poisson={nu}, density={rho}, frictionAngle=0.0))
for row in d:
    O.bodies.append(sphere(row[:3], row[3], material=mat))
for ax in range(3):
    O.bodies.append(wall(lo[ax], axis=ax, sense=1, material=wmat))
    O.bodies.append(wall(hi[ax], axis=ax, sense=-1, material=wmat))
O.engines = [ForceResetter(),
             InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist={skin}),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                             [Ip2_FrictMat_FrictMat_MindlinPhys()],
                             [Law2_ScGeom_MindlinPhys_Mindlin()]),
             NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
O.dt = {dt}
O.run(50, True)
t0, c0 = time.time(), time.process_time()
O.run({steps}, True)
print("BENCH_SECONDS", time.time() - t0)
print("BENCH_CPU", time.process_time() - c0)
print("BENCH_CONTACTS", O.interactions.countReal())
"""

LIGGGHTS_SCRIPT = """
hard_particles yes
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data {data}
neighbor {skin} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {E}
fix m2 all property/global poissonsRatio peratomtype {nu}
fix m3 all property/global coefficientRestitution peratomtypepair 1 1.0
fix m4 all property/global coefficientFriction peratomtypepair 1 {mu}
pair_style gran model hertz tangential history
pair_coeff * *
fix wx1 all wall/gran model hertz tangential no_history primitive type 1 xplane {lo0}
fix wx2 all wall/gran model hertz tangential no_history primitive type 1 xplane {hi0}
fix wy1 all wall/gran model hertz tangential no_history primitive type 1 yplane {lo1}
fix wy2 all wall/gran model hertz tangential no_history primitive type 1 yplane {hi1}
fix wz1 all wall/gran model hertz tangential no_history primitive type 1 zplane {lo2}
fix wz2 all wall/gran model hertz tangential no_history primitive type 1 zplane {hi2}
fix integr all nve/sphere
timestep {dt}
thermo 100000
run 50
run {steps}
"""


def _child_cpu() -> float:
    import resource

    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def run_peer(name: str, sim, steps: int, workdir: Path):
    """(wall seconds per step, CPU seconds per step) of a peer code on the same packing and time
    step, or a reason string if unavailable. The CPU figure is the difference of the child CPU
    time of a run of `steps` and of a run of steps/4, so start-up and reading cost cancel."""
    lo, hi = box_of(sim)
    lo = [float(lo[k, k]) for k in range(3)]
    hi = [float(hi[k, k]) for k in range(3)]
    if name == "yade":
        exe = shutil.which("yade")
        if exe is None:
            return "yade not installed (apt-get install yade)"
        data = workdir / "yade_packing.txt"
        np.savetxt(data, np.column_stack([sim.x, sim.r]))

        def once(n):
            script = workdir / f"bench_yade_{n}.py"
            script.write_text(YADE_SCRIPT.format(data=str(data), lo=lo, hi=hi, **dict(STEEL, dt=sim.dt, steps=n,
                                                                                       skin=sim.skin)))
            env = dict(os.environ, OMP_NUM_THREADS="1")
            c0 = _child_cpu()
            out = subprocess.run([exe, "-n", "-j", "1", "-x", str(script)], capture_output=True, text=True,
                                 errors="replace", env=env, timeout=3600)
            cpu = _child_cpu() - c0
            match = re.search(r"BENCH_SECONDS ([0-9.eE+-]+)", out.stdout + out.stderr)
            if not match:
                return "yade failed: " + (out.stdout + out.stderr)[-300:]
            contacts = re.search(r"BENCH_CONTACTS (\d+)", out.stdout + out.stderr)
            print(f"    yade: {contacts.group(1) if contacts else '?'} interactions", flush=True)
            # Yade's own CPU clock around O.run: its start-up (Python, plugins) varies too much
            # for the difference of two runs
            own = re.search(r"BENCH_CPU ([0-9.eE+-]+)", out.stdout + out.stderr)
            return float(match.group(1)), float(own.group(1)) if own else cpu
    elif name == "liggghts":
        exe = shutil.which("liggghts") or shutil.which("lmp_serial")
        if exe is None:
            return "liggghts not installed (apt-get install liggghts)"
        data = workdir / "liggghts.data"
        pad = 1e-3
        lines = ["LIGGGHTS packing", "", f"{sim.n} atoms", "1 atom types", ""]
        for k, axis in enumerate("xyz"):
            lines.append(f"{lo[k] - pad} {hi[k] + pad} {axis}lo {axis}hi")
        lines += ["", "Atoms", ""]
        for i in range(sim.n):
            # atom-ID type diameter density x y z
            xi, yi, zi = (float(c) for c in sim.x[i])
            lines.append(f"{i + 1} 1 {2 * float(sim.r[i])!r} {STEEL['rho']} {xi!r} {yi!r} {zi!r}")
        data.write_text("\n".join(lines) + "\n")

        def once(n):
            script = workdir / f"in.bench_{n}"
            script.write_text(LIGGGHTS_SCRIPT.format(data=str(data), lo0=lo[0], hi0=hi[0], lo1=lo[1], hi1=hi[1],
                                                     lo2=lo[2], hi2=hi[2], **dict(STEEL, dt=sim.dt, steps=n,
                                                                                 skin=sim.skin)))
            c0 = _child_cpu()
            out = subprocess.run([exe, "-in", str(script), "-log", str(workdir / "log.liggghts")],
                                 capture_output=True, text=True, errors="replace", cwd=workdir, timeout=3600)
            cpu = _child_cpu() - c0
            loops = re.findall(r"Loop time of ([0-9.eE+-]+) on 1 procs for (\d+) steps", out.stdout)
            if not loops:
                return "liggghts failed: " + (out.stdout + out.stderr)[-300:]
            return float(loops[-1][0]), cpu
    else:
        return f"unknown peer {name}"
    if name == "yade":
        res = once(steps)
        return res if isinstance(res, str) else (res[0] / steps, res[1] / steps)
    small = max(1, steps // 4)
    first, second = once(small), once(steps)
    for res in (first, second):
        if isinstance(res, str):
            return res
    return second[0] / steps, (second[1] - first[1]) / (steps - small)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, nargs="+", default=[1000, 8000], help="particle counts (cubes)")
    parser.add_argument("--steps", type=int, default=3000, help="timed steps per case (default 3000)")
    parser.add_argument("--phi", type=float, default=0.66, help="packing volume fraction (default 0.66)")
    parser.add_argument("--threads", type=int, default=2, help="threads of the parallel variant")
    parser.add_argument("--peers", nargs="*", default=["yade", "liggghts"], help="peer codes to run")
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "beamdamp-bench-dem")
    parser.add_argument("--profile", action="store_true", help="print the per-step cost breakdown")
    parser.add_argument("--threading-layer", default="omp", choices=["workqueue", "omp", "tbb"],
                        help="numba threading layer of the parallel cases (default omp; tbb needs the tbb package, not a dependency)")
    args = parser.parse_args(argv)
    global THREADING_LAYER
    THREADING_LAYER = args.threading_layer
    print(f"load: {os.getloadavg()}  cores: {os.cpu_count()}  threading layer: {THREADING_LAYER}", flush=True)
    rows = []
    for n in args.n:
        n_side = round(n ** (1 / 3))
        sim = make_packing(n_side, args.phi, args.cache)
        packing = args.cache / f"packing_{n_side}_{args.phi:.3f}_0.npz"
        m = sim.measure()
        lo, hi = box_of(sim)
        phi = float(np.sum(4 / 3 * np.pi * sim.r**3) / np.prod(np.diag(hi - lo)))
        print(f"N={sim.n}: phi={phi:.3f} Z={m['Z']:.2f} Z_nr={m['Z_no_rattlers']:.2f} "
              f"P={wall_pressure(sim):.3g} Pa, shear: {steps_per_cycle(sim)} steps per cycle", flush=True)
        if args.profile:
            for part, sec in profile(packing, args.steps).items():
                print(f"  {part:32s} {sec * 1e6:9.1f} us  ({sim.n / sec / 1e6:6.2f} M particle-steps/s)")
        for mode in ("static", "shear"):
            for parallel, threads in ((False, 1), (True, 1), (True, args.threads)):
                sec, cpu, rebuilds = time_engine_isolated(packing, mode, parallel, threads, args.steps)
                rate = sim.n / sec
                label = f"beamdamp.dem {'parallel ' + str(threads) + ' threads' if parallel else 'serial'}"
                rows.append((sim.n, mode, label, rate, rebuilds, sim.n / cpu))
                print(f"  {mode:6s} {label:32s} {rate / 1e6:7.2f} M particle-steps/s (wall), "
                      f"{sim.n / cpu / 1e6:7.2f} (CPU)  rebuilds {rebuilds}", flush=True)
        with tempfile.TemporaryDirectory() as tmp:
            for peer in args.peers:
                steps = max(200, args.steps // 5) if peer == "yade" else args.steps
                res = run_peer(peer, sim, steps, Path(tmp))
                if isinstance(res, str):
                    print(f"  {peer}: skipped: {res}", flush=True)
                    continue
                wall, cpu = res
                rows.append((sim.n, "static", f"{peer} (1 thread)", sim.n / wall, None, sim.n / cpu))
                print(f"  static {peer:32s} {sim.n / wall / 1e6:7.2f} M particle-steps/s (wall), "
                      f"{sim.n / cpu / 1e6:7.2f} (CPU)", flush=True)
    print(f"\nload after: {os.getloadavg()}\n")
    print("| N | mode | code | M particle-steps/s, wall | ratio (wall) | M particle-steps/s, CPU | "
          "ratio (CPU) | rebuilds |")
    print("|---|---|---|---|---|---|---|---|")
    for n, mode, label, rate, rebuilds, cpu_rate in rows:
        ref = next(r for nn, mo, la, r, *_ in rows if nn == n and mo == "static" and la.endswith("serial"))
        ref_cpu = next(c for nn, mo, la, r, _, c in rows if nn == n and mo == "static" and la.endswith("serial"))
        cpu_txt = "" if math.isnan(cpu_rate) else f"{cpu_rate / 1e6:.2f} | {cpu_rate / ref_cpu:.2f}"
        if "parallel" in label:  # process CPU of all threads: per-core throughput of the variant
            cpu_txt = f"{cpu_rate / 1e6:.2f} (all threads) | {cpu_rate / ref_cpu:.2f}"
        print(f"| {n} | {mode} | {label} | {rate / 1e6:.2f} | {rate / ref:.2f} | {cpu_txt or ' | '} | "
              f"{'' if rebuilds is None else rebuilds} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
