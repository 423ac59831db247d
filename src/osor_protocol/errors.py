"""Exceptions of the protocol codec; messages carry the offending values."""


class ProtocolError(ValueError):
    """Base class: bytes that do not form a valid protocol v1 message."""


class FramingError(ProtocolError):
    """A frame that fails COBS decoding, is too short, or too long."""


class CrcError(ProtocolError):
    """A frame whose CRC-16 does not match its contents."""


class MessageError(ProtocolError):
    """A well-framed message with an unknown type or a payload of the wrong length or range."""
