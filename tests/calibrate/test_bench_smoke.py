"""The calibration benchmark script runs (one repetition of a 10x shorter loop; its timings are not checked here)."""

import runpy
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_fit.py"


def test_bench_fit_runs(capsys):
    out = runpy.run_path(str(BENCH))["main"](["--repeat", "1", "--samples", "200"])
    assert set(out) >= {"t_fit", "t_nm", "t_eval"}
    assert "full fit" in capsys.readouterr().out
