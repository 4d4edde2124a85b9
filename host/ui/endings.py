"""How the evaluation starts that failed ended, read from a session log.

A start that fails on time near the line usually has a loop to show: a move that loses
the line and one that finds it again, begun over and over.  :func:`endings` reads each
failed start's last :data:`ENDING_MS` of robot time from the frames: the moves begun
there, by the sensor part of the state the firmware read (the SENSORS frames through
the firmware's thresholds and hysteresis), and the laps made meanwhile.  ``djsm
report`` puts them on its page; ``djsm report --endings`` tallies them over many logs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from protocol import Action, FirmwareConfig
from protocol.words import sensor_vector
from sim import SensorHysteresis
from sim.evaluation import REASON_OFF_LINE, REASON_TIME

from host.logs.reader import LogData

#: How much of a failed start's end :func:`endings` looks at, ms of robot time.
ENDING_MS = 10_000
#: Less progress than this over :data:`ENDING_MS` (laps) is no way made.
NO_WAY_LAPS = 0.01


@dataclasses.dataclass
class Ending:
    """The last :data:`ENDING_MS` of one evaluation start that failed."""

    start: int  # 1..4
    reason: str
    laps: float
    laps_at_end: float  # progress over the stretch, laps
    #: (sensor part of the state, move): the times the move was begun in that state there.
    begun: dict[tuple[str, str], int]

    @property
    def moves(self) -> set[str]:
        return {move for _, move in self.begun}

    def what(self) -> str:
        """The stretch in words: its two most begun moves and what they add up to (a
        start out of time: the way made, or none, or the loop)."""
        top = sorted(self.begun.items(), key=lambda kv: -kv[1])[:2]
        said = ", ".join(f"{move} in `{state}` {n}×" for (state, move), n in top)
        if self.reason == REASON_OFF_LINE:
            return f"{said}: left the line"
        if self.reason != REASON_TIME:
            return said  # it made its laps: the reason says what failed, not the way
        if abs(self.laps_at_end) >= NO_WAY_LAPS:
            return f"{said}: way made, too slowly"
        if self.is_loop():
            return f"{said}: back and forth on one spot"
        return f"{said}: no way made"

    def is_loop(self) -> bool:
        """F and B all it drove, and no way made: the loop of a line lost and found."""
        return self.moves == {"F", "B"} and abs(self.laps_at_end) < NO_WAY_LAPS


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _sensor_part(mask: int) -> str:
    """The 8 sensor bits of a seen-mask as the paper prints them (``10`` off, ``01`` on)."""
    return f"{sensor_vector([bool(mask >> k & 1) for k in range(4)]):08b}"


def _header(first: str = "") -> list[str]:
    """The head of a table of endings, with a first column named ``first`` if given."""
    names = [*([first] if first else []), "start", "reason", "laps", f"laps in the last {ENDING_MS // 1000} s",
             "what it drove"]
    return ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]


def _row(e: Ending, first: str = "") -> str:
    lead = f"| {first} " if first else ""
    return f"{lead}| {e.start} | {e.reason} | {e.laps:.2f} | {e.laps_at_end:+.3f} | {e.what()} |"


def endings(data: LogData) -> list[Ending]:
    """How each evaluation start that failed ended: the moves it began in its last
    :data:`ENDING_MS` of robot time, by the sensor part of the state the firmware read
    (the thresholds of the log's meta record, else the defaults), and the way it made.

    A start that fails on time and stays near the line has a loop to show: a move that
    loses the line and one that finds it again, begun over and over."""
    result = data.result
    if result is None:
        return []
    starts = result["evaluation"]["starts"]
    thresholds = data.meta.get("thresholds") or {}
    config = FirmwareConfig()
    on, off = thresholds.get("on", config.threshold_on), thresholds.get("off", config.threshold_off)
    # The world's clock restarts at each start, and a start's first frames may come
    # before its phase event: a run of ticks is cut where the clock goes back, and the
    # evaluation's starts are the last runs.
    runs: list[list[tuple[int, int, int]]] = []  # (robot_ms, mask, action)
    reading = SensorHysteresis(on, off)
    mask_at: dict[int, int] = {}
    last_t: int | None = None
    laps: dict[int, list[tuple[int, float]]] = {}
    for r in data.records:
        if r["rec"] == "pose" and r.get("phase") == "evaluation":
            laps.setdefault(r["start"], []).append((r["robot_ms"], r["laps"]))
        if r["rec"] != "frame" or "fields" not in r:
            continue
        fields = r["fields"]
        if r["type"] in ("SENSORS", "TEACH"):
            t_ms = fields["t_ms"]
            if last_t is None or t_ms < last_t:
                runs.append([])
                reading.reset()  # each start is a robot booted afresh
                mask_at = {}
            last_t = t_ms
            mask_at[t_ms] = reading.update(fields["adc"])
        elif r["type"] == "DRIVE" and fields["t_ms"] in mask_at:
            runs[-1].append((fields["t_ms"], mask_at.pop(fields["t_ms"]), fields["action"]))
    ticks = dict(enumerate(runs[-len(starts):])) if len(runs) >= len(starts) else {}
    out = []
    for k, s in enumerate(starts):
        if s["passed"] or not ticks.get(k):
            continue
        run = ticks[k]
        since = run[-1][0] - ENDING_MS
        begun: dict[tuple[str, str], int] = {}
        last: tuple[int, int] | None = None
        for t_ms, mask, action in run:
            if t_ms < since:
                continue
            if (mask, action) != last:
                key = (_sensor_part(mask), Action(action).name)
                begun[key] = begun.get(key, 0) + 1
                last = (mask, action)
        way = [v for t_ms, v in laps.get(k, []) if t_ms >= since]
        out.append(Ending(k + 1, s["reason"], s["laps"], way[-1] - way[0] if way else 0.0, begun))
    return out


def endings_markdown(found: list[Ending]) -> list[str]:
    """The lines of the summary's table of :func:`endings` (none when no start failed)."""
    if not found:
        return []
    lines = [f"How each start that failed ended: the moves begun in its last {ENDING_MS // 1000} s of robot "
             "time, by the sensor part of the state (`11223344`), as the firmware reads it.", "", *_header()]
    return [*lines, *(_row(e) for e in found), ""]


def tally_markdown(found: Sequence[tuple[str, list[Ending]]], logs: int) -> list[str]:
    """``djsm report --endings``: every failed start of ``found`` (a log's name and its
    endings), then how many were back and forth on one spot and in which states F was."""
    lines = _header("log")
    loops = failed = with_loop = with_failed = 0
    f_states: dict[str, int] = {}
    for name, ends in found:
        with_failed += bool(ends)
        looped = False
        for e in ends:
            failed += 1
            lines.append(_row(e, name))
            if e.is_loop():
                loops += 1
                looped = True
                state = max((k for k in e.begun if k[1] == "F"), key=lambda k: e.begun[k])[0]
                f_states[state] = f_states.get(state, 0) + 1
        with_loop += looped
    lines += ["", f"{_count(logs, 'log')}, {with_failed} with a failed start; {_count(failed, 'failed start')}, "
              f"{loops} of them back and forth on one spot (in {_count(with_loop, 'log')})."]
    if f_states:
        lines.append("F begun most, in those: " + ", ".join(
            f"`{s}` {n}" for s, n in sorted(f_states.items(), key=lambda kv: -kv[1])) + ".")
    return lines
