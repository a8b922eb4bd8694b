"""The router's ingress limits per vehicle: what one vehicle's credential can cost
the others, whatever its agent sends.

Every message a vehicle puts or replies on its keys (state, event, command reply)
is at most ``MAX_VEHICLE_MESSAGE_BYTES`` (Zenoh's ``low_pass_filter``); the largest
valid state or event is far smaller (docs/architecture.md, "Codec and
validation"), so a bigger one is dropped at the router.

The rate of a vehicle's states is not thinned here, on purpose. Zenoh's
``downsampling`` keeps the first message of each interval and drops the rest, and
a lossy link delivers a vehicle's states in bursts (TCP's retransmissions): the
router would forward the burst's oldest state and drop the newest, leaving the
planner a state as old as the retransmission for a whole state period (with 20 %
packet loss, the ring of ``tests/integration/netns/test_faults.py`` then lost its
shape). A vehicle that floods is bounded in the ground station instead: its
registry tracks at most ``mission.registry.MAX_INSTANCES`` instance ids a vehicle,
and the bus keeps only each vehicle's newest state.
"""

from collections.abc import Sequence
from typing import Any

from groundstation.protocol import Keys

MAX_VEHICLE_MESSAGE_BYTES = 16 * 1024
"""The largest state, event or command reply a vehicle may put [bytes]."""


def router_limits(keys: Keys, vehicle_ids: Sequence[str]) -> dict[str, Any]:
    """The router config's ``low_pass_filter`` section."""
    return {
        "low_pass_filter": [
            {
                "id": "vehicle-message-size",
                "flows": ["ingress"],
                "messages": ["put", "reply"],
                "key_exprs": [
                    key
                    for vehicle in vehicle_ids
                    for key in (
                        keys.state(vehicle),
                        keys.event(vehicle),
                        keys.cmd(vehicle),
                    )
                ],
                "size_limit": MAX_VEHICLE_MESSAGE_BYTES,
            }
        ],
    }
