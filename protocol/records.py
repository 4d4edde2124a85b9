"""A quicker ``__init__`` for the frozen, slotted dataclasses made on every control tick.

A frozen dataclass's own ``__init__`` sets each field through
``object.__setattr__(self, name, value)``, a lookup by name per field, because its
``__setattr__`` refuses assignment.  A slotted class has a descriptor per field that
writes the slot directly; calling it skips the frozen guard just as
``object.__setattr__`` does, at about half the cost.  Each ``Frame`` and each message of
the tick (SENSORS, DRIVE) is made once per tick on both ends of the link, so this is
worth having.  Nothing else changes: the signature (names, order, defaults), equality,
hash, repr and frozenness are the dataclass's.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

T = TypeVar("T")


def _simple(cls: type) -> bool:
    """Only a plain field list gets the quick path: anything whose ``__init__`` does
    more than set fields keeps the dataclass's own."""
    if not dataclasses.is_dataclass(cls) or "__slots__" not in vars(cls) or hasattr(cls, "__post_init__"):
        return False
    return all(f.init and not f.kw_only and f.default_factory is dataclasses.MISSING
               for f in dataclasses.fields(cls))


def _slot(cls: type, name: str) -> Any:
    for klass in cls.__mro__:
        if name in vars(klass):
            return vars(klass)[name]
    raise TypeError(f"{cls.__qualname__} has no slot {name!r}")


def quick_init(cls: type[T]) -> type[T]:
    """Give the frozen slotted dataclass ``cls`` an ``__init__`` that writes its slots
    through their descriptors; any other class is returned as it is."""
    if not _simple(cls):
        return cls
    fields = dataclasses.fields(cls)
    env: dict[str, Any] = {}
    params, lines = [], []
    for i, f in enumerate(fields):
        env[f"_set{i}"] = _slot(cls, f.name).__set__
        if f.default is dataclasses.MISSING:
            params.append(f.name)
        else:
            env[f"_default{i}"] = f.default
            params.append(f"{f.name}=_default{i}")
        lines.append(f"    _set{i}(self, {f.name})")
    # Generated source, as dataclasses itself makes its __init__: the one way to keep the
    # exact signature (keywords, defaults) without a *args layer that costs what it saves.
    source = f"def __init__(self{''.join(', ' + p for p in params)}):\n" + ("\n".join(lines) or "    pass") + "\n"
    namespace: dict[str, Any] = {}
    exec(source, env, namespace)  # noqa: S102 (built from field names only)
    init = namespace["__init__"]
    own = cls.__init__
    init.__qualname__ = own.__qualname__
    init.__module__ = own.__module__
    init.__annotations__ = dict(own.__annotations__)
    init.__doc__ = own.__doc__
    setattr(cls, "__init__", init)
    return cls
