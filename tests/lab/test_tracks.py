"""A run's track by name: built-in, a file from the current directory, else from the project."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from host.errors import UsageError
from host.lab.studies import NEW_TRACKS
from host.lab.tracks import PROJECT_DIR, find_track
from paths import REPO

HAIRPIN = "docs/results/tracks/hairpin.json"


def test_the_project_is_this_checkout() -> None:
    assert PROJECT_DIR == REPO


def test_the_results_tracks_load_from_any_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert not Path(HAIRPIN).exists()
    names = {find_track(name).name for name in NEW_TRACKS}
    assert names == {Path(name).stem for name in NEW_TRACKS}


def test_a_file_in_the_current_directory_comes_first(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    mine = tmp_path / HAIRPIN
    mine.parent.mkdir(parents=True)
    track = json.loads((REPO / HAIRPIN).read_text(encoding="utf-8"))
    track["name"] = "my_hairpin"
    mine.write_text(json.dumps(track), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert find_track(HAIRPIN).name == "my_hairpin"


def test_a_track_found_nowhere_says_where_it_was_looked_for(tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UsageError) as err:
        find_track("tracks/nowhere.json")
    text = str(err.value)
    assert "'tracks/nowhere.json'" in text and "current directory" in text and str(REPO) in text
    assert "oval, corners, sbend" in text


def test_a_bad_file_is_the_file_s_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    with pytest.raises(UsageError) as err:
        find_track(str(bad))
    assert "looked for" not in str(err.value) and str(bad) in str(err.value)


def test_djsm_sweep_on_a_results_track_from_another_directory(tmp_path: Path) -> None:
    # As a user would: the results' track by the path the page gives, run elsewhere.
    out = tmp_path / "sweep.json"
    proc = subprocess.run([sys.executable, "-m", "host.cli", "sweep", "--track", HAIRPIN, "--target", "P2",
                           "--seeds", "1", "--jobs", "1", "--max-train-s", "0.01", "--quiet", "--json", str(out)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    run = json.loads(out.read_text(encoding="utf-8"))["runs"][0]
    assert run["track"] == "hairpin" and run["result"] == "bad"
