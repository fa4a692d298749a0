"""How the small-strain modulus of a pressure-prepared packing depends on the preparation's length.

One long servo run per seed (the *trunk*: the frictionless isotropic servo of dem.protocol, held at
the target pressure well past every exit rule) is branched at the servo steps where each exit rule
would have ended it (session 8's settled test over 5, 20, 50 compression-wave transits; the energy
exit, E_kin(jammed) <= 1e-3 E_el at three successive updates; the default 'quiet' settled test,
which also needs the window's mean E_kin(jammed) <= 1e-2 E_el) and at fixed servo lengths. Each branch
stops its servo there and goes on as any preparation does (frictional relaxation at fixed walls,
'still' or E_kin exit), then shears one cycle at gamma_m (constant pressure, the campaign's
protocol) and reports G_secant = tau_m / gamma_m. So every exit rule is measured on the very same
trajectory, and the modulus's convergence with preparation time is read off the fixed lengths.

    python benchmarks/preparation_age.py trunk --seed 0 -o /tmp/age/s0 --max-servo 500000
    python benchmarks/preparation_age.py branches -o /tmp/age/s0      # shear every branch
    python benchmarks/preparation_age.py run --seed 2 -o /tmp/age/default_s2   # the default exit
    python benchmarks/preparation_age.py table /tmp/age/s0 /tmp/age/s1

The grains and state are those of examples/glass_beads_30kPa.toml (glass, 30 kPa, N = 1000).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dem import protocol  # noqa: E402

SPEC = ROOT / "examples" / "glass_beads_30kPa.toml"
WINDOWS = (5.0, 20.0, 50.0)
FIXED = (100_000, 150_000, 200_000, 250_000, 300_000, 400_000)


def inputs(seed: int, gamma_m: float, n: int | None):
    from dem.campaign import preparation_inputs, read_spec

    spec = read_spec(SPEC)
    if n is not None:
        spec["campaign"]["n"] = n
    base = preparation_inputs(spec, spec["state"]["pressure"][0], seed)
    # the measurement: one quasi-static cycle (the protocol's 200-transit period floor), all of it measured
    return dataclasses.replace(base, gamma_m=gamma_m, cycles=1, skip_cycles=0, samples_per_cycle=200,
                               min_period_transits=None, noise_cycle=False, yes=True, max_hours=50.0)


class Trunk:
    """The patches of one trunk run: record every exit rule's first firing, branch there."""

    def __init__(self, out: Path, max_servo: int, fixed):
        self.out, self.max_servo = out, int(max_servo)
        self.pending: list[str] = []
        self.fired: dict[str, int] = {}
        self.fixed = sorted(int(f) for f in fixed if f < max_servo)
        self.driver = None
        self.in_servo = False
        self.good, self.last = 0, None
        self.log = open(out / "trunk.csv", "a")
        self.orig_settled = protocol.settled
        self.orig_energies = protocol._jammed_energies

    def servo_steps(self) -> int:
        d = self.driver.derived
        return int(self.driver.sim.step - d.get("servo_start_step", self.driver.sim.step))

    def settled(self, window, tol, target, records):
        if target is None or not self.in_servo:
            return self.orig_settled(window, tol, target, records)
        # the window holds the 50-transit records; the shorter rules test its tail. "settledK": the
        # session-8 rule (P and Z only, the records' first two columns); "quiet": the default rule
        # (5 transits, also the window's mean E_kin(jammed) / E_el <= SETTLE_EKIN)
        longest = records
        for transits in WINDOWS:
            k = max(protocol.SETTLE_MIN_UPDATES, int(np.ceil(longest * transits / max(WINDOWS))))
            tail = [rec[:2] for rec in window[-k:]]
            if f"settled{transits:g}" not in self.fired and len(window) >= k and self.orig_settled(tail, tol, target, k):
                self.fire(f"settled{transits:g}")
            if transits == protocol.SETTLE_TRANSITS_DEFAULT and "quiet" not in self.fired and len(window) >= k \
                    and self.orig_settled(window[-k:], tol, target, k):
                self.fire("quiet")
        if self.servo_steps() >= self.max_servo:
            self.in_servo = False
            protocol.SETTLE_TRANSITS = protocol.SETTLE_TRANSITS_DEFAULT  # the trunk's own relaxation as any
            return True
        return False

    def energies(self, sim):
        e_kin, e_el = self.orig_energies(sim)
        if not self.in_servo:
            return e_kin, e_el
        inp = self.driver.inputs
        _, P = protocol._wall_stress_state({"wall_force": sim.wall_force}, protocol._box_sides(sim), 0.0)
        ok = abs(P / inp.pressure - 1.0) <= inp.servo_tol and e_kin <= 1000.0 * inp.relax_tol * e_el
        step = int(sim.step)
        self.good = self.good + 1 if ok and self.last == step - protocol.SERVO_EVERY else (1 if ok else 0)
        self.last = step
        if self.good >= 3 and "energy" not in self.fired:
            self.fire("energy")
        return e_kin, e_el

    def fire(self, name):
        self.fired[name] = self.servo_steps()
        self.pending.append(name)
        print(f"fired {name} at servo step {self.fired[name]}", flush=True)

    def checkpoint(self, driver, phase, force=False):
        self.driver = driver
        if phase == "servo" and self.in_servo:
            s = self.servo_steps()
            while self.fixed and s >= self.fixed[0]:
                self.pending.append(f"fixed{self.fixed.pop(0)}")
            sim = driver.sim
            sides = protocol._box_sides(sim)
            _, P = protocol._wall_stress_state({"wall_force": sim.wall_force}, sides, 0.0)
            e_kin, e_el = self.orig_energies(sim)
            phi = driver.derived["volume_spheres"] / float(np.prod(sides))
            self.log.write(f"{s},{P:.6g},{phi:.6g},{protocol._z_no_rattlers(sim):.5g},{e_kin / e_el if e_el else np.inf:.4g}\n")
            self.log.flush()
        force = force or bool(self.pending and phase == "servo")
        ORIG_CHECKPOINT(driver, phase, force)
        if phase == "servo" and self.pending:
            for name in self.pending:
                dest = self.out / f"branch_{name}"
                if not dest.exists():
                    shutil.copytree(driver.folder, dest)
                    (dest / "branch.json").write_text(json.dumps({"name": name, "servo_steps": self.servo_steps()}))
            self.pending = []
            (self.out / "fired.json").write_text(json.dumps(self.fired))


