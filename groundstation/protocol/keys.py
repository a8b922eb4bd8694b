"""Key expressions of the swarm protocol (docs/architecture.md, "Wire protocol").

Every key lives under a root ``{namespace}/v1``: the protocol version is part of the
key space, so two incompatible versions never read each other's traffic. The
namespace (default ``swarm``) lets several ground stations share one Zenoh network.
This module is pure string building; it does not import zenoh.
"""

import re
from dataclasses import dataclass

DEFAULT_NAMESPACE = "swarm"
PROTOCOL_VERSION_CHUNK = "v1"

_CHUNK = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
_NAMESPACE = re.compile(r"^[A-Za-z0-9_-]{1,64}(/[A-Za-z0-9_-]{1,64}){0,3}$")


def validate_vehicle_id(vehicle_id: str) -> str:
    """Return ``vehicle_id`` if it is a safe key chunk, else raise ValueError.

    A vehicle id is 1 to 64 characters of letters, digits, ``-`` and ``_``: no
    ``/``, ``*``, ``$`` or ``?`` that would change the meaning of a key expression.
    """
    if not isinstance(vehicle_id, str) or not _CHUNK.fullmatch(vehicle_id):
        raise ValueError(
            f"invalid vehicle id {vehicle_id!r}: use 1-64 letters, digits, '-' or '_'"
        )
    return vehicle_id


@dataclass(frozen=True)
class Keys:
    """Key builders for one swarm namespace.

    Example: ``Keys().state("uav-01") == "swarm/v1/vehicle/uav-01/state"``.
    """

    namespace: str = DEFAULT_NAMESPACE
    """First chunk(s) of every key; one ground station serves one namespace."""

    def __post_init__(self) -> None:
        if not _NAMESPACE.fullmatch(self.namespace):
            raise ValueError(
                f"invalid namespace {self.namespace!r}: use 1-4 chunks of letters, "
                "digits, '-' or '_' separated by '/'"
            )

    @property
    def root(self) -> str:
        """``{namespace}/v1``."""
        return f"{self.namespace}/{PROTOCOL_VERSION_CHUNK}"

    def _vehicle(self, vehicle_id: str, leaf: str) -> str:
        return f"{self.root}/vehicle/{validate_vehicle_id(vehicle_id)}/{leaf}"

    def state(self, vehicle_id: str) -> str:
        """VehicleState, put by the agent at 20-50 Hz."""
        return self._vehicle(vehicle_id, "state")

    def setpoint(self, vehicle_id: str) -> str:
        """Setpoint, put by the planner at 15 Hz."""
        return self._vehicle(vehicle_id, "setpoint")

    def cmd(self, vehicle_id: str) -> str:
        """Command queryable of the agent; replies are CommandReply."""
        return self._vehicle(vehicle_id, "cmd")

    def event(self, vehicle_id: str) -> str:
        """Event, put by the agent on change."""
        return self._vehicle(vehicle_id, "event")

    def alive(self, vehicle_id: str) -> str:
        """Liveliness token of an agent."""
        return self._vehicle(vehicle_id, "alive")

    @property
    def all_states(self) -> str:
        return f"{self.root}/vehicle/*/state"

    @property
    def all_setpoints(self) -> str:
        return f"{self.root}/vehicle/*/setpoint"

    @property
    def all_events(self) -> str:
        return f"{self.root}/vehicle/*/event"

    @property
    def all_alive(self) -> str:
        return f"{self.root}/vehicle/*/alive"

    @property
    def planner_alive(self) -> str:
        return f"{self.root}/planner/alive"

    @property
    def all_leaders(self) -> str:
        """Liveliness of the ground station that leads: one token,
        ``planner/leader/<epoch>/<instance>`` (``groundstation.leadership``)."""
        return f"{self.root}/planner/leader/*/*"

    def leader(self, epoch: int, instance_id: str) -> str:
        instance = validate_vehicle_id(instance_id)
        return f"{self.root}/planner/leader/{int(epoch)}/{instance}"

    def leader_of(self, key: str) -> tuple[int, str] | None:
        """(epoch, instance id) of a leader token's key, or None if it is not one."""
        prefix = f"{self.root}/planner/leader/"
        if not key.startswith(prefix):
            return None
        epoch, _, instance_id = key[len(prefix) :].partition("/")
        if not epoch.isdigit() or not instance_id or "/" in instance_id:
            return None
        return int(epoch), instance_id

    @property
    def planner_stats(self) -> str:
        return f"{self.root}/planner/stats"

    @property
    def planner_plan(self) -> str:
        return f"{self.root}/planner/plan"

    @property
    def shard_tick(self) -> str:
        """ShardTick, put by the leading ground station once a tick."""
        return f"{self.root}/planner/shard/tick"

    def shard_plan(self, shard: str) -> str:
        """ShardPlan of one planner shard."""
        return f"{self.root}/planner/shard/{validate_vehicle_id(shard)}/plan"

    @property
    def all_shard_plans(self) -> str:
        return f"{self.root}/planner/shard/*/plan"

    def shard_alive(self, shard: str) -> str:
        """Liveliness token of a planner shard."""
        return f"{self.root}/planner/shard/{validate_vehicle_id(shard)}/alive"

    @property
    def all_shards_alive(self) -> str:
        return f"{self.root}/planner/shard/*/alive"

    def shard_of(self, key: str) -> str | None:
        """The shard in a ``{root}/planner/shard/{shard}/...`` key, or None."""
        return self._chunk_after(f"{self.root}/planner/shard/", key)

    @property
    def mission(self) -> str:
        return f"{self.root}/mission"

    @property
    def world(self) -> str:
        return f"{self.root}/world"

    def vehicle_id_of(self, key: str) -> str | None:
        """The vehicle id in a ``{root}/vehicle/{id}/...`` key, or None."""
        return self._chunk_after(f"{self.root}/vehicle/", key)

    @staticmethod
    def _chunk_after(prefix: str, key: str) -> str | None:
        """The valid chunk of ``key`` right after ``prefix`` and before another
        chunk, or None."""
        if not key.startswith(prefix):
            return None
        rest = key[len(prefix) :].split("/", 1)
        if len(rest) != 2 or not _CHUNK.fullmatch(rest[0]):
            return None
        return rest[0]
