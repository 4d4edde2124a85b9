"""What ``djsm results`` sweeps: the studies of docs/results.md and how many seeds each gets.

A :class:`Study` is one table of the page (variants over targets, tracks and seeds);
:class:`Plan` is the whole page, built from the command's options, every good rate's
study paired with its untrained control.  :func:`run_studies` makes what the
:class:`~host.lab.store.RunStore` does not hold yet.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Sequence
from typing import Any

from protocol.features import BY_NAME
from sim import BUILTIN_TRACKS
from sim.track_shapes import UNTUNED

from host.lab.experiment import DEFAULT_MAX_TRAIN_S, DEFAULT_VARIANT, RunSpec
from host.lab.pool import Jobs
from host.lab.presets import canonical, needing, parse_variant
from host.lab.store import RunStore
from host.lab.sweep import map_runs

PAPER_TARGETS = ("P2", "P1 OR P2 OR P3 OR P4")
#: Targets the project was never tuned on (the generalisation check).
NEW_TARGETS = ("P3", "P2 OR P3", "P1 OR P2")
#: Track files the project was never tuned on, shipped with the results.
NEW_TRACKS = ("docs/results/tracks/hairpin.json", "docs/results/tracks/kidney.json",
              *(f"docs/results/tracks/{name}.json" for name in UNTUNED))

#: Training cut to this (simulated seconds) is the untrained control of a variant:
#: every good rate is shown beside it, and it must be 0 (DESIGN section 5).
CONTROL_TRAIN_S = 0.01
#: The presets that drive by a reflex, kept for comparison with the learned lost state.
REFLEX_PRESETS = ("reflex_v1", "reflex_v2")
#: The default before the present one (docs/djsm.md says why it moved).
EARLIER_DEFAULTS = ("memory_v16",)


def ablation_variants(preset: str = DEFAULT_VARIANT) -> tuple[str, ...]:
    """What each idea adds, one at a time: ``paper+f`` for each feature f of ``preset``
    (with what f needs), and ``preset-f`` (with what needs f), canonical spellings."""
    features = parse_variant(preset).features
    out = ["paper", canonical(preset)]
    for f in sorted(features):
        out.append(canonical("paper+" + "+".join(_with_needs(f))))
        out.append(canonical(preset + "".join(f"-{g}" for g in sorted(needing(f, features)))))
    return tuple(dict.fromkeys(out))


def _with_needs(feature: str) -> list[str]:
    """``feature`` and the first way to meet each of its needs, recursively."""
    names = [feature]
    for need in BY_NAME[feature].needs:
        names += [n for n in _with_needs(need.split("|")[0]) if n not in names]
    return names


Log = Callable[[str], None]


@dataclasses.dataclass(frozen=True)
class Study:
    """One table of the results: runs of some variants over targets, tracks and seeds."""

    name: str
    variants: tuple[str, ...]
    targets: tuple[str, ...]
    tracks: tuple[str, ...]
    seeds: int
    mode: str = "rl"
    #: The training budget, simulated s (the untrained control's is ``CONTROL_TRAIN_S``);
    #: None: the default budget.
    max_train_s: float | None = None

    def specs(self) -> list[RunSpec]:
        budget = {} if self.max_train_s is None else {"max_train_s": self.max_train_s}
        return [
            RunSpec(target=t, seed=s, track=tr, variant=v, mode=self.mode, **budget)  # type: ignore[arg-type]
            for v in self.variants for t in self.targets for tr in self.tracks
            for s in range(1, self.seeds + 1)
        ]

    def control(self) -> "Study":
        """The same runs with nothing learned."""
        return dataclasses.replace(self, name=f"{self.name} control", max_train_s=CONTROL_TRAIN_S)


def _identity(variant: str, target: str, seed: int, mode: str, track_name: str,
              max_train_s: float) -> tuple[str, str, int, str, str, float]:
    """What tells a run of the studies from another: a spec names its track by file or
    name, a result by the track's own name."""
    return (canonical(variant), target, seed, mode, track_name, float(max_train_s))


def run_study(study: Study, store: RunStore, jobs: Jobs, log: Log, run: bool = True) -> list[dict[str, Any]]:
    """The runs of ``study``, making those the store does not hold yet (unless ``run`` is off)."""
    return run_studies([study], store, jobs, log, run)[0]


def run_studies(studies: Sequence[Study], store: RunStore, jobs: Jobs, log: Log,
                run: bool = True) -> list[list[dict[str, Any]]]:
    """The runs of each study, making those the store does not hold yet (unless ``run`` is
    off) in one map over ``jobs``: a study of a few runs alone would leave cores idle."""
    wanted = [study.specs() for study in studies]
    todo: dict[RunSpec, None] = {}  # a spec two studies share is run once
    for study, specs in zip(studies, wanted):
        missing = store.missing(specs)
        if missing:
            said = "to do" if run else "missing; the page shows the others"
            log(f"{study.name}: {len(missing)} of {len(specs)} runs {said}")
        todo.update(dict.fromkeys(missing))
    if todo and run:
        names = {tr: RunSpec(track=tr).load_track().name for tr in {s.track for s in todo}}
        by_identity = {_identity(s.variant, s.target, s.seed, s.mode, names[s.track], s.max_train_s): s for s in todo}
        done = [0]

        def save(result: dict[str, Any]) -> None:
            key = _identity(result["variant"], result["target"], result["seed"], result["mode"], result["track"],
                            result["training"]["max_train_s"])
            store.add(by_identity[key], result)
            done[0] += 1
            if done[0] % 25 == 0 or done[0] == len(todo):
                log(f"  {done[0]}/{len(todo)} runs done")

        map_runs(list(todo), jobs, save)
    return [store.get(specs) for specs in wanted]


