"""Variants as data: the registry of presets and the one parser of ``--variant``.

A variant is a set of the firmware's feature switches (:mod:`protocol.features`).  A
preset is a published name for one such set, registered once in the style of
Gymnasium's ``register`` and never redefined: a better set gets a new name and
``default`` moves to it.  A composition is a preset followed by ``+feature`` and
``-feature`` terms (DESIGN section 6)::

    paper                  the paper's method, no feature
    default                the recommended preset (today: DEFAULT_PRESET)
    paper+ban+closed       the paper with two ideas switched on
    default-untried        the recommended set without one idea

The old long names of the variants (``forward_closed_ban_goal`` ...) keep working:
each of their ``_``-separated tokens is a feature (``retreat`` brings ``forward``,
which it needs).  Whatever the spelling, a run reports the :attr:`Variant.canonical`
one and its sorted ``features``, and runs are stored by their feature set, so no
rename ever invalidates a stored run.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable

from protocol import FEATURES, ConfigImageError, check_features, feature_bits, feature_names
from protocol.features import BY_NAME, memory_pairs

from host.errors import UsageError

#: Where ``default`` points.  Moving it is a decision of the results (docs/results.md).
DEFAULT_PRESET = "memory_v17"
#: The name that follows the recommendation.
DEFAULT = "default"
#: A preset's name is short enough to read in a table, a title and a usage line.
MAX_NAME = 24

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_COMPOSITION = re.compile(r"^([A-Za-z0-9_]+)((?:[+-][A-Za-z0-9_]+)*)$")
_TERM = re.compile(r"([+-])([A-Za-z0-9_]+)")
#: Tokens of the old long names that stand for more than their own feature.
_TOKEN_BRINGS = {"retreat": ("forward", "retreat")}


@dataclasses.dataclass(frozen=True)
class Preset:
    """A published name for a set of features, with one line of what it is."""

    name: str
    features: frozenset[str]
    summary: str


_PRESETS: dict[str, Preset] = {}


def register(name: str, features: Iterable[str], summary: str) -> Preset:
    """Publish a preset.  A name once published keeps its features for ever."""
    feats = frozenset(features)
    if not _NAME.match(name) or len(name) > MAX_NAME or name == DEFAULT:
        raise ValueError(f"preset name {name!r}: lower case, digits and _, at most {MAX_NAME} characters")
    known = _PRESETS.get(name)
    if known is not None and known.features != feats:
        raise ValueError(f"preset {name!r} is published with {sorted(known.features)}; give the new set a new name")
    check_features(feature_bits(feats))
    preset = Preset(name, feats, summary)
    _PRESETS[name] = preset
    return preset


def presets() -> list[Preset]:
    """Every published preset, in the order they were published."""
    return list(_PRESETS.values())


@dataclasses.dataclass(frozen=True)
class Variant:
    """A set of feature switches, however it was spelled."""

    features: frozenset[str]

    @property
    def bits(self) -> int:
        """The config image's feature field."""
        return feature_bits(self.features)

    @property
    def names(self) -> list[str]:
        """The features, sorted: what a run's JSON reports as ``features``."""
        return sorted(self.features)

    @property
    def memory(self) -> tuple[str, ...]:
        """The memory pairs its state carries, pair 1 first."""
        return memory_pairs(self.bits)

    @property
    def canonical(self) -> str:
        """The shortest spelling from a published preset: the preset itself when the set
        is one, else the nearest preset (fewest terms; ties to the earliest published)
        with ``+`` terms then ``-`` terms, each sorted."""
        best: tuple[int, int, str] | None = None
        for order, p in enumerate(_PRESETS.values()):
            add, drop = sorted(self.features - p.features), sorted(p.features - self.features)
            text = p.name + "".join(f"+{f}" for f in add) + "".join(f"-{f}" for f in drop)
            key = (len(add) + len(drop), order, text)
            if best is None or key < best:
                best = key
        assert best is not None  # paper is always published
        return best[2]


def variant_of_bits(bits: int) -> Variant:
    """The variant of a config image's feature field."""
    return Variant(frozenset(feature_names(bits)))


def _allowed() -> str:
    return (f"presets: {DEFAULT}, {', '.join(_PRESETS)}; features: {', '.join(f.name for f in FEATURES)} "
            "(see djsm variants)")


def _head(name: str) -> frozenset[str]:
    name = name.lower()
    if name == DEFAULT:
        name = DEFAULT_PRESET
    if name in _PRESETS:
        return _PRESETS[name].features
    # An old long name: every token a feature.
    feats: set[str] = set()
    for token in name.split("_"):
        if token not in BY_NAME:
            raise UsageError(f"variant {name!r}: {token!r} is neither a preset nor a feature; allowed {_allowed()}")
        feats.update(_TOKEN_BRINGS.get(token, (token,)))
    return frozenset(feats)


def parse_variant(text: str) -> Variant:
    """``PRESET[+feature|-feature ...]`` as a :class:`Variant` (UsageError naming what is
    wrong and what is allowed)."""
    match = _COMPOSITION.match(text.strip())
    if not match:
        raise UsageError(f"variant {text!r} is not PRESET[+feature|-feature ...]; allowed {_allowed()}")
    feats = set(_head(match.group(1)))
    had = set(feats)  # everything the composition has had: a removed feature may be named again
    for sign, raw in _TERM.findall(match.group(2)):
        name = raw.lower()
        if name not in BY_NAME:
            raise UsageError(f"variant {text!r}: {name!r} is not a feature; allowed features: "
                             f"{', '.join(f.name for f in FEATURES)}")
        if sign == "+" and name in feats:
            raise UsageError(f"variant {text!r}: {name!r} is already in {match.group(1)!r}")
        if sign == "-" and name not in had:
            raise UsageError(f"variant {text!r}: {name!r} is not in {match.group(1)!r}, nothing to remove")
        if sign == "+":
            feats.add(name)
            had.add(name)
        else:
            # An idea goes with what is built on it: default-untried leaves out what needs untried.
            feats -= needing(name, feats)
    try:
        check_features(feature_bits(feats))
    except ConfigImageError as exc:
        raise UsageError(f"variant {text!r}: {exc}") from exc
    return Variant(frozenset(feats))


