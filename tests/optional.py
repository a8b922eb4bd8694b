"""The optional pieces a test may skip without: a skip means "this machine cannot run
it", never "the code broke".

A test that needs one of these and does not find it calls :func:`skip_without`; its
skip reason then starts with ``optional <piece> missing:``. Every other skip is a
failure where ``PI_SWARM_STRICT_SKIPS=1`` (CI sets it in ``.ci/run``; see
``pytest_sessionfinish`` in ``tests/conftest.py``): a dependency of the product, a
system package that ``make test`` installs, or a module the project should have
cannot switch a test off there.
"""

from typing import NoReturn

import pytest

OPTIONAL_PIECES = {
    "torch": "the planner bench's peers (torch, pytorch-mppi), outside the lock",
    "docker-compose": "the Docker engine's compose plugin, for deploy/compose.yaml",
    "arducopter": "ArduPilot's Copter SITL binary (PI_SWARM_ARDUCOPTER)",
    "px4": "PX4's SITL (PI_SWARM_PX4)",
}
"""Each piece a test may skip without, and what it is."""

STRICT_ENV = "PI_SWARM_STRICT_SKIPS"
_PREFIX = "optional "


def reason(piece: str, detail: str) -> str:
    """The skip reason for a missing optional piece."""
    if piece not in OPTIONAL_PIECES:
        raise ValueError(
            f"{piece!r} is not an optional piece: {sorted(OPTIONAL_PIECES)}"
        )
    return f"{_PREFIX}{piece} missing: {detail}"


def skip_without(piece: str, detail: str) -> NoReturn:
    """Skip the running test for want of an optional piece."""
    pytest.skip(reason(piece, detail))


def is_declared(skip_reason: str) -> bool:
    """Whether a skip's reason names a declared optional piece."""
    text = skip_reason.removeprefix("Skipped: ")
    if not text.startswith(_PREFIX):
        return False
    piece = text[len(_PREFIX) :].split(" ", 1)[0]
    return piece in OPTIONAL_PIECES
