"""The serial HIL protocol (docs/serial_protocol.md): messages, frames, the frame reader and
the configuration hash, implemented from the same specification as the firmware's
``include/crane_servo/wire/``."""

from ...types.config_hash import config_bytes, config_hash
from .protocol import (
    MAX_ENCODED_FRAME,
    MAX_PAYLOAD,
    MAX_RAW_FRAME,
    PROTOCOL_VERSION,
    Ack,
    Command,
    Frame,
    FrameReader,
    HelloReply,
    HelloRequest,
    Measurement,
    Message,
    MsgType,
    ReaderStats,
    Reset,
    StartMove,
    Telemetry,
    TelemetryRequest,
    decode_raw,
    encode_frame,
    encode_raw,
)

__all__ = [
    "MAX_ENCODED_FRAME", "MAX_PAYLOAD", "MAX_RAW_FRAME", "PROTOCOL_VERSION", "Ack", "Command",
    "Frame", "FrameReader", "HelloReply", "HelloRequest", "Measurement", "Message", "MsgType",
    "ReaderStats", "Reset", "StartMove", "Telemetry", "TelemetryRequest", "config_bytes",
    "config_hash", "decode_raw", "encode_frame", "encode_raw",
]