#: The seed options of ``djsm results``, in the order they print, and the Plan field of each.
_SEED_OPTIONS = {"seeds": "seeds", "ablation-seeds": "ablation_seeds", "generalisation-seeds": "generalisation_seeds",
                 "baseline-seeds": "baseline_seeds", "teacher-seeds": "teacher_seeds"}


@dataclasses.dataclass(frozen=True)
class Plan:
    """How many seeds each part of the page gets (the command's options)."""

    seeds: int = 100
    ablation_seeds: int = 30
    #: Seeds per target and track of the check on tracks and targets never tuned on
    #: (None: ``ablation_seeds``).
    generalisation_seeds: int | None = None
    baseline_seeds: int = 10
    teacher_seeds: int = 10
    recommended: str = DEFAULT_VARIANT
    ablation: tuple[str, ...] = ()
    reflexes: tuple[str, ...] = REFLEX_PRESETS
    #: The presets that were the default before, with the seeds of the default beside it.
    earlier: tuple[str, ...] = EARLIER_DEFAULTS
    tracks: tuple[str, ...] = tuple(BUILTIN_TRACKS)
    new_tracks: tuple[str, ...] = NEW_TRACKS
    new_targets: tuple[str, ...] = NEW_TARGETS
    budgets: tuple[float, ...] = (15.0, 30.0, 60.0, 120.0, 300.0)
    teacher_variants: tuple[str, ...] = ("paper", "paper+exact", DEFAULT_VARIANT)
    #: Every trained run's cap on simulated training time, s.  The page's is the
    #: default; a smaller one makes a quick page (the tests' own), and says so.
    max_train_s: float = DEFAULT_MAX_TRAIN_S

    def generalisation_seed_count(self) -> int:
        """The seeds of the generalisation check: ``generalisation_seeds``, else the ablation's."""
        return self.ablation_seeds if self.generalisation_seeds is None else self.generalisation_seeds

    def seed_counts(self) -> dict[str, int]:
        """Each seed option of ``djsm results`` (without its ``--``) and its count here."""
        counts = {name: getattr(self, field) for name, field in _SEED_OPTIONS.items()}
        counts["generalisation-seeds"] = self.generalisation_seed_count()
        return counts

    def options(self) -> str:
        """The options of ``djsm results`` that give this plan's seeds (and its training
        cap, when it is not the default)."""
        seeds = " ".join(f"--{name} {count}" for name, count in self.seed_counts().items())
        return seeds if self.max_train_s == DEFAULT_MAX_TRAIN_S else f"{seeds} --max-train-s {self.max_train_s:g}"

    @classmethod
    def from_options(cls, text: str) -> "Plan":
        """The plan whose options (:meth:`options`) appear in ``text``, a page's command line."""
        found = dict(re.findall(r"--(" + "|".join(_SEED_OPTIONS) + r") (\d+)\b", text))
        fields: dict[str, Any] = {field: int(found[name]) for name, field in _SEED_OPTIONS.items() if name in found}
        cap = re.search(r"--max-train-s (\S+)", text)
        if cap:
            fields["max_train_s"] = float(cap.group(1))
        return cls(**fields)

    def studies(self) -> dict[str, Study]:
        """Every study and, for those a good rate is read from, its untrained control."""
        first = self.tracks[:1]
        # The default budget stays unnamed in the specs: the store's keys are as before.
        cap = None if self.max_train_s == DEFAULT_MAX_TRAIN_S else self.max_train_s
        main = {
            "reproduction": Study("reproduction", ("paper",), PAPER_TARGETS, self.tracks, self.seeds, max_train_s=cap),
            "recommended": Study("recommended", (self.recommended,), PAPER_TARGETS, self.tracks, self.seeds,
                                 max_train_s=cap),
            "earlier": Study("earlier", self.earlier, PAPER_TARGETS, self.tracks, self.seeds, max_train_s=cap),
            "reflex": Study("reflex", self.reflexes, PAPER_TARGETS, self.tracks, self.ablation_seeds, max_train_s=cap),
            "ablation": Study("ablation", self.ablation or ablation_variants(self.recommended), PAPER_TARGETS,
                              first, self.ablation_seeds, max_train_s=cap),
            "generalisation": Study("generalisation", (self.recommended,), self.new_targets + PAPER_TARGETS[:1],
                                    self.new_tracks + first, self.generalisation_seed_count(), max_train_s=cap),
        }
        controls = {f"{name} control": study.control() for name, study in main.items()}
        teacher = Study("teacher", self.teacher_variants, PAPER_TARGETS[:1], self.tracks, self.teacher_seeds,
                        mode="teacher", max_train_s=cap)
        return {**main, **controls, "teacher": teacher, "teacher control": teacher.control()}
