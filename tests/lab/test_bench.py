"""djsm bench runs and reports every figure; how fast is the benchmark's business, not a test's."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from host import cli
from host.commands.common import spec_from
from host.lab.bench import TARGETS, format_bench, readme_speed, run_command, run_ticks
from host.lab.experiment import RunSpec, run_experiment
from host.runtime.firmware_process import native_unavailable
from paths import REPO, RING

FIGURES = (
    "ticks_per_s_pty", "ticks_per_s_inprocess", "firmware_tick_p50_us", "firmware_tick_p99_us",
    "sim_step_us", "run_wall_s", "sweep_runs_per_min", "bytes_per_tick", "link_utilisation_115200",
    "pty_ceiling_ticks_per_s", "pty_share_of_ceiling", "compute_ticks_per_s", "inprocess_share_of_compute",
    "run_command_wall_s", "sweep_ticks_per_run", "sweep_ceiling_runs_per_min", "sweep_share_of_ceiling",
)


@pytest.mark.slow  # a whole `djsm bench --quick`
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
    # Nor can the sweep: its ceiling is the bare compute of the same ticks on its cores.
    assert data["sweep_share_of_ceiling"] < 1 and data["sweep_runs_per_min"] < data["sweep_ceiling_runs_per_min"]
    assert "the sweep as a share of it" in p.stdout
    sizes = [row["examples"] for row in data["closure_cost"]]
    assert sizes == sorted(sizes) and len(sizes) >= 3
    assert "lockstep ticks/s over a pty" in p.stdout
    # Printed under the run it stands beside, a process of its own.
    assert re.search(rf"^one default djsm run, wall s .*\n  as `djsm run --no-log --quiet`, a process of its own"
                     rf" +{data['run_command_wall_s']}$", p.stdout, re.M)
    # The sweep runs as `djsm sweep` does by default: on the C firmware compiled here
    # where it builds, with the same runs on the model beside it (the bench checks they agree).
    if native_unavailable() is None:
        assert data["sweep_firmware"] == "native"
        for key in ("ticks_per_s_native", "native_tick_p50_us", "native_tick_p99_us", "sweep_runs_per_min_model"):
            assert isinstance(data[key], (int, float)) and data[key] > 0, key
        assert "runs, native C firmware)" in p.stdout and "the same runs on the model" in p.stdout
    else:
        assert data["sweep_firmware"] == "model" and "sweep_runs_per_min_model" not in data
    # The machine's speed at the start and at the end, so a slow stretch shows.
    start_ms, end_ms = data["reference_loop_ms"]
    assert start_ms > 0 and end_ms > 0 and "Python additions, ms (at start / at end)" in p.stdout


def test_the_timed_command_is_the_benchs_run_under_this_interpreter() -> None:
    for spec in (RunSpec(), RunSpec(max_train_s=30.0, track=RING), RunSpec(max_train_laps=None)):
        argv = run_command(spec)
        assert argv[:6] == [sys.executable, "-m", "host.cli", "run", "--no-log", "--quiet"]
        args = cli.build_parser().parse_args(argv[3:])
        assert spec_from(args, args.seed) == spec


def test_the_command_figure_is_printed_under_the_run_and_has_no_goal() -> None:
    figures = json.loads((REPO / "docs" / "bench.json").read_text())
    figures.pop("run_command_wall_s", None)
    before = format_bench(figures).splitlines()
    lines = format_bench({**figures, "run_command_wall_s": 3.14}).splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("one default djsm run, wall s"))
    row = lines[at + 1]
    assert row.startswith("  as `djsm run --no-log --quiet`, a process of its own") and row.endswith("  3.14")
    assert len(lines) == len(before) + 1  # one row more, nothing else
    block = readme_speed({**figures, "run_command_wall_s": 3.14})
    assert row in block
    assert "run_command_wall_s" not in {t.key for t in TARGETS}  # the goal stays on run_wall_s
    assert block.count("| one default djsm run over the pty |") == 1
    # A bench JSON made before the figure still renders, without the row.
    assert not any("djsm run --no-log --quiet" in line for line in before)


def test_a_runs_ticks_are_its_training_and_its_starts_at_the_control_rate() -> None:
    result = run_experiment(RunSpec(track=RING, max_train_s=2.0), where="inprocess")
    ticks = run_ticks(result)
    starts = result["evaluation"]["starts"]
    assert len(starts) == 4
    assert ticks == round((result["training"]["sim_seconds"] + sum(s["sim_seconds"] for s in starts)) * 100)
    # One SENSORS frame a tick, and a few frames more (config, mode, kb) around them.
    assert ticks <= result["link"]["frames_tx"] <= ticks + 40
