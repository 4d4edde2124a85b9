"""``djsm bench``: every speed figure of the project from one command.

Each figure is a median over repeated measurements in this process, but for
``run_command_wall_s``: the default run as the command ``djsm run --no-log --quiet``,
a process of its own, whose wall time is what a user waits for (Python's start-up and
the teacher's laps, which ``run_wall_s`` pays once for all its runs, included).  The
firmware is reached only through its public entry point (its own process on a pty, or
``firmware_model.boot`` on an in-memory port), so what is timed is what a user runs.
Where the C firmware for the ATmega328P is built (``make firmware``), the cost of
its control tick is counted in simulated CPU cycles by simavr over a whole training
and reported in microseconds at its 16 MHz clock.
"""

from __future__ import annotations

import dataclasses
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import firmware_model
from protocol import (
    Drive,
    FirmwareConfig,
    KbClear,
    KbTable,
    KbWrite,
    Mode,
    Sensors,
    Source,
    decode_payload,
    encode_message,
    encode_payload,
)
from protocol.limits import BITS_PER_BYTE_8N1, DEFAULT_BAUD
from protocol.words import make_word, sensor_vector
from sim import LineWorld, load_track

from host.errors import FirmwareProcessError, HostError, NackError
from host.lab.experiment import RunSpec, run_experiment
from host.lab.sweep import firmware_used, map_runs, seed_specs
from host.logs.writer import SessionLog
from host.runtime import avr, flasher
from host.runtime.firmware_process import FirmwareProcess, InProcessFirmware, native_unavailable
from host.runtime.link import Link
from host.runtime.session import Session
from host.runtime.transports.memory import memory_pair
from host.runtime.transports.pty import PtyPort

CONTROL_HZ = 100
#: Default runs timed for ``run_wall_s`` (each takes seconds; the pty figure has more).
#: Five, not three: on a shared 2-core machine one run in three can take a third longer.
RUN_REPEATS = 5
#: Runs of the timed sweep (seeds 1..N): enough that one slow stretch of the machine
#: does not decide the rate.
SWEEP_RUNS = 16
#: Worker processes of the timed sweep: one per core of the machine the goals are for.
SWEEP_JOBS = 2
#: Additions of the pure-Python reference loop (``reference_loop_ms``).
REFERENCE_ADDS = 3_000_000


def _median_rate(samples: list[float]) -> float:
    return statistics.median(samples)


def _lockstep_ticks_per_s(link: Link, ticks: int, repeats: int, seed: int = 4) -> tuple[float, int]:
    """Ticks per second of SENSORS -> DRIVE -> world.step in reinforcement mode."""
    track = load_track("oval")
    rates = []
    total_bytes = 0
    for r in range(repeats):
        world = LineWorld(track)
        session = Session(link, world, track)
        session.set_mode(Mode.LEARN_RL)
        obs = world.reset(seed=seed + r)
        before = link.stats.bytes_tx + link.stats.bytes_rx
        t0 = time.perf_counter()
        for _ in range(ticks):
            drive = session.tick(obs)
            obs = world.step(drive.pwm_left, drive.pwm_right)
        rates.append(ticks / (time.perf_counter() - t0))
        total_bytes = link.stats.bytes_tx + link.stats.bytes_rx - before
        session.set_mode(Mode.IDLE)
        session.close()
        link.drain()
    return _median_rate(rates), total_bytes


def run_ticks(result: dict[str, Any]) -> int:
    """Control ticks of a run: its training and each evaluation start, at CONTROL_HZ."""
    seconds = result["training"]["sim_seconds"] + sum(s["sim_seconds"] for s in result["evaluation"]["starts"])
    return round(seconds * CONTROL_HZ)


def _percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


