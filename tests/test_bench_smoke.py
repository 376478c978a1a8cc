"""The conjugate benchmark runs and its two solvers agree (no timing is asserted here)."""

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_conjugate.py"


def test_bench_conjugate_runs(capsys):
    spec = importlib.util.spec_from_file_location("bench_conjugate", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(["--samples", "41", "--repeats", "1", "--baseline-repeats", "1"])
    out = capsys.readouterr().out
    assert "speed-up" in out
    agree = float(out.split("roots agree to")[1].split()[0])
    assert agree < 1e-9
