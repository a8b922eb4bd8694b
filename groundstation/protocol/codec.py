"""Encoding and validating decoding of protocol messages.

``decode`` is the only way a process turns bytes from the network into a message,
and it never lets a malformed payload escape as anything but ``DecodeError``,
whose ``failure`` says why (oversized, malformed JSON, invalid field, wrong
type), so receivers can count rejections by reason and log one line each.
"""

import enum
from typing import Any, TypeVar

import msgspec

from groundstation.protocol import messages

MAX_PAYLOAD_BYTES = 256 * 1024
"""Larger payloads are rejected before parsing; a 100-vehicle Plan is ~60 kB."""

T = TypeVar("T", bound=msgspec.Struct)


class DecodeFailure(enum.StrEnum):
    OVERSIZED = "oversized"
    MALFORMED = "malformed"
    """Not JSON, or JSON of the wrong shape (not an object, wrong tag)."""
    INVALID = "invalid"
    """A field is missing, of the wrong type, non-finite or out of range."""


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type."""

    def __init__(self, failure: DecodeFailure, detail: str) -> None:
        super().__init__(f"{failure.value}: {detail}")
        self.failure = failure
        self.detail = detail


_encoder = msgspec.json.Encoder()
_decoders: dict[type[Any], msgspec.json.Decoder[Any]] = {}


def encode(message: messages.Message) -> bytes:
    """Encode a message as compact JSON bytes, checked as every receiver will.

    The bytes are decoded once more before they are returned (microseconds for
    these messages), so a sender bug such as an out-of-range height fails loudly
    at the sender instead of being dropped silently by every receiver.

    Raises:
        ValueError: the message would not decode (non-finite or out-of-range
            number, oversized payload); the message says which field.
    """
    messages._require_finite(message)
    try:
        messages.require_known(message)
    except ValueError as exc:
        raise ValueError(
            f"refusing to send an invalid {type(message).__name__}: {exc}"
        ) from None
    payload = _encoder.encode(message)
    try:
        decode(payload, type(message))
    except DecodeError as exc:
        raise ValueError(
            f"refusing to send an invalid {type(message).__name__}: {exc}"
        ) from None
    return payload


def decode(payload: bytes | bytearray | memoryview, message_type: type[T]) -> T:
    """Decode and validate ``payload`` as a ``message_type``.

    Raises:
        DecodeError: with the reason, for any payload that is not a valid message.
    """
    size = len(payload)
    if size > MAX_PAYLOAD_BYTES:
        raise DecodeError(
            DecodeFailure.OVERSIZED, f"{size} bytes > {MAX_PAYLOAD_BYTES} bytes"
        )
    decoder = _decoders.get(message_type)
    if decoder is None:
        decoder = _decoders[message_type] = msgspec.json.Decoder(message_type)
    try:
        with messages.decoding_json():
            return decoder.decode(payload)  # type: ignore[no-any-return]
    except msgspec.ValidationError as exc:
        text = str(exc)
        at_root = " - at `" not in text
        failure = (
            DecodeFailure.MALFORMED
            if (at_root and text.startswith("Expected `object`"))
            or text.endswith(" - at `$.type`")
            else DecodeFailure.INVALID
        )
        raise DecodeError(failure, text) from None
    except msgspec.DecodeError as exc:
        raise DecodeError(DecodeFailure.MALFORMED, str(exc)) from None
    except (ValueError, TypeError) as exc:  # pragma: no cover - defensive
        raise DecodeError(DecodeFailure.INVALID, str(exc)) from None