ORIG_CHECKPOINT = protocol._Driver.checkpoint


def trunk(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t = Trunk(out, args.max_servo, args.fixed)
    protocol.SETTLE_TRANSITS_DEFAULT = protocol.SETTLE_TRANSITS
    protocol.SETTLE_TRANSITS = max(WINDOWS)
    protocol.SERVO_QUIET_UPDATES = 10**9  # the trunk never takes the energy exit (it records it)
    protocol.settled = t.settled
    protocol._jammed_energies = t.energies
    orig_servo = protocol._Driver.servo

    def servo(self):
        t.driver, t.in_servo = self, True
        orig_servo(self)

    protocol._Driver.servo = servo
    protocol._Driver.checkpoint = lambda self, phase, force=False: t.checkpoint(self, phase, force)
    inp = inputs(args.seed, args.gamma_m, args.n)
    result = protocol.run_shear(inp, out / "run", progress=False, log=print)
    (out / "fired.json").write_text(json.dumps(t.fired))
    print(json.dumps(summary(result.run, "trunk")))


def branches(args):
    """Shear every branch: its servo stops at once ('settled'), then the usual relaxation and shear."""
    orig = protocol.settled
    protocol.settled = lambda window, tol, target, records: True if target is not None else orig(window, tol, target, records)
    for folder in sorted(Path(args.out).glob("branch_*")):
        if args.only and folder.name not in args.only:
            continue
        try:
            result = protocol.resume_shear(folder, progress=False)
        except ValueError as error:  # e.g. a branch taken before the packing jammed
            print(json.dumps({"name": folder.name, "error": str(error)}), flush=True)
            continue
        print(json.dumps(summary(result.run, folder.name)), flush=True)


def default(args):
    """One preparation with the protocol's default exit rules, then the same one-cycle measurement;
    or, with --packing, only that measurement from another run's prepared.npz."""
    inp = inputs(args.seed, args.gamma_m, args.n)
    if args.packing:
        inp = dataclasses.replace(inp, packing=args.packing)
    result = protocol.run_shear(inp, Path(args.out), progress=False, log=print)
    print(json.dumps(summary(result.run, Path(args.out).name)), flush=True)


def summary(run, name):
    d, m = run["derived"], run.get("metrics") or {}
    return {"name": name, "servo_steps": d.get("servo_steps"), "relaxation_steps": d.get("relaxation_steps"),
            "relaxation_exit": d.get("relaxation_exit"), "P_prepared": d.get("P_prepared"),
            "phi": d.get("phi_achieved"), "Z_nr": d.get("Z_no_rattlers_relaxed"),
            "G_secant": m["tau_m"] / run["inputs"]["gamma_m"] if m.get("tau_m") else None,
            "P_mean": m.get("P_mean"), "eta": m.get("eta")}


def table(args):
    for root in args.roots:
        root = Path(root)
        rows = []
        for folder in sorted(root.glob("branch_*")) + [root / "run"]:
            rj = folder / "run.json"
            if rj.exists():
                run = json.loads(rj.read_text())
                if run.get("status") == "done":
                    rows.append(summary(run, folder.name))
        for r in sorted(rows, key=lambda r: r["servo_steps"] or 0):
            print(root.name, r["name"], r["servo_steps"], f"{r['P_prepared']:.0f}", f"{r['phi']:.4f}", f"{r['Z_nr']:.3f}",
                  r["relaxation_exit"], r["relaxation_steps"], f"{r['G_secant'] / 1e6:.2f}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("trunk")
    a.add_argument("--seed", type=int, default=0)
    a.add_argument("-o", "--out", required=True)
    a.add_argument("--max-servo", type=int, default=500_000)
    a.add_argument("--gamma-m", type=float, default=1e-5)
    a.add_argument("--n", type=int, default=None)
    a.add_argument("--fixed", type=int, nargs="*", default=list(FIXED), help="servo steps to branch at")
    a.set_defaults(func=trunk)
    b = sub.add_parser("branches")
    b.add_argument("-o", "--out", required=True)
    b.add_argument("--only", nargs="*")
    b.set_defaults(func=branches)
    r = sub.add_parser("run")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("-o", "--out", required=True)
    r.add_argument("--gamma-m", type=float, default=1e-5)
    r.add_argument("--n", type=int, default=None)
    r.add_argument("--packing", default=None, help="shear this prepared.npz instead of preparing")
    r.set_defaults(func=default)
    c = sub.add_parser("table")
    c.add_argument("roots", nargs="+")
    c.set_defaults(func=table)
    args = p.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
