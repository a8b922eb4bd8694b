"""The SITL process: N simulated ArduCopters, one simulation thread, one selector.

:class:`SitlServer` builds a :class:`~simulator.PelicanSwarm`, one
:class:`~simulator.sitl.autopilot.CopterAutopilot` and one
:class:`~simulator.sitl.endpoint.VehicleEndpoint` per vehicle (system id ``1 + i``,
TCP port ``base_port + 10 i``, ArduPilot's SITL convention), and
:meth:`SitlServer.serve` runs everything on the calling thread:

    wait on the sockets until the next control tick is due (wall clock / speed)
    -> read and act on every message, stamped with the current sim time
    -> every autopilot computes its command from its estimate; step the swarm
    -> queue the telemetry that is due; write what the sockets take

One thread for simulation and I/O keeps the vehicles' state free of locks and
every timeout (guided, GCS failsafe, stream intervals) on the simulation clock,
so a sped-up run (``speed > 1``, for tests) keeps MAVLink's timing semantics: a
client simply sees time pass faster. If the host falls behind, the loop drops
the lost wall time (logged) instead of bursting to catch up.

Imports only the simulator and its SITL modules.
"""

from __future__ import annotations

import contextlib
import logging
import math
import selectors
import threading
import time

import numpy as np

from simulator.dynamics import PelicanSwarm
from simulator.params import PelicanParams
from simulator.sitl.autopilot import CopterAutopilot
from simulator.sitl.config import SitlConfig
from simulator.sitl.control import Vec3
from simulator.sitl.endpoint import Channel, Listener, VehicleEndpoint
from simulator.sitl.estimate import SensorBoot, battery_reading, estimate_from_sensed
from simulator.sitl.geodetic import enu_to_geodetic
from simulator.sitl.telemetry import TelemetrySource, VehicleSnapshot

__all__ = ["SitlServer"]

_log = logging.getLogger(__name__)


