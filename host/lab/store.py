"""The run store of ``djsm results``: runs.jsonl, one JSON line per run, keyed by its spec.

Each run is a pure function of its :class:`~host.lab.experiment.RunSpec`, so a stored
run is as good as a new one: an interrupted regeneration resumes where it stopped and
a reader can load every run.  The key names the variant by its feature set, so no
rename of a preset invalidates a stored run.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from host.lab.experiment import RunSpec
from host.lab.presets import parse_variant
from host.outputs import write_text_whole


def spec_key(spec: RunSpec) -> str:
    """A run's key in the store: its spec with the variant as its feature set, so that
    a preset renamed or a variant spelled another way finds the same stored run."""
    fields = dataclasses.asdict(spec)
    fields["variant"] = spec.variant_set().names
    return json.dumps(fields, sort_keys=True)


def stored_key(spec: dict[str, Any], result: dict[str, Any]) -> str:
    """A stored run's key: its spec with the variant as the features it ran with (the
    result's), not as its spelling means today (``default`` moves)."""
    fields = dataclasses.asdict(RunSpec(**spec))
    fields["variant"] = list(result["features"])
    return json.dumps(fields, sort_keys=True)


def _canonical_result(result: dict[str, Any]) -> dict[str, Any]:
    """A stored result as a run made today reports it: the variant in its canonical
    spelling and its ``features`` (runs stored before presets had neither)."""
    variant = parse_variant(result["variant"])
    result["variant"], result["features"] = variant.canonical, variant.names
    return result


def is_current(result: dict[str, Any]) -> bool:
    """Whether a stored run was judged as runs are judged now: under DESIGN section 5 as
    it stands (``result_v1`` beside it), each start on a robot of its own
    (``evaluation.start_seeds``), and in teacher mode probed as the teacher met the
    states (the lost state last; ``teacher_match.differing`` names the others)."""
    judged = "result_v1" in result and "start_seeds" in result.get("evaluation", {})
    return judged and (result.get("mode") != "teacher" or "differing" in result.get("teacher_match", {}))


class RunStore:
    """runs.jsonl: one line per run, ``{"spec": ..., "result": ...}``."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.runs: dict[str, dict[str, Any]] = {}
        self._lines: dict[str, str] = {}  # each current run's line, as stored
        self.stale = 0  # lines of runs judged otherwise than runs are now, or stored again
        if path.exists():
            for line in path.read_text().splitlines():
                if line.strip():
                    row = json.loads(line)
                    if not is_current(row["result"]):
                        self.stale += 1
                        continue  # to be made again
                    result = _canonical_result(row["result"])
                    key = stored_key(row["spec"], result)
                    self.stale += key in self._lines  # stored again later: the later line counts
                    self.runs[key] = result
                    self._lines[key] = line

    def missing(self, specs: Iterable[RunSpec]) -> list[RunSpec]:
        return [s for s in specs if spec_key(s) not in self.runs]

    def add(self, spec: RunSpec, result: dict[str, Any]) -> None:
        line = json.dumps({"spec": dataclasses.asdict(spec), "result": result})
        self.runs[spec_key(spec)] = result
        self._lines[spec_key(spec)] = line
        with self.path.open("a") as f:
            f.write(line + "\n")

    def compact(self) -> None:
        """Drop the stale lines (and a run stored twice, but its last line): the file
        then holds each current run once, as it was stored."""
        if self.stale:
            write_text_whole(self.path, "".join(line + "\n" for line in self._lines.values()))
            self.stale = 0

    def get(self, specs: Iterable[RunSpec]) -> list[dict[str, Any]]:
        return [self.runs[spec_key(s)] for s in specs if spec_key(s) in self.runs]
