"""``quick_init``: the per-tick records' quicker ``__init__`` is the dataclass's in all
that shows (signature, keywords, defaults, equality, hash, repr, frozenness)."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from protocol import Drive, Sensors
from protocol.frame import Frame
from protocol.messages import _CATALOGUE
from protocol.records import quick_init


def _pair() -> tuple[type, type]:
    """The same declaration twice: with the dataclass's own ``__init__`` and quick."""

    def declare() -> type:
        @dataclasses.dataclass(frozen=True, slots=True)
        class Rec:
            a: int
            b: bytes
            c: int = 7

        return Rec

    return declare(), quick_init(declare())


def test_every_registered_message_and_the_frame_write_their_slots_directly() -> None:
    # The generated __init__ has no dataclass machinery in it: the names it calls are
    # the slot setters, one per field.
    for cls in [Frame, *_CATALOGUE.values()]:
        code = cls.__init__.__code__
        fields = dataclasses.fields(cls)
        assert [n for n in code.co_names if n.startswith("_set")] == [f"_set{i}" for i in range(len(fields))], cls
        assert "object" not in code.co_names, cls


def test_the_signature_keywords_and_defaults_are_the_dataclass_s() -> None:
    plain, quick = _pair()
    assert inspect.signature(quick.__init__) == inspect.signature(plain.__init__)
    assert quick.__init__.__qualname__ == plain.__init__.__qualname__
    for args, kwargs in [((1, b"x"), {}), ((1, b"x", 3), {}), ((), {"b": b"y", "a": 2}), ((4,), {"b": b"", "c": 0})]:
        p, q = plain(*args, **kwargs), quick(*args, **kwargs)
        assert (q.a, q.b, q.c) == (p.a, p.b, p.c)
        assert repr(q).split("(", 1)[1] == repr(p).split("(", 1)[1]
        assert hash(q) == hash(p)
    with pytest.raises(TypeError):
        quick()  # a missing field is refused as the dataclass refuses it
    with pytest.raises(TypeError):
        quick(1, b"x", 3, 4)
    with pytest.raises(TypeError):
        quick(1, b"x", d=3)


def test_a_quick_record_stays_frozen_and_equal_to_itself() -> None:
    drive = Drive(t_ms=5, action=1, pwm_left=200, pwm_right=200, source=1)
    assert drive == Drive(5, 1, 200, 200, 1) and drive != Drive(5, 1, 200, 200, 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        drive.t_ms = 6  # type: ignore[misc]
    assert dataclasses.replace(drive, source=2).source == 2
    assert Sensors(1, (1, 2, 3, 4)).adc == (1, 2, 3, 4)


def test_classes_whose_init_does_more_keep_it() -> None:
    @dataclasses.dataclass(frozen=True, slots=True)
    class Checked:
        a: int

        def __post_init__(self) -> None:
            if self.a < 0:
                raise ValueError("negative")

    @dataclasses.dataclass(frozen=True, slots=True)
    class Listed:
        a: list[int] = dataclasses.field(default_factory=list)

    @dataclasses.dataclass(frozen=True)
    class Unslotted:
        a: int

    for cls in (Checked, Listed, Unslotted):
        own = cls.__init__
        assert quick_init(cls).__init__ is own
    with pytest.raises(ValueError):
        Checked(-1)