def firmware_tick_times(ticks: int, seed: int = 4, native: bool = False) -> list[float]:
    """Seconds per firmware superloop pass that handles one SENSORS (decode, decide,
    classify, closure, encode), timed around ``poll`` of an in-process board (the
    model's, or with ``native`` the C firmware's compiled here, ctypes calls included)."""
    times: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        fw = InProcessFirmware(Path(tmp) / "bench.flash", native=native)
        board = fw.board
        track = load_track("oval")
        world = LineWorld(track)
        link = fw.link
        session = Session(link, world, track)
        flasher.upload(link, FirmwareConfig(seed=seed))
        session.set_mode(Mode.LEARN_RL)
        obs = world.reset(seed=seed)
        host_end = link.port
        raw_poll = board.poll

        def timed_poll() -> int:
            t0 = time.perf_counter()
            n = raw_poll()
            if n:
                times.append(time.perf_counter() - t0)
            return n

        link.pump = timed_poll
        for _ in range(ticks):
            drive = session.tick(obs)
            obs = world.step(drive.pwm_left, drive.pwm_right)
        assert host_end is link.port
        fw.__exit__()
    return times


#: The link ceiling's partner: reads a SENSORS-sized frame, answers a DRIVE-sized one,
#: nothing else (argv: device, bytes in, bytes out, spin seconds).  Opened as the firmware
#: opens its port, and it waits as the firmware's line waits: a short poll, then ``select``.
#: A partner that slept in a blocking read would pay the scheduler's wake-up on every
#: round trip that the firmware does not pay, and the loop could beat its "ceiling".
_ECHO = """
import os, select, sys, termios, time, tty
fd = os.open(sys.argv[1], os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
tty.setraw(fd, termios.TCSANOW)
n_in, reply = int(sys.argv[2]), b"\\x55" * (int(sys.argv[3]) - 1) + b"\\x00"
spin_s = float(sys.argv[4])
os.write(fd, b"\\x00")
got = 0
while True:
    end = time.perf_counter() + spin_s
    data = b""
    while True:
        try:
            data = os.read(fd, 4096)
            break
        except BlockingIOError:
            if time.perf_counter() >= end:
                select.select([fd], [], [], 1.0)
    if not data:
        break
    got += len(data)
    while got >= n_in:
        got -= n_in
        os.write(fd, reply)
"""
#: Repeats of the link ceiling at the least: each is a few hundred round trips, and the
#: best of them is the ceiling (a slow stretch of the machine lowers a median, not the best).
CEILING_REPEATS = 5


def pty_ceiling_ticks_per_s(rounds: int, repeats: int) -> float:
    """Round trips per second of a SENSORS-sized frame and a DRIVE-sized reply over a pty
    between two processes doing nothing else, both waiting as the lockstep loop's ends
    wait: the most the lockstep loop could reach over this link (the host's side reads
    with the link's own transport).  The best of ``repeats`` (CEILING_REPEATS at the least)."""
    n_in = len(encode_message(Sensors(123456, (100, 900, 850, 120)), 7))
    n_out = len(encode_message(Drive(123456, 3, 0, 150, Source.HYPOTHESIS), 7))
    port = PtyPort()
    child = subprocess.Popen([sys.executable, "-c", _ECHO, port.device, str(n_in), str(n_out), str(port.spin_s)])
    frame = b"\x55" * (n_in - 1) + b"\x00"
    rates = []
    try:
        port.timeout = 5.0
        if port.read_available(wait=True) != b"\x00":
            raise FirmwareProcessError("the pty echo process did not start")
        for _ in range(max(repeats, CEILING_REPEATS)):
            t0 = time.perf_counter()
            for _ in range(rounds):
                port.write(frame)
                got = 0
                while got < n_out:
                    got += len(port.read_available(wait=True))
            rates.append(rounds / (time.perf_counter() - t0))
    finally:
        child.kill()
        child.wait()
        port.close()
    return max(rates)


#: The clock of the ATmega328P board the firmware is built for (the .mmcu section says so to simavr).
AVR_F_CPU_HZ = 16_000_000


