"""``djsm view``: watch the built-in teacher drive a track in a live window of the pymunk world."""

from __future__ import annotations

import argparse
import time

from sim import EdgeFollower, LineWorld, evaluation_starts

from host.errors import UsageError
from host.lab.experiment import DEFAULT_TRACK, RunSpec, move_pwm

NAME = "view"
HELP = "watch the built-in teacher drive a track in a live window (needs pygame)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--track", default=DEFAULT_TRACK,
                   help=f"built-in track or a track JSON file (default {DEFAULT_TRACK})")
    p.add_argument("--seed", type=int, default=1, help="seed of the sensor noise")
    p.add_argument("--seconds", type=float, default=60.0, help="robot time to show, s (default %(default)s)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="robot seconds per second of wall time; 0 = as fast as possible (default 1)")


def main(args: argparse.Namespace) -> int:
    if args.speed < 0 or args.seconds <= 0:
        raise UsageError("--seconds must be above 0 and --speed 0 or more")
    from host.ui.view import WorldView, check_display  # pygame is optional: load it only here

    check_display()
    spec = RunSpec(track=args.track, seed=args.seed)
    track = spec.load_track()
    pwm = move_pwm(spec.firmware_config())

    world = LineWorld(track)
    teacher = EdgeFollower()
    obs = world.reset(seed=args.seed, pose=evaluation_starts(track)[0])
    wall0 = time.monotonic()
    with WorldView(track, title=f"djsm view: {track.name}") as view:
        while obs.t_ms < args.seconds * 1000 and not view.closed:
            obs = world.step(*pwm[teacher(obs.adc)])
            if args.speed > 0:
                lag = obs.t_ms / 1000 / args.speed - (time.monotonic() - wall0)
                if lag > 0:
                    time.sleep(lag)
            view.update(world, "teacher")
    print(f"{obs.t_ms / 1000:.1f} s of robot time, {obs.progress_m / track.length:+.2f} laps")
    return 0
