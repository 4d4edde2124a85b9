"""The djsm command as a user runs it: real processes, real files, exit codes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from host.presets import DEFAULT_PRESET, parse_variant

RING = str(Path(__file__).parent / "data" / "ring.json")
DJSM = [sys.executable, "-m", "host.cli"]


def djsm(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*DJSM, *args], capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def test_run_prints_the_paper_table_and_writes_json(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    p = djsm("run", "--seed", "5", "--track", RING, "--max-train-s", "40", "--json", str(out))
    assert p.returncode == 0, p.stderr
    assert re.search(r"^\s+11223344 FBLR$", p.stdout, re.M)
    assert re.search(r"^\(\+\)", p.stdout, re.M) and re.search(r"^\(-\)", p.stdout, re.M)
    data = json.loads(out.read_text())
    assert re.search(rf"^result\s+{data['result']}$", p.stdout, re.M)
    for w in data["positive"]:
        assert w in p.stdout
    assert data["seed"] == 5 and data["target"] == "P2" and data["variant"] == DEFAULT_PRESET
    assert data["features"] == sorted(parse_variant("default").features)
    # Not a terminal: plain progress lines instead of the live panel.
    assert "training" in p.stdout and "t=" in p.stdout


def test_run_bad_target_is_one_clear_error_and_starts_nothing(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    p = djsm("run", "--target", "P1 AND (P2", "--json", str(out), timeout=60)
    assert p.returncode == 2
    assert "expected ')'" in p.stderr and "P1 AND (P2" in p.stderr
    assert p.stderr.count("\n") == 1, p.stderr
    assert not out.exists()


def test_run_bad_track_file(tmp_path: Path) -> None:
    bad = tmp_path / "t.json"
    bad.write_text(json.dumps({"name": "x", "line_width_m": -1, "points": [[0, 0]], "field": [0, 0, 1, 1],
                               "home": [0.5, 0.5, 0]}))
    p = djsm("run", "--track", str(bad), timeout=60)
    assert p.returncode == 2
    assert "line_width_m" in p.stderr or "points" in p.stderr


def test_sweep_runs_seeds_1_to_n(tmp_path: Path) -> None:
    out = tmp_path / "sweep.json"
    p = djsm("sweep", "--target", "P2", "--seeds", "3", "--jobs", "2", "--track", RING, "--max-train-s", "30",
             "--json", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    data = json.loads(out.read_text())
    assert [r["seed"] for r in data["runs"]] == [1, 2, 3]
    good = sum(r["result"] == "good" for r in data["runs"])
    assert data["good_rate"] == good / 3
    assert f"{good}/3 good" in p.stdout


def test_firmware_memory_map_fits_the_part() -> None:
    p = djsm("firmware", "--memory-map", timeout=60)
    assert p.returncode == 0, p.stderr
    ram = int(re.search(r"ram_used\s+(\d+) / 2048", p.stdout).group(1))  # type: ignore[union-attr]
    eeprom = int(re.search(r"eeprom_used\s+(\d+) / 1024", p.stdout).group(1))  # type: ignore[union-attr]
    assert 0 < ram <= 2048 and 0 < eeprom <= 1024
    assert "table_hypotheses_pos" in p.stdout


def test_firmware_bad_port_is_a_clear_error(tmp_path: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "firmware_model", "--port", str(tmp_path / "nope"),
                        "--flash", str(tmp_path / "f.flash")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert "cannot open port" in p.stderr
