"""Type-mask decoding of GUIDED targets."""

from __future__ import annotations

import math

import pytest

from simulator.sitl import setpoints as sp

LOCAL = sp.FRAME_LOCAL_NED


def decode(mask: int, frame: int = LOCAL, v=(1.0, 2.0, -0.5), yaw=0.3, rate=0.1):
    return sp.decode_velocity_target(mask, frame, v, yaw, rate)


def test_velocity_only_mask_is_3527() -> None:
    assert sp.VELOCITY_ONLY_MASK == 0x0DC7 == 3527
    target = decode(sp.VELOCITY_ONLY_MASK)
    assert target is not None
    assert target.velocity_ned_mps == (1.0, 2.0, -0.5)
    assert target.yaw_ned_rad is None
    assert target.yaw_rate_ned_radps is None
    assert not target.body_frame


def test_force_set_bit_is_harmless() -> None:
    assert decode(sp.VELOCITY_ONLY_MASK | sp.FORCE_SET) is not None


def test_yaw_and_yaw_rate() -> None:
    with_yaw = decode(sp.VELOCITY_ONLY_MASK & ~sp.YAW_IGNORE)
    assert with_yaw is not None
    assert with_yaw.yaw_ned_rad == pytest.approx(0.3)
    assert with_yaw.yaw_rate_ned_radps is None
    with_rate = decode(sp.VELOCITY_ONLY_MASK & ~sp.YAW_RATE_IGNORE)
    assert with_rate is not None
    assert with_rate.yaw_ned_rad is None
    assert with_rate.yaw_rate_ned_radps == pytest.approx(0.1)


@pytest.mark.parametrize(
    "mask",
    [
        0x0DF8,  # position only
        0x0DC0,  # position and velocity
        sp.VELOCITY_ONLY_MASK | sp.VEL_Z_IGNORE,  # two axes only
        sp.VELOCITY_ONLY_MASK | sp.VELOCITY_IGNORE,  # nothing
        sp.VELOCITY_ONLY_MASK & ~sp.ACC_X_IGNORE,  # with acceleration
        sp.VELOCITY_ONLY_MASK & ~sp.POS_Z_IGNORE,  # with a height
        0,  # everything
    ],
)
def test_other_masks_are_ignored(mask: int) -> None:
    assert decode(mask) is None


@pytest.mark.parametrize("frame", [0, 3, 6, 11, 12, 21])
def test_unknown_frames_are_ignored(frame: int) -> None:
    assert decode(sp.VELOCITY_ONLY_MASK, frame=frame) is None


def test_body_frames() -> None:
    for frame in (sp.FRAME_BODY_NED, sp.FRAME_BODY_OFFSET_NED):
        target = decode(sp.VELOCITY_ONLY_MASK, frame=frame)
        assert target is not None
        assert target.body_frame


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_ignored(bad: float) -> None:
    assert decode(sp.VELOCITY_ONLY_MASK, v=(bad, 0.0, 0.0)) is None
    assert decode(sp.VELOCITY_ONLY_MASK & ~sp.YAW_IGNORE, yaw=bad) is None
    # An ignored field may hold anything.
    assert decode(sp.VELOCITY_ONLY_MASK, yaw=bad) is not None


def _q(roll: float, pitch: float, yaw: float) -> list[float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp_ = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [
        cr * cp * cy + sr * sp_ * sy,
        sr * cp * cy - cr * sp_ * sy,
        cr * sp_ * cy + sr * cp * sy,
        cr * cp * sy - sr * sp_ * cy,
    ]


@pytest.mark.parametrize("angles", [(0.1, -0.2, 1.0), (-0.3, 0.25, -2.5), (0, 0, 0)])
def test_quaternion_round_trip(angles: tuple[float, float, float]) -> None:
    euler = sp.quaternion_to_euler(_q(*angles))
    assert euler == pytest.approx(angles, abs=1e-9)
    scaled = sp.quaternion_to_euler([2.0 * v for v in _q(*angles)])
    assert scaled == pytest.approx(angles, abs=1e-9)


def test_attitude_target() -> None:
    target = sp.decode_attitude_target(
        sp.BODY_ROLL_RATE_IGNORE | sp.BODY_PITCH_RATE_IGNORE | sp.BODY_YAW_RATE_IGNORE,
        _q(0.1, -0.2, 0.5),
        0.0,
        0.7,
    )
    assert target is not None
    assert (target.roll_rad, target.pitch_rad, target.yaw_ned_rad) == pytest.approx(
        (0.1, -0.2, 0.5)
    )
    assert target.yaw_rate_ned_radps is None
    assert target.thrust == pytest.approx(0.7)
    with_rate = sp.decode_attitude_target(0, _q(0, 0, 0), 0.4, 1.5)
    assert with_rate is not None
    assert with_rate.yaw_rate_ned_radps == pytest.approx(0.4)
    assert with_rate.thrust == 1.0


@pytest.mark.parametrize(
    ("mask", "q", "thrust"),
    [
        (sp.ATTITUDE_IGNORE, [1.0, 0, 0, 0], 0.5),
        (sp.THROTTLE_IGNORE, [1.0, 0, 0, 0], 0.5),
        (sp.BODY_RATES_IGNORE, [0.0, 0, 0, 0], 0.5),
        (sp.BODY_RATES_IGNORE, [math.nan, 0, 0, 0], 0.5),
        (sp.BODY_RATES_IGNORE, [1.0, 0, 0, 0], math.nan),
    ],
)
def test_attitude_targets_ignored(mask: int, q: list[float], thrust: float) -> None:
    assert sp.decode_attitude_target(mask, q, 0.0, thrust) is None


@pytest.mark.parametrize(
    "mask",
    [
        sp.BODY_ROLL_RATE_IGNORE | sp.BODY_PITCH_RATE_IGNORE,  # 3: the yaw rate alone
        sp.BODY_YAW_RATE_IGNORE,
        sp.BODY_ROLL_RATE_IGNORE,
    ],
)
def test_some_body_rates_without_the_others_are_dropped_as_arducopter_does(
    mask: int,
) -> None:
    """ArduCopter takes the body rates all or none; any other mix is ill-defined."""
    assert sp.decode_attitude_target(mask, _q(0.1, 0.0, 0.0), 0.2, 0.5) is None
    assert sp.decode_attitude_target(sp.BODY_RATES_IGNORE, _q(0.1, 0, 0), 0.2, 0.5)
    assert sp.decode_attitude_target(0, _q(0.1, 0.0, 0.0), 0.2, 0.5)
