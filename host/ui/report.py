"""``djsm report``: the figures of a session log a person would put in a paper, and a summary.

From one log: the track with the robot's path coloured by phase and the HOMEs marked
(``path.png``), examples and hypotheses over robot time with the unknown-state
encounters (``learning.png``), the sensors and actions over time (``timeline.png``),
and ``summary.md``, one page with the images and the numbers, and how each evaluation
start that failed ended (:mod:`host.ui.endings`).  Matplotlib draws on
its Agg backend through ``Figure`` objects, so no display or pyplot state is involved.

The x axis of every time plot is the session's robot time: the control ticks of all
phases and evaluation starts one after another (the world's clock restarts at each).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

from matplotlib.axes import Axes  # noqa: E402  (the backend is chosen first)
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from protocol import Action, Source  # noqa: E402
from protocol.words import parse_word  # noqa: E402

from host.ui.dashboard import DashboardState  # noqa: E402
from host.ui.endings import endings, endings_markdown  # noqa: E402
from host.errors import LogError  # noqa: E402
from host.ui.tables import format_kb, format_run_kb  # noqa: E402
from host.logs.reader import LogData, read_log  # noqa: E402

DPI = 150
PHASE_COLOURS = {"training": "tab:blue", "evaluation": "tab:orange"}
#: The timeline's lower panel shows this much robot time from the start of training.
ZOOM_S = 10.0
_ACTION_COLOURS = ["#bbbbbb", "tab:green", "tab:red", "tab:blue", "tab:purple"]  # STOP F B L R
_SOURCE_COLOURS = ["#dddddd", "tab:green", "tab:orange", "tab:blue", "tab:red"]  # idle hyp random teacher home


@dataclasses.dataclass
class Series:
    """What the figures plot, sampled from the log on the session's robot clock (s)."""

    ticks_s: list[float] = dataclasses.field(default_factory=list)  # one per SENSORS/TEACH tick
    adc: list[tuple[int, ...]] = dataclasses.field(default_factory=list)
    drive_s: list[float] = dataclasses.field(default_factory=list)
    action: list[int] = dataclasses.field(default_factory=list)
    source: list[int] = dataclasses.field(default_factory=list)
    learn_s: list[float] = dataclasses.field(default_factory=list)  # at each learning event
    learn: list[tuple[int, int, int, int]] = dataclasses.field(default_factory=list)  # ex+ ex- hyp+ hyp-
    unknown_s: list[float] = dataclasses.field(default_factory=list)  # a random draw after a decided tick
    home_s: list[float] = dataclasses.field(default_factory=list)
    phases: list[tuple[str, float]] = dataclasses.field(default_factory=list)  # (phase, start time)
    poses: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    end_s: float = 0.0
    state: DashboardState = dataclasses.field(default_factory=DashboardState)


def series(data: LogData) -> Series:
    """Fold the log through the dashboard's state, which keeps the session's robot clock."""
    out = Series()
    state = out.state
    last_source: int | None = None
    for r in data.records:
        state.apply(r)
        kind = r["rec"]
        now = state.robot_s
        if kind == "frame" and "fields" in r:
            name = r["type"]
            if name in ("SENSORS", "TEACH"):
                if not out.ticks_s or now != out.ticks_s[-1]:
                    out.ticks_s.append(now)
                    out.adc.append(tuple(r["fields"]["adc"]))
            elif name == "DRIVE":
                source = r["fields"]["source"]
                out.drive_s.append(now)
                out.action.append(r["fields"]["action"])
                out.source.append(source)
                if source == Source.RANDOM and last_source != Source.RANDOM:
                    out.unknown_s.append(now)
                last_source = source
        elif kind == "event":
            name = r["event"]
            if name in ("example", "hypothesis", "retracted", "revised"):
                out.learn_s.append(now)
                out.learn.append((state.examples_pos, state.examples_neg,
                                  len(state.kb_pos), len(state.kb_neg)))
            elif name == "home":
                out.home_s.append(now)
            elif name == "phase":
                out.phases.append((r["phase"], now))
        elif kind == "pose":
            out.poses.append(r)
    out.end_s = state.robot_s
    return out


def _new_figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def _shade_phases(ax: Axes, s: Series) -> None:
    """Evaluation in a light band, each start's beginning a thin line."""
    for (phase, t0), nxt in zip(s.phases, [*s.phases[1:], ("", s.end_s)]):
        if phase == "evaluation":
            ax.axvspan(t0, nxt[1], color=PHASE_COLOURS["evaluation"], alpha=0.08, lw=0)
            ax.axvline(t0, color=PHASE_COLOURS["evaluation"], lw=0.6, alpha=0.6)


# --- the figures ------------------------------------------------------------------------------


