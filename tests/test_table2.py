"""Table 2 for each preset: six rows in the paper's order, with the paper's values beside them."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from quadsim.params import PAPER_TABLE2
from quadsim.presets import PRESETS


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_table2_json_rows(preset: str) -> None:
    r = subprocess.run([sys.executable, "-m", "quadsim.cli", "table2", "--json", "--preset", preset],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["preset"] == preset
    rows = out["rows"]
    assert [(row["law"], row["speed_kmh"]) for row in rows] == [
        ("BPG", 10), ("LHG", 10), ("BPG", 20), ("LHG", 20), ("BPG", 30), ("LHG", 30)]
    for row in rows:
        assert (row["paper_t_final_s"], row["paper_max_speed_mps"]) == PAPER_TABLE2[(row["speed_kmh"], row["law"])]
        assert row["status"] in ("captured", "timeout", "diverged")
        if row["status"] == "captured":
            assert row["min_miss_m"] < 0.1


def test_coherent_captures_every_configuration() -> None:
    from quadsim.table2 import run_table2

    rows, _ = run_table2("coherent")
    assert all(r["status"] == "captured" for r in rows)
