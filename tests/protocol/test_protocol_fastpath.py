"""The fast paths agree with the declarations they are derived from."""

from __future__ import annotations

import dataclasses

from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import catalogue, decode_payload, encode_payload
from protocol.crc import crc16, crc16_table_driven


@settings(max_examples=300, derandomize=True, database=None)
@given(st.binary(max_size=300), st.integers(0, 0xFFFF))
def test_crc16_c_implementation_equals_the_table(data: bytes, init: int) -> None:
    assert crc16(data, init) == crc16_table_driven(data, init)


def test_every_fixed_size_message_has_a_struct_path_equal_to_construct() -> None:
    fixed = {t: cls for t, cls in catalogue().items() if cls._FIXED is not None}  # type: ignore[attr-defined]
    # The per-tick messages must take the fast path.
    assert {0x10, 0x90, 0x11, 0xE0, 0xE1, 0x91, 0x93} <= fixed.keys()
    for t, cls in fixed.items():
        _, counts = cls._FIXED  # type: ignore[attr-defined]
        enums = {"reason", "code", "mode", "action", "source", "table", "kind", "sign"}
        for base in (1, 50):  # both in range for every field of every fixed message
            values = {
                f.name: (1 if f.name in enums else base) if n == 1 else tuple(base + i for i in range(n))
                for f, n in zip(dataclasses.fields(cls), counts)
            }
            msg = cls(**values)
            by_construct = cls.STRUCT.build({k: list(v) if isinstance(v, tuple) else v for k, v in values.items()})
            assert encode_payload(msg) == by_construct, cls.__name__
            assert decode_payload(t, by_construct) == msg, cls.__name__
