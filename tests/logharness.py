"""A logged in-process run on the small ring, shared by the log, MCAP, replay and report tests."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from host.lab.experiment import RunSpec, run_experiment
from host.logs import writer as logmod
from host.logs.writer import SessionLog
from host.runtime.link import Link, LinkStats
from host.runtime.session import Session, SessionCounters
from protocol import Drive
from sim import Observation
from paths import RING

__all__ = ["RING", "LoggedRun", "logged_run", "total_counters"]


@dataclasses.dataclass
class LoggedRun:
    log: Path
    result: dict[str, Any]
    counters: SessionCounters  # of all the run's sessions (its robots) together
    stats: LinkStats  # of all the run's links together


def total_counters(sessions: list[Session]) -> SessionCounters:
    """The counters of several sessions added up, the rules merged."""
    out = SessionCounters()
    for session in sessions:
        for field in dataclasses.fields(SessionCounters):
            mine, theirs = getattr(out, field.name), getattr(session.counters, field.name)
            if isinstance(mine, dict):
                for key, n in theirs.items():
                    mine[key] = mine.get(key, 0) + n
            else:
                setattr(out, field.name, mine + theirs)
    return out


def logged_run(tmp_path: Path, seed: int = 3, max_train_s: float = 25.0, mode: str = "rl",
               subscribers: tuple[logmod.Subscriber, ...] = (), variant: str = "paper") -> LoggedRun:
    """One in-process run on the small ring with a session log (shared by the log tests).

    The paper's variant by default: its training sends the robot home, which these
    tests want to see in the log."""
    path = tmp_path / f"run-{seed}.jsonl"
    spec = RunSpec(seed=seed, track=RING, max_train_s=max_train_s, mode=mode, variant=variant)
    links: list[Link] = []
    sessions: dict[int, Session] = {}
    with SessionLog(path, "run") as log:
        for subscriber in subscribers:
            log.subscribe(subscriber)
        log.meta(spec=dataclasses.asdict(spec), track=spec.load_track().to_dict())

        def attach(link: Link) -> None:
            links.append(link)
            log.attach(link)

        def on_tick(phase: str, session: Session, obs: Observation, drive: Drive) -> None:
            sessions.setdefault(id(session), session)
            log.on_tick(phase, session, obs, drive)

        result = run_experiment(spec, where="inprocess", on_tick=on_tick, attach=attach)
        log.event("result", result=result)
    assert len(links) == len(sessions) == 5, "one robot to train, one per evaluation start"
    return LoggedRun(path, result, total_counters(list(sessions.values())), LinkStats.total(x.stats for x in links))