def path_figure(data: LogData, s: Series, out: Path) -> Path:
    """The track, the robot's path by phase, HOMEs and evaluation starts."""
    fig = _new_figure(6.5, 6.0)
    ax = fig.add_subplot()
    track = data.meta.get("track")
    if track:
        xs, ys = zip(*track["points"], track["points"][0])
        ax.plot(xs, ys, color="black", lw=3, solid_capstyle="round", label="line", zorder=1)
        x0, y0, x1, y1 = track["field"]
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="grey", lw=1)
        hx, hy, ht = track["home"]
        ax.annotate("", xy=(hx + 0.06 * math.cos(ht), hy + 0.06 * math.sin(ht)), xytext=(hx, hy),
                    arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.5})
        ax.plot([hx], [hy], "o", color="tab:red", ms=5, label="home pose", zorder=4)
    labelled: set[str] = set()
    segment: list[dict[str, Any]] = []

    def flush() -> None:
        if len(segment) > 1:
            phase = segment[0]["phase"]
            ax.plot([p["x"] for p in segment], [p["y"] for p in segment], lw=1,
                    color=PHASE_COLOURS.get(phase, "tab:grey"), alpha=0.8, zorder=2,
                    label=None if phase in labelled else f"path, {phase}")
            labelled.add(phase)
        segment.clear()

    for p in s.poses:
        if segment and (p["phase"], p["start"]) != (segment[-1]["phase"], segment[-1]["start"]):
            flush()
        if not segment and p["phase"] == "evaluation":
            ax.plot([p["x"]], [p["y"]], "^", color=PHASE_COLOURS["evaluation"], ms=7, zorder=3,
                    label=None if "start" in labelled else "evaluation start")
            labelled.add("start")
        segment.append(p)
        if p["home"]:
            flush()  # the next pose is back at home
    flush()
    homes = [p for p in s.poses if p["home"]]
    if homes:
        ax.plot([p["x"] for p in homes], [p["y"] for p in homes], "x", color="tab:red", ms=7, mew=2, zorder=5,
                label=f"HOME (rule 5), {len(homes)}")
    ax.set_aspect("equal")
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_title(_title(data, "path"))
    ax.legend(loc="upper right", fontsize="small", framealpha=0.9)
    return _save(fig, out / "path.png")


def learning_figure(data: LogData, s: Series, out: Path) -> Path:
    """Examples and hypotheses per sign over robot time, unknown states and HOMEs."""
    fig = _new_figure(8.0, 4.5)
    ax = fig.add_subplot()
    times = [0.0, *s.learn_s, s.end_s]
    rows = [(0, 0, 0, 0), *s.learn, s.learn[-1] if s.learn else (0, 0, 0, 0)]
    styles = (("examples (+)", "tab:green", "-"), ("examples (-)", "tab:red", "-"),
              ("hypotheses (+)", "tab:green", "--"), ("hypotheses (-)", "tab:red", "--"))
    for k, (label, colour, style) in enumerate(styles):
        ax.step(times, [row[k] for row in rows], where="post", color=colour, ls=style, label=label)
    top = max([1, *(max(row) for row in rows)])
    if s.unknown_s:
        ax.plot(s.unknown_s, [-0.04 * top] * len(s.unknown_s), "|", color="tab:grey", ms=8,
                label=f"random draw after a decided tick ({len(s.unknown_s)})")
    for i, t in enumerate(s.home_s):
        ax.axvline(t, color="tab:red", lw=0.6, alpha=0.5, ls=":", label="HOME" if i == 0 else None)
    # Training gets the whole axis: the evaluation after it learns nothing, and on the
    # session's axis it squeezed training into the first few percent.
    training_end = next((t for phase, t in s.phases if phase == "evaluation"), s.end_s)
    ax.set_xlim(0, max(training_end, 1e-3))
    ax.set_ylim(-0.08 * top, top * 1.1)
    ax.set_xlabel("robot time of training, s")
    ax.set_ylabel("count")
    ax.set_title(_title(data, "learning"))
    ax.legend(loc="center right", fontsize="small")
    return _save(fig, out / "learning.png")


def timeline_figure(data: LogData, s: Series, out: Path) -> Path:
    """The four sensors, the action and its source over the whole session and, below,
    the first :data:`ZOOM_S` seconds of training."""
    fig = _new_figure(9.0, 5.5)
    grid = fig.add_gridspec(6, 1, height_ratios=[4, 1, 1, 4, 1, 1])
    axes = [fig.add_subplot(grid[i]) for i in range(6)]
    training = next((t for phase, t in s.phases if phase == "training"), 0.0)
    _timeline(axes[:3], s, 0.0, max(s.end_s, 1e-3))
    _timeline(axes[3:], s, training, training + ZOOM_S)
    fig.suptitle(_title(data, "sensors and actions"))
    axes[0].set_title("whole session (darker = darker floor under the sensor)", fontsize="medium")
    axes[3].set_title(f"first {ZOOM_S:g} s of training", fontsize="medium")
    for ax in (axes[2], axes[5]):
        ax.set_xlabel("robot time of the session, s")
    for loc, title, colours, names in (
            ("outside lower left", "action", _ACTION_COLOURS, [a.name for a in Action]),
            ("outside lower right", "source", _SOURCE_COLOURS, [x.name.lower().replace("_", " ") for x in Source])):
        fig.legend(handles=[Patch(color=c, label=n) for c, n in zip(colours, names)], loc=loc, title=title,
                   ncols=len(names), fontsize="x-small", title_fontsize="small", frameon=False)
    return _save(fig, out / "timeline.png")


