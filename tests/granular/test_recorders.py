"""simulate is a stepping loop with observers: each row reaches every recorder exactly once, in
order, the loop ends its compiled chunks at every recorder's stops, and a recorder's view of the
histories equals what simulate returns (the CSV recorder's file holds the returned histories)."""

import numpy as np
import pytest

from beamdamp.nonlinear.core import CoreBeam
from beamdamp.nonlinear.recorders import Checkpoint, Recorder, TransientCsv
from beamdamp.nonlinear.transient import linear_shape, simulate


class Log(Recorder):
    def __init__(self, stops=()):
        self.wanted, self.events, self.rows = set(stops), [], {}

    def stops(self, n_steps):
        return self.wanted

    def start(self, run):
        self.events.append(("start", run.step))
        for j in range(run.step + 1):
            self.rows[j] = run.history.w[j].copy()

    def record(self, run, first, last):
        self.events.append(("record", first, last))
        for j in range(first, last + 1):
            assert j not in self.rows or j <= run.start_step, j
            self.rows[j] = run.history.w[j].copy()

    def mark(self, run):
        self.events.append(("mark", run.step))

    def close(self, run, completed):
        self.events.append(("close", completed))


@pytest.mark.parametrize("theta", [None, 0.005], ids=["hht", "energy-consistent"])
def test_every_row_reaches_the_recorders_once_and_chunks_end_at_their_stops(beam20, glass_law, tmp_path, theta):
    core = CoreBeam(beam20, glass_law)
    shape, f = linear_shape(beam20, glass_law, 1)
    probes = beam20.deflection_operator([beam20.reference_point])
    n = 1234
    log = Log(stops={7, 600, 601})
    res = simulate(core, shape * 1e-4, 0 * shape, None, 1.0 / (100 * f), n, theta=theta, probes=probes, point=2,
                   recorders=[TransientCsv(tmp_path / "t.csv"), log])
    assert log.events[0] == ("start", 0) and log.events[-1] == ("close", True)
    spans = [e[1:] for e in log.events if e[0] == "record"]
    assert spans[0][0] == 1 and spans[-1][1] == n
    assert all(b[0] == a[1] + 1 and b[0] <= b[1] for a, b in zip(spans, spans[1:]))     # contiguous, no gaps
    ends = {s[1] for s in spans}
    assert {7, 600, 601, n} <= ends                                                    # chunks end at the stops
    assert [e[1] for e in log.events if e[0] == "mark"] == [7, 600, 601, n]
    assert np.array_equal(np.array([log.rows[j] for j in range(n + 1)]), res["w"])
    table = np.genfromtxt(tmp_path / "t.csv", delimiter=",", names=True)
    assert table.size == n + 1
    assert np.allclose(table["t_s"], res["t"], rtol=1e-8) and np.allclose(table["w_0_m"], res["w"][:, 0], rtol=1e-8)
    assert np.allclose(table["dissipated_J"], res["dissipated"], rtol=1e-8, atol=0)
    assert np.allclose(table["tau_point_Pa"], res["tau_point"], rtol=1e-8)


def test_a_resumed_run_starts_the_recorders_at_the_checkpoint(beam20, glass_law, tmp_path):
    core = CoreBeam(beam20, glass_law)
    shape, f = linear_shape(beam20, glass_law, 1)
    args = (core, shape * 1e-4, 0 * shape, None, 1.0 / (100 * f), 500)
    ck = tmp_path / "ck.npz"
    first = simulate(*args, theta=0.005, recorders=[Checkpoint(ck, every=200)])
    log = Log()
    again = simulate(*args, theta=0.005, resume=ck, recorders=[log])       # the final checkpoint: step 500
    assert again["resumed_from_step"] == 500 and log.events == [("start", 500), ("mark", 500), ("close", True)]
    assert np.array_equal(again["t"], first["t"])
