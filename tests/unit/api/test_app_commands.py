"""One command path: every operator command goes through mission control's
dispatcher (numbered, retried where it is a LAND or a KILL, recorded), and a
standby sends only KILL and land-all."""

from groundstation.protocol import CommandKind
from tests.unit.api.test_app import AUTH, assert_problem, client  # noqa: F401


def _command(client, vehicle: str, kind: str):  # noqa: F811
    return client.post(
        f"/api/v1/vehicles/{vehicle}/commands", json={"kind": kind}, headers=AUTH
    )


def test_commands_are_numbered_and_recorded_as_the_missions_are(client) -> None:  # noqa: F811
    assert _command(client, "uav-01", "arm").json()["accepted"] is True
    assert _command(client, "uav-02", "arm").json()["accepted"] is True
    r = client.post("/api/v1/emergency/land-all", headers=AUTH)
    assert r.status_code == 200, r.text
    sent = client.service.bus.commands
    assert [c.kind for c in sent] == [CommandKind.ARM] * 2 + [CommandKind.LAND] * 2
    seqs = [c.seq for c in sent]
    assert min(seqs) > 0, "numbered by the outbox, not seq=0"
    assert len(set(seqs)) == len(seqs)
    journal = client.service.control.journal.entries("command")
    assert [e.data["kind"] for e in journal][:2] == ["arm", "arm"]
    actions = client.service.control.journal.entries("action")
    assert [a.data["detail"]["role"] for a in actions] == ["leader"] * 3


def test_a_standby_sends_only_kill_and_land_all(client) -> None:  # noqa: F811
    control = client.service.control
    control.follow("gs-b (epoch 5)")
    bus = client.service.bus
    for kind in ("arm", "takeoff", "land", "disarm"):
        assert_problem(_command(client, "uav-01", kind), 409, "standby")
    assert bus.commands == [], "nothing went out"
    r = _command(client, "uav-01", "kill")
    assert r.status_code == 200, r.text
    assert r.json()["accepted"] is True
    r = client.post("/api/v1/emergency/land-all", headers=AUTH)
    assert r.status_code == 200, r.text
    assert {v["vehicle_id"] for v in r.json()} == {"uav-01", "uav-02"}
    assert [c.kind for c in bus.commands] == [CommandKind.KILL] + [CommandKind.LAND] * 2
    actions = control.journal.entries("action")
    refused = [a for a in actions if a.data["outcome"].startswith("refused")]
    assert len(refused) == 4
    assert {a.data["detail"]["role"] for a in actions} == {"standby"}
    assert actions[-1].data["what"] == "land_all"


def test_a_land_with_no_reply_is_sent_again(client) -> None:  # noqa: F811
    bus = client.service.bus
    bus.unanswered = 2
    r = _command(client, "uav-01", "land")
    assert r.status_code == 200, r.text
    assert r.json()["accepted"] is True
    lands = [c for c in bus.commands if c.kind == CommandKind.LAND]
    assert len(lands) == 3
    assert len({c.seq for c in lands}) == 1, "the same command, sent again"
    [entry] = client.service.control.journal.entries("command")
    assert entry.data["attempts"] == 3


def test_an_arm_with_no_reply_is_not_sent_again(client) -> None:  # noqa: F811
    bus = client.service.bus
    bus.unanswered = 5
    r = _command(client, "uav-01", "arm")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["accepted"] is False
    assert body["reason"].startswith("no reply within")
    assert body["mode"] is None
    assert len(bus.commands) == 1