def needing(feature: str, features: Iterable[str]) -> set[str]:
    """``feature`` and every one of ``features`` that cannot stay without it."""
    present = set(features)
    gone = {feature}
    changed = True
    while changed:
        changed = False
        for f in present - gone:
            if any(not any(n in present - gone for n in need.split("|")) for need in BY_NAME[f].needs):
                gone.add(f)
                changed = True
    return gone


def canonical(text: str) -> str:
    """The canonical spelling of a variant given in any spelling."""
    return parse_variant(text).canonical


# --- the published presets: never redefined -----------------------------------------

register("paper", (), "the paper's method exactly: no feature")
register("jsm_v1", ("forward", "closed", "ban", "goal"),
         "forward draws, every action judged, the JSM ban, the goal kept is good")
register("analogy_v1", ("forward", "closed", "strict", "ban", "goal", "approach", "analogy"),
         "jsm_v1 with losing the target bad, a scripted approach and the nearest rule in work mode")
register("reflex_v1", ("forward", "closed", "strict", "ban", "goal", "approach", "analogy", "recover"),
         "analogy_v1 with the lost state as a hand-written reflex")
register("reflex_v2", ("forward", "closed", "strict", "ban", "goal", "approach", "analogy", "recover", "cases",
                       "untried", "wide", "crossing", "hold"),
         "reflex_v1 with the nearest case, untried moves first and the reflex's crossing logic")
register("memory_v1", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient"),
         "no reflex, no script: the lost state learned with the memory pair HH (B allowed there), "
         "the exact example first, patient draws")
register("memory_v2", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief"),
         "memory_v1 with a rule's move judged as patiently as a draw, and a way back to the line "
         "that takes over half the timeout judged no way")
register("memory_v3", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief", "ahead"),
         "memory_v2 with F tried first on the target: of the moves that keep it, the one that makes way")
register("memory_v4", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief", "ahead", "revise", "astern"),
         "memory_v3 with the latest verdict of a move standing, and B tried first when lost after the "
         "line was seen")
register("memory_v5", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle"),
         "memory_v4 with a one-tick state a passage: the move before it is judged by the state "
         "after it")
register("memory_v6", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle", "spent",
                       "toward"),
         "memory_v5 with all moves drawn where each was judged bad, and the turn toward a lone "
         "outer sensor tried first on the target")
register("memory_v7", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle", "spent",
                       "toward", "fleeting"),
         "memory_v6 with a rule's move that ends within a few ticks, where two or more sensors see "
         "the line, not judged: the state was a passage")
register("memory_v8", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle", "spent",
                       "toward", "away"),
         "memory_v6 with a pivot away from a line seen on one half of the row judged when it loses "
         "the line: what it finds after is the line met again turned round")
register("memory_v9", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact", "retreat",
                       "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle", "spent",
                       "toward", "away", "inward"),
         "memory_v8 with a pivot that leaves the target with the line on the half it turns to "
         "judged good: at a corner's vertex the line turned that way")
register("memory_v10", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase"),
         "memory_v9 with a pivot that loses the line from the target, where only the half it turns "
         "to saw it, judged good: the line ran out that way at a corner")
register("memory_v11", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase", "vertex"),
         "memory_v10 with a pivot that loses the line from a corner's vertex (three sensors seeing, "
         "two on the half it turns to) judged good: the segment that goes on lies that way")
register("memory_v12", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase", "vertex", "seek"),
         "memory_v11 with the turn toward the line tried first off the target where the line is on "
         "one half of the row: F there drives off the line, and its hold runs out at home")
register("memory_v13", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase", "vertex", "seek", "blind"),
         "memory_v12 with only the lost state's own rules deciding there: a rule learned with the line "
         "in sight drives F off the line from a corner, and its hold runs out at home")
register("memory_v14", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase", "vertex", "seek", "blind", "passed"),
         "memory_v13 with a pivot that reaches the target good in the states it passed on its way: "
         "one passed under a hold is otherwise met a lap later, unknown")
register("memory_v15", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase", "vertex", "seek", "blind", "passed",
                        "grounded"),
         "memory_v14 with the states passed sharing a verdict only once the lost state has a way back: "
         "a first lap that never loses the line otherwise learns none")
register("memory_v16", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase", "vertex", "seek", "blind", "passed",
                        "grounded", "carry"),
         "memory_v15 with the pivot under way tried first where three or more sensors see the line: "
         "F, tried first there, drives across a corner's segment and is judged bad a lap later")
register("memory_v17", ("forward", "closed", "strict", "ban", "goal", "analogy", "cases", "untried", "exact",
                        "retreat", "sighted", "patient", "steady", "brief", "ahead", "revise", "astern", "settle",
                        "spent", "toward", "away", "inward", "chase", "vertex", "seek", "blind", "passed",
                        "grounded", "carry", "onward"),
         "memory_v16 with a rule's pivot going on, as the rule's move, into a state no rule answers "
         "where three or more sensors see the line: drawn there, it is unknown a lap before training "
         "could be complete")
