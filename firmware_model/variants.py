"""The runtime's switches, read once from the config image's feature bits.

Bits 0 (``paper``) switch nothing: the method of the paper exactly.  Each bit of
:mod:`protocol.features` switches on one idea below, so each idea can be measured
alone and in combination (docs/djsm.md, docs/results.md).  The firmware knows
switches only; which sets of them have names is the host's business.
"""

from __future__ import annotations

import dataclasses

from protocol import Action
from protocol.features import BY_NAME, memory_pairs


@dataclasses.dataclass(frozen=True)
class Features:
    #: Moves an unknown state may draw from (the paper: all four).
    moves: tuple[int, ...] = (Action.F, Action.B, Action.L, Action.R)
    #: Moves an unknown state may draw from when no sensor sees the line (None: ``moves``).
    lost_moves: tuple[int, ...] | None = None
    #: JSM ban on counterexamples: no hypothesis of one sign may be embedded in an
    #: example of the other sign with the same action; a new example retracts those that are.
    ban: bool = False
    #: Classify the outcome of every action by rules 1-5, not only of random draws.
    closed: bool = False
    #: Rule 5 only off the target: a state that keeps T for the whole timeout is the
    #: goal kept (a (+)example under rule 4, S' = S), not a robot that is stuck.
    keep_goal: bool = False
    #: Rule 3 negative: an action that loses the target (T(S)=1, T(S')=0) is not good,
    #: so actions that keep T are learned where the paper keeps the first one tried.
    strict: bool = False
    #: An unknown state takes the action of the nearest (+)hypothesis (fewest sensor
    #: literals contradicted, ties to the oldest) instead of a draw: "work" in work mode
    #: only, "always" while learning too.  Draws remain where P(+) has no hypothesis.
    analogy: str = ""
    #: A draw in a state off the target is held until T holds (rule 2) or the timeout
    #: (rule 5), through states that are off the target too: rule 1 never fires, so a
    #: move that needs several sensor changes to reach the line is not judged bad halfway.
    patient: bool = False
    #: After HOMED and at the start of learning, drive F until a sensor sees the line
    #: (or the timeout), classifying nothing: the way from home to the line is not the
    #: task, and a lost state learned there is not the lost state on the track.
    approach: bool = False
    #: No sensor sees the line: not a state to learn but a reflex.  The robot turns to the
    #: side where the line was last seen (an outer sensor before an inner one) and
    #: classifies nothing; lost for the whole timeout while learning, it is sent home.
    #: The word has no room for that memory (DESIGN section 4), so the firmware keeps it.
    recover: bool = False
    #: An unknown state on the target tries F before a turn: of the moves that keep the
    #: target, the one that makes progress is learned first.
    eager: bool = False
    #: With ``analogy``: when no (+)hypothesis gives a valid action, the nearest
    #: (+)example does (the ban can retract every general rule while the cases remain).
    cases: bool = False
    #: A draw first takes a move never tried in exactly this state (no example of either
    #: sign), invalid or not: a (-)hypothesis too general for the state is put to the test
    #: and, under the ban, retracted, instead of keeping the move from ever being tried.
    untried: bool = False
    #: An exact (-)example makes its move invalid in its state, as a (-)hypothesis does.
    neg_cases: bool = False
    #: With ``recover``: the side is read only while two or more sensors see the line.
    #: A sensor at the edge of a crossing line stays on longest (hysteresis), so a lone
    #: sensor's "last seen" after a 90° corner points to the wrong side.
    wide_side: bool = False
    #: With ``recover``: all four sensors seeing, right after at most two did, is a line
    #: crossing the whole row from where it was: the line turns to the other side.
    crossing: bool = False
    #: With ``crossing``: the side a crossing gives is held while the row leaves the
    #: segment, a row that tilted onto it (three sensors first) turns to the side the
    #: line grew on, and a loss of sight shorter than CROSSING_GAP_MS forgets nothing.
    crossing_hold: bool = False
    #: Memory pairs in the state, pair 1 first: ``side`` (the line was last seen on the
    #: left) and ``sighted`` (the line was seen since home or the start of the mode).
    #: Each is a fact the firmware keeps; what to do with it is learned.
    memory: tuple[str, ...] = ()
    #: The (+)example of exactly S acts before the hypotheses: the most specific thing
    #: known of the state (a teacher's single example is no JSM hypothesis).
    exact: bool = False
    #: With ``patient``: a rule's move in a state off the target is held through
    #: off-target states and judged when T holds or at the timeout, as a draw is; without
    #: it the rule's move is judged at the first change, so the same move from the same
    #: state is a (+)example as a draw and a (-)example as a rule.
    steady: bool = False
    #: With ``patient``: the way through off-target states to the target lasts half the
    #: timeout at most; longer, it is rule 5.  A pivot the wrong way that circles round
    #: to the line (about 1.6 s) is then no way back to it.
    brief: bool = False
    #: With ``untried``: in a state on the target, F is the first untried move drawn, so
    #: of the moves that keep the target the one that makes way is the first one learned.
    ahead: bool = False
    #: With ``ban``: a new example removes the example of the same word (state and move)
    #: from the other sign's base, so each move of a state has one verdict, its latest.
    #: The ban has already retracted the hypotheses made from the removed example.
    revise: bool = False
    #: With ``untried`` and ``retreat``: lost after the line was seen (since home or the
    #: start of the mode), B is the first of the untried moves drawn.
    astern: bool = False
    #: With ``ahead``: F comes first only while an inner sensor (2 or 3) sees the line;
    #: at an outer sensor alone the line is at the row's edge, where F may leave it.
    central: bool = False
    #: A state seen for a single tick is a passage, not an outcome: the move held before
    #: it is judged by the state after it (rules 1-4), and the move chosen in it is not
    #: judged.  At a corner's far edge the row sees "sensor 2 alone" for one tick between
    #: "sensors 1 and 2" and nothing; the loss is then the verdict of the move that
    #: drove into the corner, not of the one that had one tick to act.
    settle: bool = False
    #: Every move of a state has a (-)example there or is ruled out by a (-)hypothesis:
    #: all are drawn, as when every move is invalid.  An exact (-)example alone does not
    #: make a move invalid, so at a corner where each move was judged bad the one not
    #: ruled out by a hypothesis was drawn every time, a loop training never left.
    spent: bool = False
    #: With ``untried``: in a state on the target where sensor 1 or 4 alone sees the
    #: line, the turn toward it (L, R) is the first untried move drawn, before ``ahead``'s
    #: F: the line is at the row's edge, where F drives off it.
    toward: bool = False
    #: A rule's move held less than ``FLEETING_MS`` in a state where two or more sensors
    #: see the line is not judged when S changes: the row moved well under the line's
    #: width, so the state was one the robot was passing through, and what changed it was
    #: the moves before.  Draws are judged as before.
    fleeting: bool = False
    #: With ``patient``: a pivot away from a line seen on one half of the row only (R with
    #: sensors 1 and 2 alone seeing, L with 3 and 4) is judged when it loses the line, not
    #: held through the lost state: the line went out past that edge, and the pivot can
    #: meet it again only from the other edge, turned round.
    away: bool = False
    #: With ``strict``: a pivot from the target to a state where the line is seen on the
    #: half it turns to only (L: sensors 1 and 2, R: 3 and 4) is rule 3's (+)example, not
    #: its (-): a pivot moves the line the other way across the row on a straight, so one
    #: that leaves it on its own side met a line turning that way, at a corner's vertex.
    inward: bool = False
    #: With ``strict``: a pivot from the target that loses the line, where the state it
    #: began in saw the line on the half it turns to only, is rule 3's (+)example: on a
    #: straight that pivot brings the line into sight, so losing it the line ran out past
    #: that edge, at a corner's vertex the row had passed; the teacher pivots there too.
    chase: bool = False
    #: With ``strict``: a pivot from the target that loses the line, where three sensors
    #: saw it, two of them on the half it turns to, is rule 3's (+)example: a 2 cm line
    #: covers three sensors only where a segment crosses the row, at a corner's vertex,
    #: and the segment that goes on lies on that half.
    vertex: bool = False
    #: With ``untried``: in a state off the target where only sensors of one half of the
    #: row see the line, the pivot toward that half is the first untried move drawn: F
    #: drawn there first drives off the line, and its hold runs out (rule 5, a home).
    seek: bool = False
    #: No sensor sees the line: only a (+)hypothesis of the lost state decides (its four
    #: sensors dark), not one general enough to be embedded there that was learned where
    #: the line was in sight ("sensors 2, 3 and 4 dark: F" from "sensor 1 sees: F").
    blind: bool = False
    #: With ``patient``: a pivot held on its way from one off-target state to another
    #: that reaches the target is rule 2's (+)example in the states it passed too, those
    #: where the line was on the half it turns to only ("sensor 4 alone" under R held
    #: from "sensors 3 and 4"): the same move from there got there.  Such a state passed
    #: under a hold is otherwise never answered, and is drawn when met a lap later.
    passed: bool = False
    #: With ``passed`` and ``sighted``: the states passed share the verdict only once
    #: P(+) holds an example of the lost state after the line was seen.  A pivot that
    #: gets through a corner answers its single-sensor states, and a first lap that then
    #: never loses the line never backs up to learn the way back; with the nearest rule
    #: standing in for it, the robot drives F off a narrow line where it loses it later.
    grounded: bool = False
    #: With ``untried``: in a state on the target where three or more sensors see the
    #: line, the pivot (L or R) driven at the last tick is the first untried move drawn.
    #: A narrow line covers three sensors only where a segment lies across the row, at a
    #: corner; a pivot that brought the row there is following the turn, and F, which
    #: ``ahead`` tries first, drives across the segment and off the line.
    carry: bool = False
    #: With ``closed``, while learning: in a state on the target where three or more
    #: sensors see the line and no rule answers, the pivot a rule drove at the last tick
    #: goes on as that rule's move, held and judged in the state, unless it has a
    #: (-)example there.  The turn the knowledge base chose sweeps the row over a corner's
    #: segment for a few ticks ("all four see" under R from "sensors 2, 3 and 4"), a
    #: state the first lap, driven by draws, may never have shown; drawn there, it is an
    #: unknown state a lap before the training could be complete.
    onward: bool = False


