"""The agent on the simulated backend: both interfaces, attach, battery, RTL."""

import pytest

from groundstation.protocol import Command, CommandKind, EventKind, Failsafe, FlightMode
from tests.unit.vehicle_agent.agent_fakes import FakeLink, setpoint
from vehicle_agent.agent import VehicleAgent
from vehicle_agent.backends.sim import SimWorld
from vehicle_agent.clock import ManualClock
from vehicle_agent.control import PidGains
from vehicle_agent.vehicle import MOTORS_OFF, ControlInterface

DT = 0.02


class Flight:
    def __init__(self, world: SimWorld, interface=ControlInterface.ATTITUDE) -> None:
        self.clock = ManualClock()
        self.link = FakeLink(self.clock)
        self.world = world
        self.backend = world.backend(0, interface)
        self.sent: list = []
        send = self.backend.send

        def recording(command):
            self.sent.append(command)
            send(command)

        self.backend.send = recording  # type: ignore[method-assign]
        self.agent = VehicleAgent("uav-01", self.backend, self.link, self.clock)

    def fly(self, seconds: float, sp=None) -> None:
        for k in range(round(seconds / DT)):
            if sp is not None and k % 3 == 0:
                self.link.offer(sp)
            self.agent.tick()
            self.world.advance(DT)
            self.clock.advance(DT)

    def command(self, kind: CommandKind, height_m: float | None = None):
        return self.agent.handle_command(
            Command(
                seq=1, stamp_s=1.7e9, vehicle_id="uav-01", kind=kind, height_m=height_m
            )
        )


def test_the_velocity_interface_flies_the_sim_too():
    f = Flight(SimWorld([(0.0, 0.0)], seed=1), ControlInterface.VELOCITY)
    f.fly(DT)
    assert f.command(CommandKind.TAKEOFF, 3.0).accepted
    f.fly(8.0)
    assert f.agent.mode is FlightMode.HOVER
    f.fly(6.0, setpoint(velocity_mps=(1.0, -0.5), height_m=3.5))
    reading = f.world.read(0)
    assert f.agent.mode is FlightMode.TRACKING
    assert reading.velocity_enu_mps[:2] == pytest.approx((1.0, -0.5), abs=0.3)
    assert reading.height_m == pytest.approx(3.5, abs=0.3)


def test_an_agent_started_next_to_a_hovering_vehicle_holds_it():
    world = SimWorld([(1.0, 1.0)], seed=2, start_heights_m=[4.0])
    f = Flight(world)
    f.fly(3.0)
    assert f.agent.mode is FlightMode.HOLD
    assert f.agent.armed
    assert MOTORS_OFF not in f.sent
    reading = world.read(0)
    assert reading.height_m == pytest.approx(4.0, abs=0.4)
    assert not reading.on_ground


def test_the_simulated_battery_is_reported_and_refuses_a_take_off():
    world = SimWorld([(0.0, 0.0)], seed=0, realistic=True, battery_initial=0.3)
    f = Flight(world)
    f.fly(1.0)
    assert f.link.states[-1].battery_fraction == pytest.approx(0.3, abs=0.01)
    reply = f.command(CommandKind.TAKEOFF, 2.0)
    assert not reply.accepted
    assert "battery 30%" in reply.reason


def test_low_battery_returns_home_and_lands_there():
    world = SimWorld([(0.0, 0.0)], seed=0, realistic=True, battery_initial=0.41)
    f = Flight(world)
    f.agent.limits = type(f.agent.limits)(
        battery_takeoff_fraction=0.4, battery_low_fraction=0.395
    )
    f.fly(1.0)
    assert f.command(CommandKind.TAKEOFF, 2.5).accepted
    f.fly(6.0)
    f.fly(30.0, setpoint(velocity_mps=(1.0, 0.0), height_m=2.5))
    assert Failsafe.BATTERY_LOW in f.agent.active_failsafes
    assert f.agent.mode in (FlightMode.RETURNING, FlightMode.LANDING, FlightMode.LANDED)
    f.fly(40.0)
    assert f.agent.mode is FlightMode.LANDED
    home = world.read(0).position_enu_m
    assert home[:2] == pytest.approx((0.0, 0.0), abs=1.0)


def test_operator_rtl_flies_home():
    f = Flight(SimWorld([(0.0, 0.0)], seed=4))
    f.fly(DT)
    assert not f.command(CommandKind.RTL).accepted  # on the ground
    assert f.command(CommandKind.TAKEOFF, 3.0).accepted
    f.fly(8.0)
    f.fly(5.0, setpoint(velocity_mps=(1.5, 0.0), height_m=3.0))
    assert world_distance(f) > 5.0
    reply = f.command(CommandKind.RTL)
    assert reply.accepted, reply.reason
    assert f.agent.mode is FlightMode.RETURNING
    f.fly(30.0)
    assert f.agent.mode is FlightMode.LANDED
    assert world_distance(f) < 1.0


def world_distance(f: Flight) -> float:
    e, n, _ = f.world.read(0).position_enu_m
    return float((e * e + n * n) ** 0.5)


def test_a_failing_tick_hovers_and_raises_the_agent_fault():
    f = Flight(SimWorld([(0.0, 0.0)], seed=5))
    f.fly(DT)
    assert f.command(CommandKind.TAKEOFF, 3.0).accepted
    f.fly(8.0)
    f.fly(1.0, setpoint(height_m=3.0))
    assert f.agent.mode is FlightMode.TRACKING
    real_read = f.backend.read

    def broken():
        raise RuntimeError("driver bug")

    f.backend.read = broken  # type: ignore[method-assign]
    f.sent.clear()
    f.fly(DT)
    hover = f.sent[-1]
    assert hover.throttle == pytest.approx(PidGains().hover_throttle)
    assert hover.pitch_rad == hover.roll_rad == 0.0
    f.backend.read = real_read  # type: ignore[method-assign]
    f.fly(0.1)
    holds = [
        e.detail
        for e in f.link.events
        if e.kind is EventKind.MODE_CHANGED and e.mode is FlightMode.HOLD
    ]
    assert holds == ["agent_fault: holding"]
    f.fly(1.0, setpoint(height_m=3.0))
    assert f.agent.mode is FlightMode.TRACKING
