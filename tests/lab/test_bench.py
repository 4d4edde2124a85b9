"""djsm bench runs and reports every figure; how fast is the benchmark's business, not a test's."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from paths import RING

FIGURES = (
    "ticks_per_s_pty", "ticks_per_s_inprocess", "firmware_tick_p50_us", "firmware_tick_p99_us",
    "sim_step_us", "run_wall_s", "sweep_runs_per_min", "bytes_per_tick", "link_utilisation_115200",
    "pty_ceiling_ticks_per_s", "pty_share_of_ceiling", "compute_ticks_per_s", "inprocess_share_of_compute",
)


def test_bench_json_has_every_figure(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    p = subprocess.run([sys.executable, "-m", "host.cli", "bench", "--quick", "--track", RING, "--json", str(out)],
                       capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr
    data = json.loads(out.read_text())
    for key in FIGURES:
        assert isinstance(data[key], (int, float)) and data[key] > 0, key
    assert data["firmware_tick_p50_us"] <= data["firmware_tick_p99_us"]
    assert 0 < data["link_utilisation_115200"] < 1
    # The loop does the round trip and more: it cannot beat the bare round trip or the bare compute.
    assert data["pty_share_of_ceiling"] < 1 and data["ticks_per_s_pty"] < data["pty_ceiling_ticks_per_s"]
    assert data["inprocess_share_of_compute"] < 1
    sizes = [row["examples"] for row in data["closure_cost"]]
    assert sizes == sorted(sizes) and len(sizes) >= 3
    assert "lockstep ticks/s over a pty" in p.stdout
    # The machine's speed at the start and at the end, so a slow stretch shows.
    start_ms, end_ms = data["reference_loop_ms"]
    assert start_ms > 0 and end_ms > 0 and "Python additions, ms (at start / at end)" in p.stdout
