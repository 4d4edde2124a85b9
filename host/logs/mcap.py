"""Export a session log to MCAP, so robotics tools (Foxglove and others) can open it.

Every message is JSON with a JSON Schema (``jsonschema``), one channel per frame type
and direction, per event kind, and for the robot's pose; the mapping is documented in
``docs/logging.md``.  The export reads the finished JSON Lines log, so a session pays
nothing for it while it runs.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import math
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from protocol import catalogue

from host.errors import LogError
from host.logs.reader import LogData, read_log

PROFILE = ""  # no ROS profile: plain JSON messages
LIBRARY = "djsm"
POSE_SCHEMA = "foxglove.PoseInFrame"
FRAME_ID = "track"

_BAD_FRAME_SCHEMA = {
    "type": "object",
    "title": "a frame that checked its CRC but did not decode as its type",
    "properties": {"seq": {"type": "integer"}, "n": {"type": "integer"}, "code": {"type": "integer"},
                   "payload": {"type": "string", "description": "hex"}},
}
_EVENT_SCHEMA = {
    "type": "object",
    "title": "a djsm session event (docs/logging.md)",
    "properties": {"event": {"type": "string"}},
    "additionalProperties": True,
}
_STATE_SCHEMA = {
    "type": "object",
    "title": "the robot as the simulator knows it",
    "properties": {k: {"type": t} for k, t in (
        ("phase", "string"), ("start", "integer"), ("robot_ms", "integer"), ("x", "number"), ("y", "number"),
        ("theta", "number"), ("laps", "number"), ("cross_m", "number"), ("home", "boolean"))},
}
_VECTOR = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_POSE_IN_FRAME_SCHEMA = {
    "type": "object",
    "title": POSE_SCHEMA,
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "frame_id": {"type": "string"},
        "pose": {"type": "object", "properties": {
            "position": _VECTOR,
            "orientation": {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}},
        }},
    },
}


def _field_schema(annotation: Any) -> dict[str, Any]:
    text = str(annotation)
    if text.startswith("tuple"):
        return {"type": "array", "items": {"type": "integer"}}
    if text == "bytes":
        return {"type": "string", "description": "hex"}
    return {"type": "integer"}


def message_schema(type_name: str) -> dict[str, Any]:
    """JSON Schema of the frame records of one message type: seq, wire size and its fields."""
    props: dict[str, Any] = {"seq": {"type": "integer"}, "n": {"type": "integer", "description": "bytes on the wire"}}
    for cls in catalogue().values():
        if cls.TYPE.name == type_name:
            for f in dataclasses.fields(cls):  # type: ignore[arg-type]
                props[f.name] = _field_schema(f.type)
            break
    return {"type": "object", "title": f"djsm {type_name} frame (docs/protocol.md)", "properties": props}


class _Channels:
    """Schemas and channels registered on first use."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}

    def get(self, topic: str, schema_name: str, schema: dict[str, Any]) -> int:
        channel = self.channels.get(topic)
        if channel is None:
            sid = self.schemas.get(schema_name)
            if sid is None:
                sid = self.writer.register_schema(name=schema_name, encoding="jsonschema",
                                                  data=json.dumps(schema).encode())
                self.schemas[schema_name] = sid
            channel = self.writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            self.channels[topic] = channel
        return channel


def _strings(record: dict[str, Any]) -> dict[str, str]:
    return {k: v if isinstance(v, str) else json.dumps(v) for k, v in record.items() if k != "rec"}


def write_mcap(data: LogData, path: str | Path) -> dict[str, int]:
    """Write ``data`` as MCAP to ``path``; messages written per topic."""
    try:
        started = dt.datetime.fromisoformat(data.header["started_utc"])
    except (KeyError, ValueError) as exc:
        raise LogError(f"{data.path} has no valid started_utc in its header") from exc
    t0_ns = int(started.timestamp() * 1e9)
    counts: dict[str, int] = {}
    try:
        fh = open(path, "wb")
    except OSError as exc:
        raise LogError(f"cannot write the MCAP file {path}: {exc.strerror or exc}") from exc
    with fh:
        writer = Writer(fh, compression=CompressionType.LZ4)
        writer.start(profile=PROFILE, library=LIBRARY)
        channels = _Channels(writer)
        for seq, r in enumerate(data.records):
            kind = r["rec"]
            ns = t0_ns + round(r["t"] * 1e9)
            if kind == "frame":
                if r.get("bad"):
                    topic = f"/link/{r['dir']}/bad"
                    cid = channels.get(topic, "djsm.BadFrame", _BAD_FRAME_SCHEMA)
                    body: dict[str, Any] = {k: r[k] for k in ("seq", "n", "code", "payload")}
                else:
                    topic = f"/link/{r['dir']}/{r['type']}"
                    cid = channels.get(topic, f"djsm.{r['type']}", message_schema(r["type"]))
                    body = {"seq": r["seq"], "n": r["n"], **r["fields"]}
                messages = [(topic, cid, body)]
            elif kind == "event":
                topic = f"/events/{r['event']}"
                cid = channels.get(topic, "djsm.Event", _EVENT_SCHEMA)
                messages = [(topic, cid, {k: v for k, v in r.items() if k not in ("rec", "t")})]
            elif kind == "pose":
                half = r["theta"] / 2
                pose = {
                    "timestamp": {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000},
                    "frame_id": FRAME_ID,
                    "pose": {"position": {"x": r["x"], "y": r["y"], "z": 0.0},
                             "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)}},
                }
                state = {k: v for k, v in r.items() if k not in ("rec", "t")}
                messages = [("/robot/pose", channels.get("/robot/pose", POSE_SCHEMA, _POSE_IN_FRAME_SCHEMA), pose),
                            ("/robot/state", channels.get("/robot/state", "djsm.RobotState", _STATE_SCHEMA), state)]
            else:  # header and meta go in as metadata records
                writer.add_metadata(f"djsm.{kind}", _strings(r))
                continue
            for topic, cid, body in messages:
                writer.add_message(channel_id=cid, log_time=ns, publish_time=ns, sequence=seq,
                                   data=json.dumps(body, separators=(",", ":")).encode())
                counts[topic] = counts.get(topic, 0) + 1
        writer.finish()
    return counts


def export_mcap(log_path: str | Path, mcap_path: str | Path) -> dict[str, int]:
    """Read the log at ``log_path`` and write it as MCAP to ``mcap_path``."""
    return write_mcap(read_log(log_path), mcap_path)
