"""The router's ``access_control`` section: one subject per process, its own rules.

Zenoh checks every message on the router, per connected session, both when it
enters the router from that session (``ingress``: what the process sends or
declares) and when it leaves the router towards it (``egress``: what the process
receives; a subscription's samples are egress for the subscriber). Anything not
allowed is denied (``default_permission: "deny"``). Zenoh 1.x has no rule
templates, so every vehicle gets rules with its own literal keys.

Allowed, with keys under ``NS/v1`` (``V``: the vehicle's own id, literally):

=======  =======  ==============================  ===============================
subject  flow     messages                        key expressions
=======  =======  ==============================  ===============================
gs       ingress  put                             vehicle/*/setpoint, planner/plan,
                                                  planner/stats, mission, world,
                                                  planner/shard/tick
gs       ingress  liveliness_token                planner/alive, planner/leader/*/*
gs       ingress  query                           vehicle/*/cmd
gs       ingress  declare_subscriber              vehicle/*/state, vehicle/*/event,
                                                  mission, world,
                                                  planner/shard/*/plan
gs       ingress  declare_liveliness_subscriber,  vehicle/*/alive,
                  liveliness_query                planner/leader/*/*,
                                                  planner/shard/*/alive
gs       egress   put                             vehicle/*/state, vehicle/*/event,
                                                  mission, world,
                                                  planner/shard/*/plan
gs       egress   liveliness_token                vehicle/*/alive, planner/leader/*/*,
                                                  planner/shard/*/alive
gs       egress   reply                           vehicle/*/cmd
gs       egress   declare_subscriber              vehicle/*/setpoint, planner/plan,
                                                  planner/stats, mission, world,
                                                  planner/shard/tick
web      ingress  declare_subscriber              vehicle/*/state, planner/stats,
                                                  planner/plan, mission, world
web      egress   put                             the same five
V        ingress  put                             vehicle/V/state, vehicle/V/event
V        ingress  liveliness_token                vehicle/V/alive
V        ingress  declare_queryable, reply        vehicle/V/cmd
V        ingress  declare_subscriber              vehicle/V/setpoint,
                                                  vehicle/V/state, world
V        ingress  declare_liveliness_subscriber,  planner/alive
                  liveliness_query
V        egress   put                             vehicle/V/setpoint,
                                                  vehicle/V/state, world
V        egress   query                           vehicle/V/cmd
V        egress   liveliness_token                planner/alive
V        egress   declare_subscriber              vehicle/*/state, vehicle/*/event
shard-S  ingress  put                             planner/shard/S/plan
shard-S  ingress  liveliness_token                planner/shard/S/alive
shard-S  ingress  declare_subscriber              planner/shard/tick,
                                                  planner/shard/*/plan
shard-S  egress   put                             planner/shard/tick,
                                                  planner/shard/*/plan
shard-S  egress   declare_subscriber              planner/shard/*/plan
=======  =======  ==============================  ===============================

``gs-standby`` (``deploy init --standby``), the hot standby's ``groundstation
serve``, has the rules of ``gs`` under its own name: either may lead; the leader's
token and the mission state and world it mirrors are why ``gs`` reads ``mission``,
``world`` and ``planner/leader/*/*`` (groundstation/leadership.py).

``shard-S`` (``deploy init --shards S,...``) is ``groundstation planner-shard
--shard S`` (groundstation/sharding/): it hears the leader's ShardTicks and every
shard's plans (a shard plans against its neighbours' latest plans), puts only its
own plan and declares only its own token; it reaches no vehicle key. The ground
station puts the ticks, hears the plans and watches the shards' tokens (a shard
whose token goes loses its vehicles to the others).

Egress ``declare_subscriber`` tells a process's declared publishers that someone
subscribes: without it a client's publisher drops its puts before sending them
(zenoh's write-side filtering), so the ground station hears of the setpoint, plan,
stats, mission and world subscriptions, and a vehicle of the state and event ones
(it learns only that they exist; what it may put is the ingress rules' matter).
The rule must include the subscription's own key expression: the ground station
and the shards subscribe to ``planner/shard/*/plan``, which ``planner/shard/S/plan``
does not include, so a shard hears of subscribers on ``planner/shard/*/plan`` (with
``S``'s key alone its publisher never sent; tests/integration/test_deploy_access.py).

These are the flows of the programs' buses (``groundstation/bus.py``,
``vehicle_agent/bus.py``, ``web/bus.py``): an agent subscribes to its own state
only to notice a second instance of its vehicle id (which holds the same
credential); no agent reads ``mission``. ``groundstation replay`` puts recorded
states and is not given a subject: run it on a router of its own.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from groundstation.protocol import Keys, validate_vehicle_id

GROUNDSTATION = "gs"
"""Process name (user name, certificate common name) of ``groundstation serve``."""
WEB = "web"
"""Process name of the operator UI, ``python -m web``."""
STANDBY = "gs-standby"
"""Process name of the hot standby's ``groundstation serve`` (``--standby``)."""
RESERVED_NAMES = frozenset({GROUNDSTATION, STANDBY, WEB, "router"})
"""Names that no vehicle may take."""
SHARD_PREFIX = "shard-"
"""Process name of planner shard S: ``shard-S``."""


