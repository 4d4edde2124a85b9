"""The physical world of the line robot: track, pymunk robot, line sensors, evaluation.

No I/O and no knowledge of the serial link: ``host`` reads the sensor readings from a
:class:`LineWorld` and steps it with the PWM the firmware answers.  Deterministic for a
seed.  The names below are the package's public API.
"""

from sim.config import WorldConfig
from sim.errors import ConfigError, DriveError, EvaluationError, PoseError, SimError, TrackError
from sim.evaluation import (
    StartJudge,
    StartResult,
    evaluation_starts,
    run_evaluation,
    run_start,
    teacher_two_lap_seconds,
)
from sim.progress import ProgressTracker
from sim.sensors import SensorHysteresis
from sim.teacher import MOVES, EdgeFollower, teacher_controller
from sim.track import BUILTIN_TRACKS, DEFAULT_TRACK, Track, load_track
from sim.world import LineWorld, Observation

__all__ = [
    "BUILTIN_TRACKS",
    "DEFAULT_TRACK",
    "MOVES",
    "ConfigError",
    "DriveError",
    "EdgeFollower",
    "EvaluationError",
    "LineWorld",
    "Observation",
    "PoseError",
    "ProgressTracker",
    "SensorHysteresis",
    "SimError",
    "StartJudge",
    "StartResult",
    "Track",
    "TrackError",
    "WorldConfig",
    "evaluation_starts",
    "load_track",
    "run_evaluation",
    "run_start",
    "teacher_controller",
    "teacher_two_lap_seconds",
]
