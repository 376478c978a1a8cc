"""benchmarks/stability.py end to end on two designs: each in its own subprocess, tagged, the
table printed, nothing crashed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_stability_run_tags_every_design(tmp_path):
    out = tmp_path / "r.json"
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "stability.py"), "--designs",
                        "2", "--seed", "5", "--angles", "31", "--json", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = json.loads(out.read_text())
    assert len(rows) == 2
    assert all(r["tag"] in ("OK", "INTERFERENCE") for r in rows)
    assert all(r.get("confirmed", True) for r in rows)
    assert "| CRASH | 0 |" in p.stdout and "| TIMEOUT | 0 |" in p.stdout
