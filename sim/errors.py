"""The one exception tree of the sim package.

Everything :mod:`sim` raises on purpose derives from :class:`SimError`, so a caller that
only wants "did the simulation refuse this?" catches one class.  Errors caused by
another exception (a file that cannot be read, bad JSON) are raised ``from`` it.
"""

from __future__ import annotations


class SimError(Exception):
    """Base of every error raised by :mod:`sim`."""


class TrackError(SimError):
    """A track name, file or value is invalid; the message names the key and value."""


class ConfigError(SimError):
    """A setting (a :class:`sim.config.WorldConfig` value, a seed, a teacher option) is invalid."""


class PoseError(SimError):
    """A pose is malformed or would put the robot's chassis outside the field."""


class DriveError(SimError):
    """A drive command is not a pair of integer PWM values."""


class EvaluationError(SimError):
    """An evaluation could not be run (bad move table, teacher never finished)."""