FORWARD_MOVES = (Action.F, Action.L, Action.R)
ALL_MOVES = (Action.F, Action.B, Action.L, Action.R)


def _on(bits: int, name: str) -> bool:
    return bool(bits & BY_NAME[name].mask)


def features_of(bits: int) -> Features:
    """The runtime's switches from the config image's feature bits (checked by the image)."""
    forward = _on(bits, "forward")
    analogy = _on(bits, "analogy")
    return Features(
        moves=FORWARD_MOVES if forward else ALL_MOVES,
        lost_moves=ALL_MOVES if _on(bits, "retreat") else None,
        ban=_on(bits, "ban"),
        closed=_on(bits, "closed"),
        keep_goal=_on(bits, "goal"),
        strict=_on(bits, "strict"),
        analogy=("always" if _on(bits, "always") else "work") if analogy else "",
        patient=_on(bits, "patient"),
        approach=_on(bits, "approach"),
        recover=_on(bits, "recover"),
        eager=_on(bits, "eager"),
        cases=_on(bits, "cases"),
        untried=_on(bits, "untried"),
        neg_cases=_on(bits, "negcases"),
        wide_side=_on(bits, "wide"),
        crossing=_on(bits, "crossing"),
        crossing_hold=_on(bits, "hold"),
        memory=memory_pairs(bits),
        exact=_on(bits, "exact"),
        steady=_on(bits, "steady"),
        brief=_on(bits, "brief"),
        ahead=_on(bits, "ahead"),
        revise=_on(bits, "revise"),
        astern=_on(bits, "astern"),
        central=_on(bits, "central"),
        settle=_on(bits, "settle"),
        spent=_on(bits, "spent"),
        toward=_on(bits, "toward"),
        fleeting=_on(bits, "fleeting"),
        away=_on(bits, "away"),
        inward=_on(bits, "inward"),
        chase=_on(bits, "chase"),
        vertex=_on(bits, "vertex"),
        seek=_on(bits, "seek"),
        blind=_on(bits, "blind"),
        passed=_on(bits, "passed"),
        grounded=_on(bits, "grounded"),
        carry=_on(bits, "carry"),
        onward=_on(bits, "onward"),
    )
