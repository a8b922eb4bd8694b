"""Software-in-the-loop ArduCopters: simulated Pelicans behind MAVLink 2 endpoints.

``python -m simulator.sitl --vehicles N --base-port 5760`` (also ``simulator
sitl``) serves each vehicle ``i`` on TCP port ``5760 + 10 i`` with system id
``1 + i``, speaking enough of ArduCopter's MAVLink for a ground station or
pymavlink's ``mavutil`` to fly it: heartbeat and modes, arming with pre-arm
checks, take-off, GUIDED velocity and attitude targets with ArduCopter's guided
timeout and ``GUID_OPTIONS``, telemetry at requested rates, a GCS failsafe on the
heartbeats of ``SYSID_MYGCS``, a few parameters writable with PARAM_SET.

Modules, from the wire in:

- :mod:`~simulator.sitl.cli`: the command line (and the ``simulator sitl`` hook);
- :mod:`~simulator.sitl.config`: the run's settings;
- :mod:`~simulator.sitl.server`: the process loop (one thread: sockets + physics);
- :mod:`~simulator.sitl.endpoint`: one vehicle's TCP clients and message dispatch;
- :mod:`~simulator.sitl.telemetry`: message contents and stream rates;
- :mod:`~simulator.sitl.parameters`: the parameters GCSes fetch, and PARAM_SET;
- :mod:`~simulator.sitl.autopilot`: the ArduCopter behaviour (pure);
- :mod:`~simulator.sitl.control`: its position/velocity/height controller (pure);
- :mod:`~simulator.sitl.setpoints`, :mod:`~simulator.sitl.modes`,
  :mod:`~simulator.sitl.wire`, :mod:`~simulator.sitl.geodetic`: decoding tables,
  MAVLink values and conversions (leaves);
- :mod:`~simulator.sitl.estimate`: the one place that reads the simulated world.

Like the rest of ``simulator``, nothing of the project is imported; pymavlink is
imported by ``endpoint`` and ``telemetry`` only, so the pure modules can be used
and tested without it. Importing this package loads neither.
"""