def avr_tick_figures(spec: RunSpec) -> dict[str, Any]:
    """The AVR's control tick over one run of ``spec`` on it, from simavr's cycle counter:
    from the end of a SENSORS frame to its DRIVE queued, p50/p99/max in microseconds at
    16 MHz (``avr_tick_*_us``, waiting for room in the TX ring included) and the cycles
    the CPU ran of it (``avr_tick_busy_*_us``, the wait left out)."""
    with tempfile.TemporaryDirectory() as tmp:
        stats_path = Path(tmp) / "avr-stats.json"
        run_experiment(spec, where="avr", avr_stats=str(stats_path))
        stats = json.loads(stats_path.read_text())
    us_per_cycle = 1e6 / stats["f_cpu"]
    out: dict[str, Any] = {"avr_ticks": stats["ticks"], "avr_f_cpu_hz": stats["f_cpu"]}
    for name, key in (("avr_tick", "tick_cycles"), ("avr_tick_busy", "tick_busy_cycles")):
        for q in ("p50", "p99", "max"):
            out[f"{name}_{q}_us"] = round(stats[f"{key}_{q}"] * us_per_cycle, 1)
    out["avr_ram_peak"] = stats["ram_peak"]
    return out


def avr_bench(quick: bool = False, track: str | None = None) -> dict[str, Any]:
    """The AVR figures alone (``djsm bench --avr``): the default run, or a short one."""
    avr.check_built()
    spec = RunSpec(max_train_s=30.0) if quick else RunSpec()
    if track:
        spec = dataclasses.replace(spec, track=track)
    return {**avr_tick_figures(spec), "avr_run": {"track": spec.track, "variant": spec.variant,
                                                  "max_train_s": spec.max_train_s}}


def format_avr(r: dict[str, Any]) -> str:
    """The AVR rows of :func:`format_bench`."""
    return "\n".join([
        f"AVR control tick p50 / p99 / max at {r['avr_f_cpu_hz'] / 1e6:g} MHz, us (simavr cycles, {r['avr_ticks']} ticks)"
        f"  {r['avr_tick_p50_us']} / {r['avr_tick_p99_us']} / {r['avr_tick_max_us']}",
        f"  of which the CPU ran (no wait for the TX ring), us"
        f"  {r['avr_tick_busy_p50_us']} / {r['avr_tick_busy_p99_us']} / {r['avr_tick_busy_max_us']}",
        f"AVR RAM at its peak (static + deepest stack), bytes  {r['avr_ram_peak']} / 2048",
    ])


def closure_cost_table(sizes: tuple[int, ...] = (1, 4, 8, 16, 24, 31)) -> list[dict[str, float]]:
    """Time of one KB_WRITE example (closure included) into P(+) holding n examples."""
    rows = []
    words = [make_word(sensor_vector(((i >> k) & 1 == 1 for k in range(4))), 1 + (i >> 4) % 4) for i in range(64)]
    with tempfile.TemporaryDirectory() as tmp:
        host, board_end = memory_pair()
        board = firmware_model.boot(board_end, str(Path(tmp) / "closure.flash"))
        link = Link(host, pump=board.poll)
        link.drain()
        for n in sizes:
            samples = []
            for _ in range(15):
                link.command(KbClear())
                for w in words[: n - 1]:
                    try:
                        link.command(KbWrite(KbTable.POS_EXAMPLES, (w,)))
                    except NackError:
                        pass  # a full hypothesis table: the example is kept, the rest reported
                frame = encode_message(KbWrite(KbTable.POS_EXAMPLES, (words[n - 1],)), 0)
                host.write(frame)
                t0 = time.perf_counter()
                board.poll()
                samples.append(time.perf_counter() - t0)
                link.drain()
            hyps = board.kb.counts()[KbTable.POS_HYPOTHESES]
            rows.append({"examples": n, "hypotheses": hyps, "us": round(statistics.median(samples) * 1e6, 1)})
        board.flash.close()
    return rows


