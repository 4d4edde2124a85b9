"""The feature switches of the config image: which ideas the DJSM runtime switches on.

The image carries a 64-bit field, one bit a switch (DESIGN sections 4 and 6); the
firmware reads switches and knows no names of variants.  ``FEATURES`` below is the one
table of the bits (bit, name, the switches it needs, what it changes) and
``djsm variants`` prints it; presets, named sets of switches, live on the host.
``paper`` is the image with every bit clear.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping

from .enums import NackCode
from .errors import ConfigImageError


@dataclasses.dataclass(frozen=True)
class FeatureBit:
    """One switch: its bit in the image, its name, the switches it needs, what it does."""

    bit: int
    name: str
    summary: str
    needs: tuple[str, ...] = ()

    @property
    def mask(self) -> int:
        return 1 << self.bit


#: Every switch, in bit order.  A bit once published keeps its number and meaning.
FEATURES: tuple[FeatureBit, ...] = (
    FeatureBit(0, "forward", "an unknown state draws among F, L, R only (no B)"),
    FeatureBit(1, "retreat", "with no sensor on the line, B may be drawn too", ("forward",)),
    FeatureBit(2, "ban", "JSM ban on counterexamples: a hypothesis embedded in an example of the other "
                         "sign with its action is retracted"),
    FeatureBit(3, "closed", "the outcome of a rule's action is classified by rules 1-5 too, not only draws"),
    FeatureBit(4, "goal", "rule 5 only off the target: a state that keeps T for the timeout is a "
                          "(+)example"),
    FeatureBit(5, "strict", "rule 3 negative: an action that loses the target is a (-)example"),
    FeatureBit(6, "analogy", "work mode: an uncovered state takes the action of the nearest (+)hypothesis"),
    FeatureBit(7, "always", "the nearest (+)hypothesis acts while learning too", ("analogy",)),
    FeatureBit(8, "patient", "a draw off the target is held through off-target states until T or the "
                             "timeout"),
    FeatureBit(9, "approach", "after home, drive F until a sensor sees the line, learning nothing "
                              "(scripted: not knowledge)"),
    FeatureBit(10, "recover", "no sensor sees the line: a reflex turns to where it was last seen "
                              "(scripted: not knowledge)"),
    FeatureBit(11, "eager", "an unknown state on the target tries F first"),
    FeatureBit(12, "cases", "no (+)hypothesis answers: the nearest (+)example does", ("analogy",)),
    FeatureBit(13, "untried", "a draw first takes a move never tried in exactly this state"),
    FeatureBit(14, "negcases", "an exact (-)example makes its move invalid in its state"),
    FeatureBit(15, "wide", "the side of the line is read only while two or more sensors see it",
               ("recover|side",)),
    FeatureBit(16, "crossing", "all four sensors seeing after at most two: the line turns the other way",
               ("recover|side",)),
    FeatureBit(17, "hold", "the side a crossing gives is held while the row leaves the segment",
               ("crossing",)),
    FeatureBit(18, "side", "memory pair LL in the state: the line was last seen on the left (01) or "
                           "the right (10); what to do with it is learned"),
    FeatureBit(19, "sighted", "memory pair HH in the state: the line was seen since home or the start "
                              "(01) or not yet (10); what to do with it is learned"),
    FeatureBit(20, "exact", "a (+)example of exactly this state, not contradicted by a (-)example, acts "
                            "before any hypothesis"),
    FeatureBit(21, "steady", "a rule's move off the target is held and judged as patiently as a draw",
               ("patient",)),
    FeatureBit(22, "brief", "a patient hold that has not reached the target in half the timeout is rule 5",
               ("patient",)),
    FeatureBit(23, "ahead", "on the target, F is the first of the untried moves drawn", ("untried",)),
    FeatureBit(24, "revise", "an example removes the same state and move from the other sign's examples: "
                             "the latest verdict stands", ("ban",)),
    FeatureBit(25, "astern", "lost after the line was seen, B is the first of the untried moves drawn",
               ("untried", "retreat")),
    FeatureBit(26, "central", "with ahead, F comes first only while sensor 2 or 3 sees the line",
               ("ahead",)),
    FeatureBit(27, "settle", "a state seen for one tick only is a passage: the move held before it is "
                             "judged by the state after it, and its own move is not judged"),
    FeatureBit(28, "spent", "every move of a state judged bad there (a (-)example or hypothesis): all are "
                            "drawn, as when every move is invalid"),
    FeatureBit(29, "toward", "on the target, the turn toward an outer sensor seeing alone is the first of "
                             "the untried moves drawn", ("untried",)),
    FeatureBit(30, "fleeting", "a rule's move that ends within a few ticks where two or more sensors see "
                               "the line is not judged: it had no time to lose a line that wide"),
    FeatureBit(31, "away", "a pivot away from a line seen on one half of the row only is judged when it "
                           "loses the line, not held until it finds it again", ("patient",)),
    FeatureBit(32, "inward", "a pivot that leaves the target with the line on the half it turns to only is "
                             "a (+)example: the line turned that way and the pivot follows it", ("strict",)),
    FeatureBit(33, "chase", "a pivot that loses the line from the target, where only the half it turns to "
                            "saw it, is a (+)example: the line ran out that way at a corner", ("strict",)),
    FeatureBit(34, "vertex", "a pivot that loses the line from the target, where three sensors saw it, two of "
                             "them on the half it turns to, is a (+)example: the row was on a corner's vertex",
               ("strict",)),
    FeatureBit(35, "seek", "off the target, with the line on one half of the row only, the turn toward that "
                           "half is the first of the untried moves drawn: the line is that way", ("untried",)),
    FeatureBit(36, "blind", "no sensor sees the line: only a (+)hypothesis of that state decides, not a rule "
                            "learned where the line was in sight that is general enough to be embedded there"),
    FeatureBit(37, "passed", "a pivot held on its way to the target that gets there is good too in the states "
                             "it passed where the line was on the half it turns to only", ("patient",)),
    FeatureBit(38, "grounded", "passed shares a verdict only once the lost state after the line was seen has "
                               "a (+)example: a first lap that meets no loss learns no way back",
               ("passed", "sighted")),
    FeatureBit(39, "carry", "on the target, where three or more sensors see the line, the pivot driven at the "
                            "last tick is the first of the untried moves drawn: it is following a turn onto a "
                            "segment that lies across the row", ("untried",)),
    FeatureBit(40, "onward", "on the target, where three or more sensors see the line and no rule answers, a "
                             "rule's pivot under way goes on as the rule's move and is judged there: the turn "
                             "the knowledge base chose sweeps over a corner's segment", ("closed",)),
)

#: The memory pairs a variant's state carries, in word order (pair 1 first).
MEMORY_FEATURES = ("side", "sighted")

BY_NAME: Mapping[str, FeatureBit] = {f.name: f for f in FEATURES}
#: Every bit a switch uses: an image with any other bit set is refused.
KNOWN_MASK = sum(f.mask for f in FEATURES)


def feature_names(bits: int) -> tuple[str, ...]:
    """The names of the switches set in ``bits``, sorted."""
    return tuple(sorted(f.name for f in FEATURES if bits & f.mask))


def feature_bits(names: Iterable[str]) -> int:
    """The bit field of these switch names (ConfigImageError for an unknown one)."""
    bits = 0
    for name in names:
        try:
            bits |= BY_NAME[name].mask
        except KeyError:
            raise ConfigImageError(
                f"feature {name!r} is unknown; allowed: {', '.join(f.name for f in FEATURES)}", NackCode.BAD_IMAGE
            ) from None
    return bits


def check_features(bits: int) -> None:
    """ConfigImageError(BAD_IMAGE) for a bit no switch has, or a switch without one it needs."""
    if not isinstance(bits, int) or bits < 0 or bits & ~KNOWN_MASK:
        raise ConfigImageError(
            f"features=0x{bits:016X} sets a bit no switch has; known bits 0x{KNOWN_MASK:016X}"
            if isinstance(bits, int) and bits >= 0 else f"features={bits!r} is not a bit field",
            NackCode.BAD_IMAGE,
        )
    for f in FEATURES:
        if bits & f.mask:
            for need in f.needs:  # "a|b": either will do
                if not any(bits & BY_NAME[n].mask for n in need.split("|")):
                    raise ConfigImageError(
                        f"feature {f.name!r} needs {' or '.join(repr(n) for n in need.split('|'))}, which is not set",
                        NackCode.BAD_IMAGE)


def memory_pairs(bits: int) -> tuple[str, ...]:
    """The memory pairs of a variant's state, pair 1 first."""
    return tuple(name for name in MEMORY_FEATURES if bits & BY_NAME[name].mask)
