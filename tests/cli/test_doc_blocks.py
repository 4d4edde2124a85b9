"""Generated README blocks: replaced whole, refused without markers, and in step with the
stored output of the commands that write them (no figure in the README typed by hand)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from host.doc_blocks import read_block, replace_block, update_file
from host.errors import UsageError
from host.lab.bench import readme_speed
from host.lab.pages import readme_example, readme_learning
from host.lab.store import RunStore
from host.lab.studies import Plan, run_study
from paths import REPO

README = REPO / "README.md"

DOC = "# Title\n\nbefore\n<!-- djsm:speed -->\nold figures\n<!-- /djsm:speed -->\nafter\n"


def test_replace_block_changes_only_the_body() -> None:
    new = replace_block(DOC, "speed", "new figures\n")
    assert new == DOC.replace("old figures", "new figures")
    assert replace_block(new, "speed", "new figures") == new
    assert read_block(new, "speed") == "new figures"


@pytest.mark.parametrize("text", [
    "no markers at all\n",
    "<!-- djsm:speed -->\nopened, never closed\n",
    "<!-- /djsm:speed -->\nclosed first\n<!-- djsm:speed -->\n",
    DOC + DOC,
])
def test_a_file_without_exactly_one_block_is_refused_and_kept(tmp_path: Path, text: str) -> None:
    path = tmp_path / "doc.md"
    path.write_text(text)
    with pytest.raises(UsageError, match=r"<!-- djsm:speed -->"):
        update_file(path, "speed", "figures")
    assert path.read_text() == text


def test_readme_speed_block_is_the_output_of_djsm_bench() -> None:
    figures = json.loads((REPO / "docs" / "bench.json").read_text())
    assert read_block(README.read_text(), "speed") == readme_speed(figures), \
        "README is out of step with docs/bench.json: run make bench"


def test_readme_learning_block_is_the_output_of_djsm_results(page_store: RunStore) -> None:
    block = read_block(README.read_text(), "learning")
    plan = Plan.from_options(block)
    store = page_store
    studies = plan.studies()
    runs = {name: run_study(studies[name], store, 1, lambda _: None, run=False)
            for name in ("reproduction", "recommended", "earlier", "reflex", "generalisation",
                         "reproduction control", "recommended control", "earlier control", "reflex control",
                         "teacher")}
    assert block == readme_learning(plan, runs), "README is out of step with docs/results: run djsm results --readme"


def test_readme_example_block_is_a_stored_run_of_djsm_run(page_store: RunStore) -> None:
    study = Plan.from_options(read_block(README.read_text(), "learning")).studies()["recommended"]
    store = page_store
    runs = {"recommended": run_study(study, store, 1, lambda _: None, run=False)}
    example = readme_example(runs)
    assert example is not None and re.search(r"11223344 (\w\w )?FBLR", example)
    assert read_block(README.read_text(), "example") == example, \
        "README is out of step with docs/results: run djsm results --readme"


def _bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "host.cli", "bench", *args], capture_output=True, text=True,
                          timeout=120, stdin=subprocess.DEVNULL, cwd=REPO)


def test_bench_rewrites_the_block_from_stored_figures(tmp_path: Path) -> None:
    doc = tmp_path / "doc.md"
    doc.write_text(DOC)
    p = _bench("--from-json", str(REPO / "docs" / "bench.json"), "--readme", str(doc))
    assert p.returncode == 0, p.stderr
    text = doc.read_text()
    assert text.startswith("# Title\n\nbefore\n") and text.endswith("after\n")
    assert "lockstep ticks/s over a pty" in read_block(text, "speed") and "old figures" not in text


def test_bench_from_a_file_that_is_not_its_json_is_a_clear_error(tmp_path: Path) -> None:
    doc = tmp_path / "doc.md"
    doc.write_text(DOC)
    bad = tmp_path / "other.json"
    bad.write_text(json.dumps({"ticks_per_s_pty": 1}))
    p = _bench("--from-json", str(bad), "--readme", str(doc))
    assert p.returncode == 2 and "not the JSON of djsm bench" in p.stderr
    assert doc.read_text() == DOC
    p = _bench("--from-json", str(tmp_path / "missing.json"))
    assert p.returncode == 2 and "cannot read" in p.stderr
