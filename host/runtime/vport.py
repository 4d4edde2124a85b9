"""The serial line of ``djsm vport`` as pure logic: a UART's timing and its faults.

:class:`LineModel` is one direction of a line.  It decides which bytes arrive (bits
flipped at a bit error rate, bytes lost, bursts of noise added) and, when it has a
baud rate, the moment each byte has finished arriving, as a UART at that rate with
8N1 framing (10 bit times a byte) would deliver it.  :class:`Channel` holds one
direction's bytes until their moment.  Nothing here does I/O: the relay between two
ptys (:mod:`host.runtime.transports.pty_pair`) feeds these classes, so the fault model can be
tested byte for byte without a pty.

Each kind of fault draws from its own seeded random stream, indexed by the position
of the byte (or bit) in its direction's stream: the same bytes meet the same faults
however the operating system happens to chunk them.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import random
from typing import Any

from protocol.limits import BITS_PER_BYTE_8N1

from host.errors import UsageError

#: Longest burst of noise ``--garbage`` injects, bytes (each burst is 1..this long).
BURST_MAX = 16
#: Bytes due within this much of now leave together: one wake-up per few bytes, not per byte.
RELEASE_QUANTUM_S = 0.0005
#: Utilisation is also reported for the busiest window of this length.
WINDOW_S = 1.0

_NEVER = math.inf


def _gap(rng: random.Random, p: float) -> float:
    """Trials before the next success of a Bernoulli(p) process (geometric, 0-based)."""
    if p <= 0.0:
        return _NEVER
    if p >= 1.0:
        return 0
    # 1 - random() lies in (0, 1], so the logarithm is finite.
    return math.floor(math.log(1.0 - rng.random()) / math.log1p(-p))


def _rate(name: str, value: float) -> float:
    if not 0.0 <= value <= 1.0 or math.isnan(value):
        raise UsageError(f"--{name} {value:g}: a probability, 0..1")
    return float(value)


@dataclasses.dataclass
class LineStats:
    """What one direction of the line did."""

    bytes_in: int = 0  # bytes handed to the line by the sender
    bytes_out: int = 0  # bytes delivered to the receiver, noise included
    bits_flipped: int = 0
    bytes_flipped: int = 0  # delivered bytes with at least one bit flipped
    bytes_dropped: int = 0
    bursts: int = 0  # bursts of noise injected
    garbage_bytes: int = 0  # bytes of noise injected
    overflow_bytes: int = 0  # bytes lost because the receiver read nothing for too long
    busy_s: float = 0.0  # time the line was sending (paced lines only)
    first_s: float | None = None  # when the first byte started, clock seconds
    last_s: float | None = None  # when the last byte had arrived
    windows: dict[int, float] = dataclasses.field(default_factory=dict)  # busy seconds per WINDOW_S

    def utilisation(self) -> float:
        """Busy time over the time from the first byte to the last (0 when unpaced)."""
        if self.first_s is None or self.last_s is None or self.last_s <= self.first_s:
            return 0.0
        return self.busy_s / (self.last_s - self.first_s)

    def peak_utilisation(self) -> float:
        """Busy time of the busiest WINDOW_S, over WINDOW_S."""
        return max(self.windows.values(), default=0.0) / WINDOW_S

    def as_json(self) -> dict[str, Any]:
        data = {k: v for k, v in dataclasses.asdict(self).items() if k not in ("windows", "first_s", "last_s")}
        data["busy_s"] = round(self.busy_s, 6)
        data["utilisation"] = round(self.utilisation(), 6)
        data["peak_utilisation"] = round(self.peak_utilisation(), 6)
        return data


class LineModel:
    """One direction of a serial line: its faults and, with a baud rate, its timing.

    ``ber`` flips each data bit with that probability (start and stop bits are left
    alone: a broken one is a lost byte, which is ``drop``); ``drop`` loses each byte
    with that probability; ``garbage`` starts, before each byte, a burst of 1..16
    random bytes with that probability.  Lost bytes and noise take line time like
    any other byte.  ``seed`` and ``stream`` name the random streams, so the two
    directions of one line draw different faults from one seed.
    """

    def __init__(self, baud: int = 0, ber: float = 0.0, drop: float = 0.0, garbage: float = 0.0,
                 seed: int = 0, stream: str = "", burst_max: int = BURST_MAX) -> None:
        if baud < 0:
            raise UsageError(f"--baud {baud}: a positive rate in bit/s, or 0 for an unpaced line")
        self.baud = baud
        self.ber = _rate("ber", ber)
        self.drop = _rate("drop", drop)
        self.garbage = _rate("garbage", garbage)
        self.burst_max = max(1, burst_max)
        self.byte_time = BITS_PER_BYTE_8N1 / baud if baud else 0.0
        self.stats = LineStats()
        rng = {kind: random.Random(f"djsm-vport/{seed}/{stream}/{kind}") for kind in ("flip", "drop", "burst", "noise")}
        self._flip_rng, self._drop_rng, self._burst_rng, self._noise_rng = (
            rng["flip"], rng["drop"], rng["burst"], rng["noise"])
        self._pos = 0  # bytes of the sender's stream seen so far
        self._next_flip = _gap(self._flip_rng, self.ber)  # index of the next bit to flip
        self._next_drop = _gap(self._drop_rng, self.drop)  # index of the next byte to lose
        self._next_burst = _gap(self._burst_rng, self.garbage)  # a burst goes before this byte
        self._free_at = -math.inf  # when the line has sent everything handed to it

    @property
    def paced(self) -> bool:
        return self.baud > 0

    @property
    def faulty(self) -> bool:
        return bool(self.ber or self.drop or self.garbage)

    def transmit(self, data: bytes, now: float) -> tuple[bytes, list[float]]:
        """The bytes that arrive for ``data`` handed to the line at ``now``, and for a
        paced line the time each of them has arrived (empty list when unpaced)."""
        stats = self.stats
        stats.bytes_in += len(data)
        if not data:
            return b"", []
        if not self.faulty:
            out = bytes(data)
            self._pos += len(data)
            due = self._schedule_run(len(out), now) if self.paced else []
            stats.bytes_out += len(out)
            return out, due
        out = bytearray()
        slots: list[bool] = []  # per line slot: True = a byte delivered, False = a byte lost
        for b in data:
            pos = self._pos
            if pos >= self._next_burst:
                n = 1 + self._noise_rng.randrange(self.burst_max)
                out += bytes(self._noise_rng.randrange(256) for _ in range(n))
                slots += [True] * n
                stats.bursts += 1
                stats.garbage_bytes += n
                self._next_burst = pos + 1 + _gap(self._burst_rng, self.garbage)
            v = b
            flips = 0
            end_bit = 8 * (pos + 1)
            while self._next_flip < end_bit:
                v ^= 1 << int(self._next_flip - 8 * pos)
                flips += 1
                self._next_flip += 1 + _gap(self._flip_rng, self.ber)
            if pos >= self._next_drop:
                stats.bytes_dropped += 1
                slots.append(False)
                self._next_drop = pos + 1 + _gap(self._drop_rng, self.drop)
            else:
                out.append(v)
                slots.append(True)
                if flips:
                    stats.bits_flipped += flips
                    stats.bytes_flipped += 1
            self._pos = pos + 1
        stats.bytes_out += len(out)
        if not self.paced:
            return bytes(out), []
        start = self._start(now, len(slots))
        bt = self.byte_time
        due = [start + (i + 1) * bt for i, delivered in enumerate(slots) if delivered]
        return bytes(out), due

    def _schedule_run(self, n: int, now: float) -> list[float]:
        start = self._start(now, n)
        bt = self.byte_time
        return [start + (i + 1) * bt for i in range(n)]

    def _start(self, now: float, slots: int) -> float:
        """Book ``slots`` byte times on the line from ``now`` (after what is queued);
        return when the first of them starts."""
        start = max(now, self._free_at)
        end = start + slots * self.byte_time
        self._free_at = end
        stats = self.stats
        stats.busy_s += end - start
        if stats.first_s is None:
            stats.first_s = start
        stats.last_s = end
        self._book_windows(start, end)
        return start

    def _book_windows(self, start: float, end: float) -> None:
        windows = self.stats.windows
        origin = self.stats.first_s or 0.0
        t = start
        while t < end:
            index = int((t - origin) // WINDOW_S)
            edge = origin + (index + 1) * WINDOW_S
            step = min(end, edge) - t
            windows[index] = windows.get(index, 0.0) + step
            t += step
            if step <= 0:  # float rounding at a window edge
                break


class Channel:
    """One direction of the relay: bytes go in through a LineModel and come out when due."""

    def __init__(self, line: LineModel, quantum: float = RELEASE_QUANTUM_S) -> None:
        self.line = line
        self.quantum = quantum
        self._data = bytearray()
        self._due: list[float] = []
        self._head = 0

    @property
    def stats(self) -> LineStats:
        return self.line.stats

    def push(self, data: bytes, now: float) -> None:
        out, due = self.line.transmit(data, now)
        self._data += out
        if self.line.paced:
            self._due += due
        else:
            self._due += [now] * len(out)

    def next_due(self) -> float | None:
        """When the next held byte may leave, or None when nothing is held."""
        return self._due[self._head] if self._head < len(self._due) else None

    def pending(self) -> int:
        return len(self._due) - self._head

    def take(self, now: float) -> bytes:
        """Every held byte whose time has come (within the release quantum)."""
        head = self._head
        end = bisect.bisect_right(self._due, now + self.quantum, lo=head)
        if end == head:
            return b""
        out = bytes(self._data[head:end])
        self._head = end
        if end > 4096 and end * 2 > len(self._due):
            # Drop what has left, so a long session holds only what is in flight.
            del self._data[:end]
            del self._due[:end]
            self._head = 0
        return out


def describe(name: str, stats: LineStats, baud: int) -> str:
    """One line of the report ``djsm vport`` prints when stopped."""
    faults = [f"{stats.bits_flipped} bits flipped in {stats.bytes_flipped} bytes",
              f"{stats.bytes_dropped} bytes dropped",
              f"{stats.bursts} bursts of noise ({stats.garbage_bytes} bytes)"]
    if stats.overflow_bytes:
        faults.append(f"{stats.overflow_bytes} bytes lost unread")
    text = f"{name}: {stats.bytes_in} bytes in, {stats.bytes_out} out; {', '.join(faults)}"
    if baud:
        text += (f"; line busy {100 * stats.utilisation():.1f} % from first byte to last, "
                 f"{100 * stats.peak_utilisation():.1f} % in the busiest second, at {baud} baud")
    return text