def sim_step_us(steps: int = 5000) -> float:
    world = LineWorld(load_track("oval"))
    world.reset(seed=1)
    samples = []
    for _ in range(5):
        t0 = time.perf_counter()
        for i in range(steps):
            world.step(150, 0 if (i // 50) % 2 else 150)
        samples.append((time.perf_counter() - t0) / steps)
    # The best of the repeats: the step's cost with the core to itself, as a ceiling needs
    # (a repeat that shared the core with other work says more of that work than of the step).
    return min(samples) * 1e6


def codec_us(n: int = 20000) -> dict[str, float]:
    from protocol import FrameDecoder

    out = {}
    for name, msg in (("sensors", Sensors(123456, (100, 900, 850, 120))), ("drive", Drive(123456, 3, 0, 150, Source.HYPOTHESIS))):
        wire = encode_message(msg, 7)
        t0 = time.perf_counter()
        for _ in range(n):
            encode_message(msg, 7)
        out[f"encode_{name}_us"] = (time.perf_counter() - t0) / n * 1e6
        dec = FrameDecoder()
        t0 = time.perf_counter()
        for _ in range(n):
            dec.feed(wire)[0].message()
        out[f"decode_{name}_us"] = (time.perf_counter() - t0) / n * 1e6
    assert decode_payload(Sensors.TYPE, encode_payload(Sensors(1, (1, 2, 3, 4)))) == Sensors(1, (1, 2, 3, 4))
    return {k: round(v, 2) for k, v in out.items()}


def reference_loop_ms(repeats: int = 5) -> float:
    """The fastest of ``repeats`` timings of a fixed pure-Python loop, in ms: how fast this
    machine ran Python just then.  Taken at the start and at the end of the bench, it
    shows whether the machine kept its speed while the other figures were measured (a
    shared machine may not)."""
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        total = 0
        for i in range(REFERENCE_ADDS):
            total += i
        best = min(best, time.perf_counter() - t)
    return round(best * 1e3, 1)


def _timed(fn: Callable[[], Any]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run_command(spec: RunSpec) -> list[str]:
    """``djsm run --no-log --quiet`` of ``spec``, with this interpreter.

    ``python -m host.cli`` is the code of the ``djsm`` console script (``host.cli:main``,
    pyproject.toml), so it needs no script on the PATH and cannot pick another
    install's.  Every option of the spec is spelled out, so a quick bench's shorter
    run or ``--track`` is the run timed here too."""
    return [sys.executable, "-m", "host.cli", "run", "--no-log", "--quiet", "--seed", str(spec.seed),
            "--target", spec.target, "--track", spec.track, "--variant", spec.variant, "--mode", spec.mode,
            "--conflict", spec.conflict, "--max-train-s", repr(spec.max_train_s),
            "--max-train-laps", repr(spec.max_train_laps or 0)]  # 0: no lap cap, as None is


def run_command_wall_s(spec: RunSpec) -> float:
    """Wall seconds of :func:`run_command` from its spawn to its exit: a whole process,
    its Python start-up and the teacher's laps (cached in no earlier run) included."""
    t0 = time.perf_counter()
    p = subprocess.run(run_command(spec), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        said = p.stderr.strip().splitlines()
        raise HostError(f"the timed `djsm run --no-log --quiet` failed (exit {p.returncode})"
                        + (f": {said[-1]}" if said else ""))
    return wall


def run_bench(quick: bool = False, log: Callable[[str], None] = print, track: str | None = None) -> dict[str, Any]:
    """Every figure; ``quick`` shortens each measurement (for tests of the command),
    ``track`` replaces the default track of the timed runs."""
    ticks = 500 if quick else 3000
    repeats = 1 if quick else 5
    results: dict[str, Any] = {}
    why_not = native_unavailable()
    native = why_not is None
    if not native:
        log(f"native C firmware: not here ({why_not}); the sweep runs on the model")
    log("reference loop ...")
    start_ms = reference_loop_ms(1 if quick else 5)
    with tempfile.TemporaryDirectory() as tmp:
        log("lockstep over a pty (firmware in its own process) ...")
        with FirmwareProcess(Path(tmp) / "pty.flash") as link:
            rate, nbytes = _lockstep_ticks_per_s(link, ticks, repeats)
            results["ticks_per_s_pty"] = round(rate, 1)
            tx_per_tick = link.stats.bytes_tx / max(link.stats.frames_tx, 1)
        log("lockstep in process ...")
        fw = InProcessFirmware(Path(tmp) / "mem.flash")
        rate, nbytes = _lockstep_ticks_per_s(fw.link, ticks, repeats)
        fw.__exit__()
        results["ticks_per_s_inprocess"] = round(rate, 1)
        if native:
            log("lockstep in process, the native C firmware ...")
            fw = InProcessFirmware(Path(tmp) / "native.flash", native=True)
            rate, _ = _lockstep_ticks_per_s(fw.link, ticks, repeats)
            fw.__exit__()
            results["ticks_per_s_native"] = round(rate, 1)
        log("lockstep in process with a session log ...")
        session_log = SessionLog(Path(tmp) / "bench.jsonl", "bench")
        fw = InProcessFirmware(Path(tmp) / "log.flash", attach=session_log.attach)
        logged_rate, _ = _lockstep_ticks_per_s(fw.link, ticks, repeats)
        fw.__exit__()
        session_log.close()
        results["ticks_per_s_inprocess_logged"] = round(logged_rate, 1)
        results["log_bytes_per_tick"] = round((Path(tmp) / "bench.jsonl").stat().st_size / (ticks * repeats), 1)
    results["bytes_per_tick"] = round(nbytes / ticks, 2)
    log("firmware tick ...")
    times = firmware_tick_times(ticks * 2)
    results["firmware_tick_p50_us"] = round(_percentile(times, 0.50) * 1e6, 1)
    results["firmware_tick_p99_us"] = round(_percentile(times, 0.99) * 1e6, 1)
    results["firmware_tick_max_us"] = round(max(times) * 1e6, 1)
    if native:
        times = firmware_tick_times(ticks * 2, native=True)
        results["native_tick_p50_us"] = round(_percentile(times, 0.50) * 1e6, 1)
        results["native_tick_p99_us"] = round(_percentile(times, 0.99) * 1e6, 1)
    log("closure cost ...")
    results["closure_cost"] = closure_cost_table((1, 8, 31) if quick else (1, 4, 8, 16, 24, 31))
    log("simulator step ...")
    results["sim_step_us"] = round(sim_step_us(1000 if quick else 5000), 1)
    log("the link's ceiling: pty round trips between two processes doing nothing else ...")
    results["pty_ceiling_ticks_per_s"] = round(pty_ceiling_ticks_per_s(ticks, repeats), 1)
    results["pty_share_of_ceiling"] = round(results["ticks_per_s_pty"] / results["pty_ceiling_ticks_per_s"], 3)
    # Pure compute: the simulator's step and the firmware's tick alone, back to back.
    compute = 1e6 / (results["sim_step_us"] + results["firmware_tick_p50_us"])
    results["compute_ticks_per_s"] = round(compute, 1)
    results["inprocess_share_of_compute"] = round(results["ticks_per_s_inprocess"] / compute, 3)
    results.update(codec_us(2000 if quick else 20000))
    bytes_per_s = DEFAULT_BAUD / BITS_PER_BYTE_8N1
    # Each direction of a UART has the whole line rate; the busier one (host->fw,
    # SENSORS) is what would saturate first.
    per_direction = max(tx_per_tick, results["bytes_per_tick"] - tx_per_tick)
    results["bytes_per_tick_busier_direction"] = round(per_direction, 2)
    results["link_utilisation_115200"] = round(per_direction * CONTROL_HZ / bytes_per_s, 4)
    results["link_utilisation_115200_both_directions"] = round(results["bytes_per_tick"] * CONTROL_HZ / bytes_per_s, 4)
    log("default runs (firmware process on a pty) ...")
    spec = RunSpec(max_train_s=30.0) if quick else RunSpec()
    if track:
        spec = dataclasses.replace(spec, track=track)
    run_walls = [_timed(lambda: run_experiment(spec, where="subprocess")) for _ in range(1 if quick else RUN_REPEATS)]
    results["run_wall_s"] = round(statistics.median(run_walls), 2)
    log("default runs as `djsm run --no-log --quiet`, each a process of its own ...")
    command_walls = [run_command_wall_s(spec) for _ in range(1 if quick else RUN_REPEATS)]
    results["run_command_wall_s"] = round(statistics.median(command_walls), 2)
    try:
        avr.check_built()
    except FirmwareProcessError as exc:
        log(f"AVR tick: skipped ({exc})")
    else:
        log("AVR tick over a default run (C firmware in simavr) ...")
        results.update(avr_tick_figures(spec))
    n = 2 if quick else SWEEP_RUNS
    specs = seed_specs(dataclasses.replace(spec), range(1, n + 1))
    runs: list[dict[str, Any]] = []
    # As `djsm sweep` runs by default (--firmware auto); then, as its control, the same
    # runs on the model, which must come out the same.
    log(f"sweep with {SWEEP_JOBS} jobs ({'native C firmware' if native else 'model'}) ...")
    wall = _timed(lambda: runs.extend(map_runs(specs, SWEEP_JOBS)))
    results["sweep_runs"] = n
    results["sweep_firmware"] = firmware_used(runs)
    results["sweep_runs_per_min"] = round(n / wall * 60, 1)
    if native:
        log("the same sweep on the model ...")
        model_runs: list[dict[str, Any]] = []
        wall = _timed(lambda: model_runs.extend(map_runs(specs, SWEEP_JOBS, firmware="model")))
        results["sweep_runs_per_min_model"] = round(n / wall * 60, 1)
        if [_untimed(r) for r in model_runs] != [_untimed(r) for r in runs]:
            raise HostError("the sweep on the native firmware and on the model gave different runs")
    ticks = statistics.mean(run_ticks(r) for r in runs)
    results["sweep_ticks_per_run"] = round(ticks)
    # The rate the sweep would reach if the link and the host cost nothing: each job's
    # core running the simulator's step and the sweep's firmware's tick alone, for those ticks.
    tick_us = results["native_tick_p50_us"] if native else results["firmware_tick_p50_us"]
    sweep_compute = 1e6 / (results["sim_step_us"] + tick_us)
    results["sweep_ceiling_runs_per_min"] = round(SWEEP_JOBS * 60 * sweep_compute / ticks, 1)
    results["sweep_share_of_ceiling"] = round(results["sweep_runs_per_min"] / results["sweep_ceiling_runs_per_min"], 3)
    results["reference_loop_ms"] = [start_ms, reference_loop_ms(1 if quick else 5)]
    return results


def _untimed(run: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in run.items() if k != "timing"}


def _native_rows(r: dict[str, Any]) -> list[tuple[str, Any]]:
    """The C firmware compiled here, beside the model's figures (absent where it cannot build)."""
    if "ticks_per_s_native" not in r:
        return []
    return [
        ("lockstep ticks/s in process, native C firmware (same bytes)", r["ticks_per_s_native"]),
        ("native C firmware tick p50 / p99, us (ctypes calls included)",
         f"{r['native_tick_p50_us']} / {r['native_tick_p99_us']}"),
    ]


def _sweep_rows(r: dict[str, Any]) -> list[tuple[str, Any]]:
    """The timed sweep, named by its firmware, and its control on the model."""
    firmware = {"native": "native C firmware", "model": "model"}.get(r.get("sweep_firmware", "model"), "model")
    rows: list[tuple[str, Any]] = [
        (f"djsm sweep --jobs {SWEEP_JOBS}, runs/min ({r['sweep_runs']} runs, {firmware})", r["sweep_runs_per_min"])]
    if "sweep_runs_per_min_model" in r:
        rows.append(("  the same runs on the model (the same results), runs/min", r["sweep_runs_per_min_model"]))
    return rows


def _ceiling_rows(r: dict[str, Any]) -> list[tuple[str, Any]]:
    """The ceilings and the loops' shares of them (absent from a bench JSON made before them)."""
    if "pty_ceiling_ticks_per_s" not in r:
        return []
    return [
        ("pty ceiling: round trips/s, SENSORS + DRIVE sized, 2 bare processes", r["pty_ceiling_ticks_per_s"]),
        ("  lockstep over the pty as a share of it", f"{r['pty_share_of_ceiling'] * 100:.0f} %"),
        ("compute ceiling: ticks/s of simulator step + firmware tick alone", r["compute_ticks_per_s"]),
        ("  lockstep in process as a share of it", f"{r['inprocess_share_of_compute'] * 100:.0f} %"),
    ]


def _sweep_ceiling_rows(r: dict[str, Any]) -> list[tuple[str, Any]]:
    """The sweep's compute ceiling and its share of it (absent from a bench JSON made before them)."""
    if "sweep_ceiling_runs_per_min" not in r:
        return []
    return [
        (f"  compute ceiling of those runs ({r['sweep_ticks_per_run']:,} ticks each), runs/min",
         r["sweep_ceiling_runs_per_min"]),
        ("  the sweep as a share of it", f"{r['sweep_share_of_ceiling'] * 100:.0f} %"),
    ]


def _command_rows(r: dict[str, Any]) -> list[tuple[str, Any]]:
    """The run as a user waits for it, beside ``run_wall_s`` (absent from a bench JSON
    made before it).  ``run_wall_s`` times the run inside the bench's own process, with
    no Python start-up and, after the first run, the teacher's laps cached; this is the
    command in a process of its own, all of it paid."""
    if "run_command_wall_s" not in r:
        return []
    return [("  as `djsm run --no-log --quiet`, a process of its own", r["run_command_wall_s"])]


def format_bench(r: dict[str, Any]) -> str:
    rows = [
        ("lockstep ticks/s over a pty (firmware process)", r["ticks_per_s_pty"]),
        ("lockstep ticks/s in process (same bytes)", r["ticks_per_s_inprocess"]),
        *_native_rows(r),
        ("lockstep ticks/s in process, session log attached", r["ticks_per_s_inprocess_logged"]),
        ("session log, bytes per control tick", r["log_bytes_per_tick"]),
        ("firmware tick p50 / p99 / max, us", f"{r['firmware_tick_p50_us']} / {r['firmware_tick_p99_us']} / {r['firmware_tick_max_us']}"),
        ("simulator step (physics + sensors), us", r["sim_step_us"]),
        *_ceiling_rows(r),
        ("encode / decode SENSORS, us", f"{r['encode_sensors_us']} / {r['decode_sensors_us']}"),
        ("encode / decode DRIVE, us", f"{r['encode_drive_us']} / {r['decode_drive_us']}"),
        (f"one default djsm run, wall s (median of {RUN_REPEATS})", r["run_wall_s"]),
        *_command_rows(r),
        *_sweep_rows(r),
        *_sweep_ceiling_rows(r),
        ("bytes per control tick (both directions)", r["bytes_per_tick"]),
        *([(f"reference: {REFERENCE_ADDS:,} Python additions, ms (at start / at end)",
            " / ".join(str(v) for v in r["reference_loop_ms"]))] if "reference_loop_ms" in r else []),
        ("link utilisation at 115200 baud, 100 Hz (busier direction)", f"{r['link_utilisation_115200'] * 100:.1f} %"),
    ]
    if "avr_tick_p99_us" in r:
        rows.append(("AVR control tick p50 / p99 / max at 16 MHz, us (simavr cycles)",
                     f"{r['avr_tick_p50_us']} / {r['avr_tick_p99_us']} / {r['avr_tick_max_us']}"))
        rows.append(("  of which the CPU ran (no wait for the TX ring), us",
                     f"{r['avr_tick_busy_p50_us']} / {r['avr_tick_busy_p99_us']} / {r['avr_tick_busy_max_us']}"))
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    lines.append("hypothesis update (one example into P(+) holding n-1):")
    for row in r["closure_cost"]:
        lines.append(f"  n={row['examples']:<3} hypotheses={row['hypotheses']:<4} {row['us']} us")
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True)
class Target:
    """One speed goal of the project: ``key`` of the JSON must be at least / below ``bound``."""

    what: str
    key: str
    bound: float
    at_least: bool
    unit: str = ""
    #: Shown as value * scale (a fraction as a percentage).
    scale: float = 1.0
    #: Decimals shown: enough that a figure just past its bound does not read as the bound.
    decimals: int = 1

    def met(self, r: dict[str, Any]) -> bool:
        value = float(r[self.key])
        return value >= self.bound if self.at_least else value <= self.bound


#: The goals the figures are held against.
TARGETS = (
    Target("lockstep ticks/s over a pty", "ticks_per_s_pty", 5000, True),
    Target("firmware tick p99", "firmware_tick_p99_us", 1000, False, " us"),
    Target("one default djsm run over the pty", "run_wall_s", 2.0, False, " s", decimals=2),
    Target(f"djsm sweep --jobs {SWEEP_JOBS}, runs/min", "sweep_runs_per_min", 100, True),
    Target("link utilisation at 115200 baud, 100 Hz", "link_utilisation_115200", 0.35, False, " %", 100.0),
    Target("AVR worst control tick at 16 MHz (CPU)", "avr_tick_busy_max_us", 2000, False, " us"),
)


def _shown(target: Target, value: float) -> str:
    return f"{value * target.scale:,.{target.decimals}f}{target.unit}"


def readme_speed(r: dict[str, Any]) -> str:
    """The README's speed block: the machine, the table of ``format_bench`` and the goals."""
    m = r.get("machine", {})
    lines = [
        f"Measured with `djsm bench --json docs/bench.json --readme README.md` on {m.get('cores')} cores of "
        f"{m.get('cpu')}, Python {m.get('python')}, {m.get('system')}; the table is the command's output:",
        "",
        "```",
        format_bench(r),
        "```",
        "",
        "| goal | bound | measured | met |",
        "|---|---|---|---|",
    ]
    for t in TARGETS:
        if t.key not in r:
            continue  # a figure this machine could not measure (the AVR build)
        bound = ("at least " if t.at_least else "at most ") + _shown(t, t.bound)
        lines.append(f"| {t.what} | {bound} | {_shown(t, float(r[t.key]))} | {'yes' if t.met(r) else '**no**'} |")
    slower = 1 - r["ticks_per_s_inprocess_logged"] / r["ticks_per_s_inprocess"]
    lines += ["", f"Over the pty the lockstep loop runs {r['ticks_per_s_pty'] / CONTROL_HZ:.0f} times faster than the "
              f"robot's real {CONTROL_HZ} Hz. A session log attached slows the in-process loop by {slower * 100:.0f}% and takes "
              f"{r['log_bytes_per_tick']:.0f} bytes per control tick."]
    if "sweep_ceiling_runs_per_min" in r:
        lines[-1] += (f" A run of the timed sweep is {r['sweep_ticks_per_run']:,} control ticks; with the link and the "
                      f"host costing nothing, {SWEEP_JOBS} cores running the simulator's step and the sweep's "
                      f"firmware's tick alone would make {r['sweep_ceiling_runs_per_min']:.0f} such runs a minute, and "
                      f"the sweep makes {r['sweep_share_of_ceiling'] * 100:.0f}% of that.")
    if "sweep_runs_per_min_model" in r:
        lines[-1] += (f" The sweep runs the C firmware compiled for this machine in each worker (`djsm sweep "
                      f"--firmware auto`); the same runs on the model, which come out the same, make "
                      f"{r['sweep_runs_per_min_model']:.0f} a minute.")
    return "\n".join(lines)