def _timeline(axes: list[Axes], s: Series, t0: float, t1: float) -> None:
    sensors, actions, sources = axes
    ticks = [i for i, t in enumerate(s.ticks_s) if t0 <= t <= t1]
    if ticks:
        image = [[s.adc[i][k] for i in ticks] for k in range(4)]
        sensors.imshow(image, aspect="auto", cmap="Greys", vmin=0, vmax=1023, interpolation="nearest",
                       extent=(s.ticks_s[ticks[0]], s.ticks_s[ticks[-1]], 4.5, 0.5))
    sensors.set_yticks([1, 2, 3, 4], ["sensor 1", "2", "3", "4"])
    drives = [i for i, t in enumerate(s.drive_s) if t0 <= t <= t1]
    for ax, values, colours, label in ((actions, s.action, _ACTION_COLOURS, "action"),
                                       (sources, s.source, _SOURCE_COLOURS, "source")):
        if drives:
            ax.imshow([[values[i] for i in drives]], aspect="auto", cmap=ListedColormap(colours), vmin=-0.5,
                      vmax=len(colours) - 0.5, interpolation="nearest",
                      extent=(s.drive_s[drives[0]], s.drive_s[drives[-1]], 0.5, -0.5))
        ax.set_yticks([0], [label])
    for ax in axes:
        ax.set_xlim(t0, t1)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)


def _title(data: LogData, what: str) -> str:
    spec = data.meta.get("spec") or {}
    bits = [f"{k} {spec[k]}" for k in ("target", "seed", "variant", "mode") if k in spec]
    track = data.meta.get("track")
    if track:
        bits.append(f"track {track['name']}")
    return f"{what}: " + ", ".join(bits) if bits else what


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


# --- the page ---------------------------------------------------------------------------------


def summary_markdown(data: LogData, s: Series, images: list[Path]) -> str:
    h, state, result = data.header, s.state, data.result
    lines = [f"# djsm {h.get('command', 'session')}: {h.get('started_utc', '')}", ""]
    spec = data.meta.get("spec") or {}
    if spec:
        lines += ["| setting | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in spec.items()]
        lines.append("")
    if result is not None:
        e, t = result["evaluation"], result.get("training")  # `djsm evaluate` trains nothing
        verdict = f"**Result: {result['result']}**, {e['starts_passed']}/{len(e['starts'])} evaluation starts passed."
        if t is not None:
            verdict += (f" Training: {t['sim_seconds']:.1f} s of robot time, {t['laps']:.2f} laps, "
                        f"{t['examples_pos']} (+) / {t['examples_neg']} (-) examples, {t['homes']} homes"
                        f"{'' if t['complete'] else ' (stopped by the training budget, learning not complete)'}.")
        lines += [verdict, "", *endings_markdown(endings(data))]
        table = format_run_kb(result, with_result=False)
    else:
        table = format_kb([parse_word(w) for w in state.kb_pos], [parse_word(w) for w in state.kb_neg])
    lines += ["Knowledge base as the paper prints it:", "", "```", table, "```", ""]
    for image in images:
        lines += [f"![{image.stem}]({image.name})", ""]
    link = state.link
    rules = ", ".join(f"{'teacher' if k == 0 else f'rule {k}'}: {n}" for k, n in sorted(state.rules.items()))
    lines += [
        "| counter | value |", "|---|---|",
        f"| control ticks | {state.ticks} |",
        f"| robot time, s | {state.robot_s:.1f} |",
        f"| examples (+) / (-) | {state.examples_pos} / {state.examples_neg} |",
        f"| hypotheses (+) / (-) | {state.hypotheses_pos} / {state.hypotheses_neg} |",
        f"| classified | {rules or 'none'} |",
        f"| unknown states met (ticks, TELEMETRY) | {state.unknown_states} |",
        f"| random draws after a decided tick | {len(s.unknown_s)} |",
        f"| HOMEs | {state.homes} |",
        f"| frames tx / rx | {link.frames_tx} / {link.frames_rx} |",
        f"| bytes tx / rx (framed) | {link.bytes_tx} / {link.bytes_rx} |",
        f"| bad frames / CRC errors / NACKs | {link.bad_frames} / {link.crc_errors} / {link.nacks} |",
        "",
        f"From `{data.path.name}`, {len(data.records)} records.",
    ]
    return "\n".join(lines) + "\n"


def make_report(log_path: str | Path, out_dir: str | Path) -> list[Path]:
    """Write the figures and ``summary.md`` into ``out_dir``; the files written."""
    data = read_log(log_path)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LogError(f"cannot write the report into {out}: {exc.strerror or exc}") from exc
    s = series(data)
    images = [learning_figure(data, s, out), timeline_figure(data, s, out)]
    if data.meta.get("track") or s.poses:
        images.insert(0, path_figure(data, s, out))
    page = out / "summary.md"
    page.write_text(summary_markdown(data, s, images))
    return [*images, page]
