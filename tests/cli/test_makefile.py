"""``make run`` and ``make test`` say what they do before each slow step."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from paths import REPO


@pytest.mark.parametrize("target", ["run", "test"])
def test_each_step_of_a_fresh_make_is_announced(target: str, tmp_path: Path) -> None:
    if shutil.which("make") is None:
        pytest.skip("no make on this machine")
    # A dry run against a virtual environment that does not exist: every step is listed,
    # and none is run (a recipe line naming $(MAKE) would be, even under -n).
    log = REPO / "build" / "avr" / "build.log"
    before = log.stat().st_mtime_ns if log.exists() else None
    p = subprocess.run(["make", "-n", "-C", str(REPO), f"VENV={tmp_path / 'venv'}", target],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert (log.stat().st_mtime_ns if log.exists() else None) == before, "the dry run built the firmware"
    lines = p.stdout.splitlines()
    slow = [i for i, line in enumerate(lines) if " -m venv " in line or " -m pip install " in line
            or line.endswith("djsm run") or " -m pytest" in line]
    assert len(slow) == 4
    for i in slow:
        assert lines[i - 1].startswith('echo "make: '), (lines[i - 1], lines[i])  # said before it starts
