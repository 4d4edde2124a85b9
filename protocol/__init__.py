"""Wire protocol version 1 of the DJSM line robot: pure code, no I/O.

Framing (COBS + CRC-16), the push decoder, the message catalogue, NACK codes, the
config image, target expressions and the DJSM word format.  Imported by both the
firmware model and the host; imports neither.
"""

from .config_image import IMAGE_SIZE, ConfigImage, FirmwareConfig
from .crc import crc16, crc32
from .decoder import DecoderStats, FrameDecoder
from .enums import (
    MOVES,
    Action,
    ConflictPolicy,
    EventKind,
    FlashStatus,
    HomeReason,
    KbTable,
    Mode,
    MsgType,
    NackCode,
    Sign,
    Source,
    enum_name,
)
from .features import FEATURES, FeatureBit, check_features, feature_bits, feature_names
from .errors import ConfigImageError, FrameError, MessageError, ProtocolError, TargetExpressionError
from .frame import Frame, build_body, encode_frame, encode_message, parse_body
from .messages import (
    Ack,
    CfgBegin,
    CfgBytes,
    CfgCommit,
    CfgData,
    CfgRead,
    Drive,
    Event,
    Hello,
    HelloReq,
    Home,
    Homed,
    KbClear,
    KbItems,
    KbRead,
    KbSave,
    KbWrite,
    Message,
    Nack,
    Ping,
    Pong,
    Sensors,
    SetMode,
    StatusReq,
    Teach,
    Telemetry,
    catalogue,
    decode_payload,
    encode_payload,
    message_class,
)
from .target import compile_target, normalise, truth

__all__ = [name for name in dir() if not name.startswith("_")]
