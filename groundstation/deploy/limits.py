"""The router's ingress limits per vehicle: what one vehicle's credential can cost
the others, whatever its agent sends.

- **Rate.** A vehicle's states are let through at most ``MAX_STATE_HZ`` a second
  (Zenoh's ``downsampling``, one rule per vehicle: a rule's rate is shared by all
  the keys it matches, so a wildcard would let one flooding vehicle starve the
  rest). The agents put states at 25 Hz (``--state-rate-hz``); a state that comes
  sooner after the last one let through is dropped, as a newer one supersedes it
  anyway. Events and command replies are not thinned: each one counts.
- **Size.** Every message a vehicle puts or replies on its keys is at most
  ``MAX_VEHICLE_MESSAGE_BYTES`` (Zenoh's ``low_pass_filter``); the largest valid
  state or event is far smaller (docs/architecture.md, "Codec and validation").
"""

from collections.abc import Sequence
from typing import Any

from groundstation.protocol import Keys

MAX_STATE_HZ = 50.0
"""A vehicle's states let through the router, at most, per second [Hz]."""
MAX_VEHICLE_MESSAGE_BYTES = 16 * 1024
"""The largest state, event or command reply a vehicle may put [bytes]."""


def router_limits(keys: Keys, vehicle_ids: Sequence[str]) -> dict[str, Any]:
    """The router config's ``downsampling`` and ``low_pass_filter`` sections."""
    return {
        "downsampling": [
            {
                "id": f"{vehicle}-state-rate",
                "flows": ["ingress"],
                "messages": ["put"],
                "rules": [{"key_expr": keys.state(vehicle), "freq": MAX_STATE_HZ}],
            }
            for vehicle in vehicle_ids
        ],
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