class SitlServer:
    """N simulated ArduCopters behind N MAVLink TCP endpoints.

    The sockets are bound at construction (so the ports are known, and a port in
    use fails here with OSError); :meth:`serve` runs the loop.

    Args:
        config: settings.

    Raises:
        OSError: when a port cannot be bound.
    """

    def __init__(self, config: SitlConfig) -> None:
        self._cfg = config
        params = PelicanParams()
        self._dt_s = 1.0 / config.control_rate_hz
        self._swarm = PelicanSwarm(
            num_vehicles=config.vehicles,
            params=params,
            rate_hz=config.rate_hz,
            seed=config.seed,
            process_noise=config.process_noise,
            config=config.world(),
        )
        # Load (or compile) the kernels before any client can connect.
        self._swarm.step(1.0 / config.rate_hz)
        now = self._swarm.time_s
        self._boot_s = now
        self._origins: list[Vec3] = []
        self._autopilots: list[CopterAutopilot] = []
        self._endpoints: list[VehicleEndpoint] = []
        self._commands = np.zeros((config.vehicles, 4))
        yaw_enu = math.radians(90.0 - config.heading_deg)
        try:
            for i in range(config.vehicles):
                origin: Vec3 = (config.spacing_m * i, 0.0, 0.0)
                self._swarm.reset_vehicle(i, position_enu_m=origin, yaw_enu_rad=yaw_enu)
                self._origins.append(origin)
                ap = CopterAutopilot(
                    params,
                    config.autopilot,
                    SensorBoot(config.boot, now),
                    now,
                    name=f"system {1 + i}",
                )
                geo = enu_to_geodetic(config.home, *origin)
                endpoint = VehicleEndpoint(
                    1 + i,
                    ap,
                    TelemetrySource(ap, geo),
                    config.host,
                    config.port(i),
                    [config.serial_port(i, k) for k in range(1, config.serial_ports)],
                    config.signing_key,
                )
                self._autopilots.append(ap)
                self._endpoints.append(endpoint)
        except OSError:
            self.close()
            raise
        self._selector = selectors.DefaultSelector()
        for endpoint in self._endpoints:
            for listener in endpoint.listeners:
                self._selector.register(listener.sock, selectors.EVENT_READ, listener)
        self._write_watch: set[Channel] = set()
        self._closed = False

    @property
    def ports(self) -> list[int]:
        """The TCP port of each vehicle (its SERIAL0), in index order."""
        return [e.port for e in self._endpoints]

    @property
    def endpoints(self) -> list[VehicleEndpoint]:
        """Each vehicle's endpoint (its ports: ``VehicleEndpoint.ports``)."""
        return list(self._endpoints)

    @property
    def swarm(self) -> PelicanSwarm:
        """The simulated world (read it between ticks only)."""
        return self._swarm

    @property
    def autopilots(self) -> list[CopterAutopilot]:
        """Each vehicle's autopilot."""
        return list(self._autopilots)

    # ------------------------------------------------------------------ loop
    def serve(self, stop: threading.Event, duration_s: float | None = None) -> None:
        """Run until ``stop`` is set (or ``duration_s`` of sim time has passed).

        Args:
            stop: set it from another thread or a signal handler to return.
            duration_s: sim seconds to run, or None for no limit.
        """
        speed = self._cfg.speed
        tick_wall_s = self._dt_s / speed
        start_sim = self._swarm.time_s
        epoch = time.monotonic()
        ticks = 0
        skipped = 0
        warned_at = -math.inf
        while not stop.is_set():
            if duration_s is not None and self._swarm.time_s - start_sim >= duration_s:
                break
            deadline = epoch + (ticks + 1) * tick_wall_s
            self._io_until(deadline)
            self._tick()
            ticks += 1
            lag = time.monotonic() - (epoch + ticks * tick_wall_s)
            if lag > 0.25:
                # Drop the lost time rather than burst: clients see a stall, as
                # from a busy autopilot, never a fast-forward.
                skipped += 1
                if time.monotonic() - warned_at > 10.0:
                    _log.warning(
                        "SITL loop %.0f ms behind real time; dropped the lag "
                        "(%d times)",
                        lag * 1e3,
                        skipped,
                    )
                    warned_at = time.monotonic()
                epoch += lag

    def _io_until(self, deadline: float) -> None:
        while True:
            timeout = deadline - time.monotonic()
            if timeout <= 0.0:
                return
            for key, mask in self._selector.select(timeout):
                self._on_event(key, mask)

    def _on_event(self, key: selectors.SelectorKey, mask: int) -> None:
        now = self._swarm.time_s
        if isinstance(key.data, Listener):
            channel = key.data.endpoint.accept(now, key.data.serial)
            if channel is not None:
                self._selector.register(
                    channel.fd, selectors.EVENT_READ, (key.data.endpoint, channel)
                )
            return
        endpoint, channel = key.data
        if mask & selectors.EVENT_READ:
            msgs = channel.receive()
            if msgs is None:
                self._drop(endpoint, channel)
                return
            endpoint.handle(channel, msgs, now)
        if mask & selectors.EVENT_WRITE:
            channel.flush()
        self._flush(endpoint, channel)

    def _drop(self, endpoint: VehicleEndpoint, channel: Channel) -> None:
        # By file descriptor: the socket may be closed already (a failed write).
        with contextlib.suppress(KeyError, ValueError):
            self._selector.unregister(channel.fd)
        self._write_watch.discard(channel)
        endpoint.drop(channel)

    def _flush(self, endpoint: VehicleEndpoint, channel: Channel) -> None:
        channel.flush()
        if channel.closed:
            self._drop(endpoint, channel)
            return
        want = channel.wants_write
        if want == (channel in self._write_watch):
            return
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if want else 0)
        self._selector.modify(channel.fd, events, (endpoint, channel))
        if want:
            self._write_watch.add(channel)
        else:
            self._write_watch.discard(channel)

    def _tick(self) -> None:
        swarm = self._swarm
        now = swarm.time_s
        sensed = swarm.sensed_all()
        for i, ap in enumerate(self._autopilots):
            est = estimate_from_sensed(sensed[i], self._origins[i])
            values = ap.update(est, now, self._dt_s).as_tuple()
            if not all(math.isfinite(v) for v in values):
                # A bug guard: one vehicle's bad numbers must not stop the world.
                _log.error("system %d: non-finite command %s; idling", i + 1, values)
                values = (0.0, 0.0, 0.0, 0.0)
            self._commands[i] = values
        swarm.set_commands(self._commands)
        swarm.step(self._dt_s)
        for event in swarm.drain_events():
            _log.warning("simulation event: %s", event)
        now = swarm.time_s
        currents = None
        for i, endpoint in enumerate(self._endpoints):
            if not endpoint.channels:
                endpoint.autopilot.take_status_texts()
                continue
            if currents is None:
                currents = swarm.battery_currents_a()
            snap = VehicleSnapshot(
                now_s=now,
                boot_s=self._boot_s,
                throttle=float(self._commands[i, 2]),
                battery=battery_reading(
                    sensed[i], float(currents[i]), swarm.config.battery
                ),
            )
            try:
                endpoint.send_telemetry(snap)
            except Exception:
                # A message that fails to pack is a bug to log, not a reason to
                # take every other vehicle of the process down with it.
                _log.exception("system %d: telemetry failed", i + 1)
            for channel in list(endpoint.channels):
                self._flush(endpoint, channel)

    def close(self) -> None:
        """Close every socket (idempotent)."""
        if getattr(self, "_closed", False):
            return
        self._closed = True
        for endpoint in self._endpoints:
            endpoint.close()
        selector = getattr(self, "_selector", None)
        if selector is not None:
            selector.close()
