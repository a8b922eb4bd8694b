"""``deploy init --shards``: the files and rules written for planner shards, without
a router (what the router does with them: tests/integration/test_deploy_access.py).
"""

import json
from pathlib import Path

import pytest

from groundstation.deploy.acl import rules_by_process, shard_rules
from groundstation.deploy.init import DeployError, DeployOptions, deployment_files
from groundstation.protocol import Keys

KEYS = Keys()
R = KEYS.root


def _files(tmp_path: Path, **kw: object) -> dict[str, tuple[bytes, int]]:
    opts = DeployOptions(
        directory=tmp_path / "site",
        vehicle_ids=("uav-01", "uav-02"),
        placeholders=True,
        **kw,  # type: ignore[arg-type]
    )
    return deployment_files(opts)


def test_one_client_config_and_credential_per_shard(tmp_path: Path) -> None:
    files = _files(tmp_path, shards=("a", "b"))
    assert list(files) == [
        "router.json5",
        "credentials.txt",
        "groundstation.json5",
        "web.json5",
        "agent-uav-01.json5",
        "agent-uav-02.json5",
        "planner-shard-a.json5",
        "planner-shard-b.json5",
    ]
    users = [
        line.split(":")[0] for line in files["credentials.txt"][0].decode().split()
    ]
    assert users[-2:] == ["shard-a", "shard-b"]
    text, mode = files["planner-shard-a.json5"]
    assert mode == 0o600
    lines = text.decode().splitlines()
    assert lines[1] == (
        "//   groundstation planner-shard --shard a --zenoh-config "
        "/etc/pi-swarm/zenoh/planner-shard-a.json5"
    )
    assert 'user: "shard-a"' in text.decode()
    assert "lease: 2000" in text.decode()
    assert "planner-shard" not in json.dumps(list(_files(tmp_path)))  # none unasked


def test_a_shards_rules_name_only_its_own_plan_and_token() -> None:
    rules = {r.id: r for r in shard_rules(KEYS, "a")}
    assert {(r.flow, r.messages, r.key_exprs) for r in rules.values()} == {
        ("ingress", ("put",), (f"{R}/planner/shard/a/plan",)),
        ("ingress", ("liveliness_token",), (f"{R}/planner/shard/a/alive",)),
        (
            "ingress",
            ("declare_subscriber",),
            (f"{R}/planner/shard/tick", f"{R}/planner/shard/*/plan"),
        ),
        (
            "egress",
            ("put",),
            (f"{R}/planner/shard/tick", f"{R}/planner/shard/*/plan"),
        ),
        ("egress", ("declare_subscriber",), (f"{R}/planner/shard/*/plan",)),
    }
    assert all(name.startswith("shard-a-") for name in rules)
    every_key = {k for r in rules.values() for k in r.key_exprs}
    assert not [k for k in every_key if "/vehicle/" in k or "mission" in k]


def test_the_ground_stations_rules_reach_the_shards() -> None:
    processes = rules_by_process(KEYS, ["uav-01"], standby=True, shards=["a"])
    assert list(processes) == ["gs", "gs-standby", "web", "uav-01", "shard-a"]
    for name in ("gs", "gs-standby"):
        by_id = {r.id.removeprefix(f"{name}-"): r for r in processes[name]}
        assert f"{R}/planner/shard/tick" in by_id["put"].key_exprs
        assert f"{R}/planner/shard/tick" in by_id["hear-subscribers"].key_exprs
        assert f"{R}/planner/shard/*/plan" in by_id["subscribe"].key_exprs
        assert f"{R}/planner/shard/*/plan" in by_id["receive"].key_exprs
        assert f"{R}/planner/shard/*/alive" in by_id["watch"].key_exprs
        assert f"{R}/planner/shard/*/alive" in by_id["receive-alive"].key_exprs
    # no one else hears the shards
    for name in ("web", "uav-01"):
        keys = {k for r in processes[name] for k in r.key_exprs}
        assert not [k for k in keys if "/planner/shard/" in k], name


@pytest.mark.parametrize(
    ("shards", "vehicles", "why"),
    [
        (("a", "a"), ("uav-01",), "given twice"),
        (("a/b",), ("uav-01",), "a/b"),
        (("",), ("uav-01",), "''"),
        (("x",), ("uav-01", "shard-x"), "is taken"),
    ],
)
def test_refused_shard_names(
    tmp_path: Path, shards: tuple[str, ...], vehicles: tuple[str, ...], why: str
) -> None:
    opts = DeployOptions(
        directory=tmp_path, vehicle_ids=vehicles, shards=shards, placeholders=True
    )
    with pytest.raises(DeployError, match=why):
        deployment_files(opts)
