"""Vehicle backends: the seam between the agent's logic and a real or simulated vehicle.

``base`` defines the ``VehicleBackend`` protocol; ``sim`` flies the in-process
Pelican simulator (the only module of the agent that imports ``simulator``);
``mavlink`` flies an ArduCopter autopilot over MAVLink (docs/mavlink.md).
"""