def shard_process(shard: str) -> str:
    """The process name (user name, certificate CN) of planner shard ``shard``."""
    return f"{SHARD_PREFIX}{validate_vehicle_id(shard)}"


SubjectAttribute = Literal["usernames", "cert_common_names"]
"""How the router names a process: its usrpwd user, or its certificate's CN."""

Flow = Literal["ingress", "egress"]


@dataclass(frozen=True)
class Rule:
    """One allow rule: these messages on these keys, in one direction."""

    id: str
    flow: Flow
    messages: tuple[str, ...]
    key_exprs: tuple[str, ...]

    def as_config(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "permission": "allow",
            "flows": [self.flow],
            "messages": list(self.messages),
            "key_exprs": list(self.key_exprs),
        }


_WATCH = ("declare_liveliness_subscriber", "liveliness_query")


def groundstation_rules(keys: Keys, name: str = GROUNDSTATION) -> list[Rule]:
    """Steers the swarm: setpoints, plans, stats, mission, world, commands; stands
    for leader and mirrors the leader's mission state and world; ticks the planner
    shards, hears their plans and watches their tokens."""
    heard = (
        keys.all_states,
        keys.all_events,
        keys.mission,
        keys.world,
        keys.all_shard_plans,
    )
    watched = (keys.all_alive, keys.all_leaders, keys.all_shards_alive)
    return [
        Rule(
            f"{name}-put",
            "ingress",
            ("put",),
            (
                keys.all_setpoints,
                keys.planner_plan,
                keys.planner_stats,
                keys.mission,
                keys.world,
                keys.shard_tick,
            ),
        ),
        Rule(
            f"{name}-token",
            "ingress",
            ("liveliness_token",),
            (keys.planner_alive, keys.all_leaders),
        ),
        Rule(f"{name}-query", "ingress", ("query",), (f"{keys.root}/vehicle/*/cmd",)),
        Rule(f"{name}-subscribe", "ingress", ("declare_subscriber",), heard),
        Rule(f"{name}-watch", "ingress", _WATCH, watched),
        Rule(f"{name}-receive", "egress", ("put",), heard),
        Rule(f"{name}-receive-alive", "egress", ("liveliness_token",), watched),
        Rule(
            f"{name}-receive-replies",
            "egress",
            ("reply",),
            (f"{keys.root}/vehicle/*/cmd",),
        ),
        Rule(
            f"{name}-hear-subscribers",
            "egress",
            ("declare_subscriber",),
            (
                keys.all_setpoints,
                keys.planner_plan,
                keys.planner_stats,
                keys.mission,
                keys.world,
                keys.shard_tick,
            ),
        ),
    ]


def web_rules(keys: Keys) -> list[Rule]:
    """Reads only: its controls call the REST API."""
    watched = (
        keys.all_states,
        keys.planner_stats,
        keys.planner_plan,
        keys.mission,
        keys.world,
    )
    return [
        Rule(f"{WEB}-subscribe", "ingress", ("declare_subscriber",), watched),
        Rule(f"{WEB}-receive", "egress", ("put",), watched),
    ]


