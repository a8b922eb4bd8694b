"""Battery: drains with use, sags under load, caps the thrust, cuts when empty."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import (
    AttitudeCommand,
    BatteryConfig,
    BatteryDepleted,
    CrashCause,
    PelicanParams,
    PelicanSwarm,
    SensorConfig,
    SimConfig,
    VehicleCrashed,
    WindConfig,
)

PARAMS = PelicanParams()


def with_battery(**kwargs: float) -> SimConfig:
    return SimConfig(
        wind=WindConfig(enabled=False),
        sensors=SensorConfig(enabled=False),
        battery=BatteryConfig(**kwargs),  # type: ignore[arg-type]
    )


def test_hover_drains_at_the_configured_endurance() -> None:
    swarm = PelicanSwarm(
        num_vehicles=1, process_noise=False, config=with_battery(hover_endurance_s=300)
    )
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    start_v = swarm.sensed(0).battery_voltage_v
    swarm.step(60.0)
    sensed = swarm.sensed(0)
    idle_share = 0.5 / 18.0  # the electronics' current on top of hover's
    assert sensed.battery_fraction == pytest.approx(
        0.8 * 1.0 - 0.2 * idle_share, abs=0.002
    )
    assert sensed.battery_voltage_v < start_v  # falls with use


def test_voltage_sags_under_load() -> None:
    swarm = PelicanSwarm(num_vehicles=2, process_noise=False, config=with_battery())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 30.0))
    swarm.reset_vehicle(1, position_enu_m=(5.0, 0.0, 30.0))
    swarm.set_command(1, AttitudeCommand(throttle=0.9))
    swarm.step(0.5)
    v = swarm.battery_voltages_v()
    i = swarm.battery_currents_a()
    assert i[1] > i[0]
    assert v[1] < v[0] - 0.3
    # The sag is the internal resistance times the current.
    charge = swarm.battery_fractions()
    ocv = 10.2 + 2.2 * charge
    np.testing.assert_allclose(ocv - v, 0.02 * i, rtol=1e-9)


def test_low_battery_caps_the_thrust() -> None:
    config = with_battery(initial_fraction=0.03)
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=config)
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 30.0))
    swarm.set_command(0, AttitudeCommand(throttle=1.0))
    swarm.step(1.0)
    voltage = swarm.sensed(0).battery_voltage_v
    cap = PARAMS.cvb0 + PARAMS.cvb1 * voltage
    assert voltage < 10.5
    full_battery_cap = PARAMS.cvb0 + PARAMS.cvb1 * 12.0
    assert swarm.truth(0).thrust_n == pytest.approx(cap, rel=2e-3)
    assert swarm.truth(0).thrust_n < full_battery_cap - 5.0


def test_empty_battery_cuts_the_motors_and_reports_it() -> None:
    config = SimConfig(
        wind=WindConfig(enabled=False), battery=BatteryConfig(hover_endurance_s=5.0)
    )
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=config)
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 20.0))
    swarm.step(10.0)
    events = swarm.drain_events()
    assert isinstance(events[0], BatteryDepleted)
    assert events[0].time_s == pytest.approx(5.0 / (1.0 + 0.5 / 18.0), abs=0.05)
    assert swarm.sensed(0).battery_fraction == 0.0
    assert swarm.truth(0).on_ground
    crash = events[1]
    assert isinstance(crash, VehicleCrashed)
    assert crash.cause is CrashCause.GROUND
    assert swarm.drain_events() == []


def test_disabled_battery_stays_full_at_12_v() -> None:
    swarm = PelicanSwarm(num_vehicles=1, config=SimConfig.ideal())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    swarm.step(5.0)
    assert swarm.sensed(0).battery_fraction == 1.0
    assert swarm.sensed(0).battery_voltage_v == 12.0


def test_reset_recharges() -> None:
    swarm = PelicanSwarm(num_vehicles=1, config=with_battery(hover_endurance_s=10.0))
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    swarm.step(5.0)
    assert swarm.battery_fractions()[0] < 0.6
    swarm.reset_vehicle(0)
    assert swarm.battery_fractions()[0] == 1.0


def test_battery_config_validation() -> None:
    with pytest.raises(ValueError, match="initial_fraction"):
        BatteryConfig(initial_fraction=1.5)
    with pytest.raises(ValueError, match="voltages"):
        BatteryConfig(full_voltage_v=10.0, empty_voltage_v=11.0)
