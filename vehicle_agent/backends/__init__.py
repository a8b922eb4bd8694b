"""Vehicle backends: the seam between the agent's logic and a real or simulated vehicle.

``base`` defines the ``VehicleBackend`` protocol; ``sim`` flies the in-process
Pelican simulator (the only module of the agent that imports ``simulator``);
``mavlink`` (issue 4) will talk to an autopilot.
"""