def vehicle_rules(keys: Keys, vehicle_id: str) -> list[Rule]:
    """Its own keys only, plus what it must hear of the planner and the world."""
    v = validate_vehicle_id(vehicle_id)
    inputs = (keys.setpoint(v), keys.state(v), keys.world)
    return [
        Rule(f"{v}-put", "ingress", ("put",), (keys.state(v), keys.event(v))),
        Rule(f"{v}-token", "ingress", ("liveliness_token",), (keys.alive(v),)),
        Rule(
            f"{v}-queryable", "ingress", ("declare_queryable", "reply"), (keys.cmd(v),)
        ),
        Rule(f"{v}-subscribe", "ingress", ("declare_subscriber",), inputs),
        Rule(f"{v}-watch", "ingress", _WATCH, (keys.planner_alive,)),
        Rule(f"{v}-receive", "egress", ("put",), inputs),
        Rule(f"{v}-receive-cmd", "egress", ("query",), (keys.cmd(v),)),
        Rule(
            f"{v}-receive-planner",
            "egress",
            ("liveliness_token",),
            (keys.planner_alive,),
        ),
        Rule(
            f"{v}-hear-subscribers",
            "egress",
            ("declare_subscriber",),
            (keys.all_states, keys.all_events),
        ),
    ]


def shard_rules(keys: Keys, shard: str) -> list[Rule]:
    """Its own plan and token; hears the ticks and every shard's plans."""
    name = shard_process(shard)
    heard = (keys.shard_tick, keys.all_shard_plans)
    return [
        Rule(f"{name}-put", "ingress", ("put",), (keys.shard_plan(shard),)),
        Rule(
            f"{name}-token",
            "ingress",
            ("liveliness_token",),
            (keys.shard_alive(shard),),
        ),
        Rule(f"{name}-subscribe", "ingress", ("declare_subscriber",), heard),
        Rule(f"{name}-receive", "egress", ("put",), heard),
        Rule(
            f"{name}-hear-subscribers",
            "egress",
            ("declare_subscriber",),
            (keys.all_shard_plans,),
        ),
    ]


def check_vehicle_ids(vehicle_ids: Sequence[str]) -> list[str]:
    """The ids, validated: key chunks, unique, none a reserved process name.

    Raises:
        ValueError: an id is invalid, repeated or reserved, or there is none.
    """
    if not vehicle_ids:
        raise ValueError("at least one vehicle id is needed")
    seen: set[str] = set()
    for vehicle_id in vehicle_ids:
        validate_vehicle_id(vehicle_id)
        if vehicle_id in RESERVED_NAMES:
            raise ValueError(f"{vehicle_id!r} is a reserved process name")
        if vehicle_id in seen:
            raise ValueError(f"vehicle id {vehicle_id!r} given twice")
        seen.add(vehicle_id)
    return list(vehicle_ids)


def check_shards(shards: Sequence[str], vehicle_ids: Sequence[str]) -> list[str]:
    """The shard names, validated: key chunks, unique, and no process name
    ``shard-S`` that a vehicle id or a reserved name already takes.

    Raises:
        ValueError: a name is invalid or repeated, or its process name is taken.
    """
    seen: set[str] = set()
    for shard in shards:
        process = shard_process(shard)
        if process in RESERVED_NAMES or process in vehicle_ids:
            raise ValueError(f"shard {shard!r}: process name {process!r} is taken")
        if shard in seen:
            raise ValueError(f"shard {shard!r} given twice")
        seen.add(shard)
    return list(shards)


def rules_by_process(
    keys: Keys,
    vehicle_ids: Sequence[str],
    standby: bool = False,
    shards: Sequence[str] = (),
) -> dict[str, list[Rule]]:
    """Process name -> its rules: ``gs`` (and ``gs-standby``), ``web``, each
    vehicle, then each planner shard (``shard-S``)."""
    processes = {GROUNDSTATION: groundstation_rules(keys)}
    if standby:
        processes[STANDBY] = groundstation_rules(keys, STANDBY)
    processes[WEB] = web_rules(keys)
    for vehicle_id in check_vehicle_ids(vehicle_ids):
        processes[vehicle_id] = vehicle_rules(keys, vehicle_id)
    for shard in check_shards(shards, vehicle_ids):
        processes[shard_process(shard)] = shard_rules(keys, shard)
    return processes


def access_control(
    keys: Keys,
    vehicle_ids: Sequence[str],
    attribute: SubjectAttribute,
    standby: bool = False,
    shards: Sequence[str] = (),
) -> dict[str, Any]:
    """The router's ``access_control`` config: deny by default, one subject (named
    by ``attribute``) and one policy per process."""
    processes = rules_by_process(keys, vehicle_ids, standby, shards)
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [rule.as_config() for rules in processes.values() for rule in rules],
        "subjects": [{"id": name, attribute: [name]} for name in processes],
        "policies": [
            {"id": name, "subjects": [name], "rules": [rule.id for rule in rules]}
            for name, rules in processes.items()
        ],
    }
