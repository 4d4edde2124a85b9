"""How a target's rules judge the built-in teacher's moves, state by state.

The teacher drives 2 laps from each evaluation start, reading the sensors as the
firmware does; every change of the sensor state S while it holds a move is judged as
reinforcement learning judges a move (DESIGN section 4, rules 1-4).  A move that gets
both verdicts in one state is one that the 8 bits cannot tell right from wrong under
this target: the robot cannot learn the teacher's behaviour there from the target
alone (docs/djsm.md, "What the target says of the teacher").

=============  ==================================================================
field          meaning
=============  ==================================================================
``state``      the paper's 8 sensor bits, ``11223344`` (``01`` sees the line)
``move``       the teacher's move in that state (F, B, L, R)
``rules``      how often each of rules 1-4 judged it: 1 off -> off, 2 off -> on,
               3 on -> off, 4 on -> on ("on": T holds)
``positive``   (+) verdicts as the paper counts them (rules 2, 3, 4)
``negative``   (-) verdicts as the paper counts them (rule 1)
``strict``     the same pair with variant ``strict`` (rule 3 is a (-)example)
=============  ==================================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from protocol import FirmwareConfig
from protocol.target import compile_target
from protocol.words import sensor_vector
from sim import EdgeFollower, LineWorld, StartJudge, Track, evaluation_starts

#: A start's cap: the teacher makes its 2 laps of a built-in track in well under this,
#: and on a track it cannot follow the judge's off-line rule ends the start first.
_CAP_S = 600.0


@dataclass(frozen=True)
class StateVerdicts:
    """What rules 1-4 said of the teacher's move in one state (the module's table)."""

    seen: int  # bit k-1: sensor k sees the line
    move: str
    rules: tuple[int, int, int, int]

    @property
    def state(self) -> str:
        return f"{sensor_vector([bool(self.seen >> k & 1) for k in range(4)]):08b}"

    @property
    def positive(self) -> int:
        return self.rules[1] + self.rules[2] + self.rules[3]

    @property
    def negative(self) -> int:
        return self.rules[0]

    @property
    def strict(self) -> tuple[int, int]:
        return self.rules[1] + self.rules[3], self.rules[0] + self.rules[2]

    def to_json(self) -> dict[str, Any]:
        return {"state": self.state, "move": self.move, "rules": dict(zip("1234", self.rules)),
                "positive": self.positive, "negative": self.negative,
                "strict": {"positive": self.strict[0], "negative": self.strict[1]}}


def teacher_verdicts(track: Track, config: FirmwareConfig, seed: int = 0) -> list[StateVerdicts]:
    """The teacher's moves on ``track`` judged by the target of ``config``, one row per
    state the teacher met (ordered by the seen sensors), from its 2 laps of each start."""
    table = compile_target(config.target)
    pwm = dict(zip("FBLR", config.pwm))
    counts: dict[tuple[int, str], list[int]] = {}
    world = LineWorld(track)
    for pose in evaluation_starts(track):
        teacher = EdgeFollower.reading_as_firmware(config.threshold_on, config.threshold_off)
        judge = StartJudge(track, _CAP_S)
        observation = world.reset(seed=seed, pose=pose)
        judge.update(observation)
        move = teacher(observation.adc)
        held = (teacher.seen_mask, move)
        while True:
            observation = world.step(*pwm[move])
            judge.update(observation)
            if judge.done:
                break  # the start is over: what the last step led to is no change of hold
            move = teacher(observation.adc)
            seen = teacher.seen_mask
            if seen != held[0]:
                # Rules 1-4 as the firmware applies them (docs/djsm.md, Classification).
                was, now = table >> held[0] & 1, table >> seen & 1
                rule = (3 if not now else 4) if was else (2 if now else 1)
                counts.setdefault(held, [0, 0, 0, 0])[rule - 1] += 1
                held = (seen, move)
    return [StateVerdicts(seen, move, (r[0], r[1], r[2], r[3])) for (seen, move), r in sorted(counts.items())]
