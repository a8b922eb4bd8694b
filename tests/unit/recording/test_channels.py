"""Topics, record types and their schemas."""

import json

import msgspec
import pytest

from groundstation.protocol import (
    Command,
    MissionState,
    Plan,
    Setpoint,
    VehicleState,
    World,
)
from groundstation.recording.channels import (
    ApiAction,
    PhaseRecord,
    RecordingMetadata,
    is_wire_topic,
    schema_bytes,
    topic_of_key,
    topic_type,
)
from tests.unit.recording.samples import one_of_each


def test_every_sample_topic_has_its_type():
    for topic, record in one_of_each(1):
        assert topic_type(topic) is type(record), topic


@pytest.mark.parametrize(
    ("topic", "expected"),
    [
        ("vehicle/uav-01/state", VehicleState),
        ("vehicle/uav_9/setpoint", Setpoint),
        ("planner/plan", Plan),
        ("mission", MissionState),
        ("world", World),
        ("mission/phase", PhaseRecord),
        ("api/action", ApiAction),
        ("vehicle/uav-01/cmd", None),
        ("vehicle/uav-01/alive", None),
        ("vehicle/a/b/state", None),
        ("vehicle/*/state", None),
        ("vehicle//state", None),
        ("swarm/v1/mission", None),
        ("", None),
    ],
)
def test_topic_type(topic, expected):
    assert topic_type(topic) is expected


def test_wire_topics_exclude_the_ground_stations_own_records():
    assert is_wire_topic("vehicle/uav-01/state")
    assert is_wire_topic("world")
    assert not is_wire_topic("mission/phase")
    assert not is_wire_topic("api/action")
    assert not is_wire_topic("vehicle/uav-01/cmd")


def test_topic_of_key():
    assert topic_of_key("swarm/v1", "swarm/v1/vehicle/uav-01/state") == (
        "vehicle/uav-01/state"
    )
    assert topic_of_key("swarm/v1", "other/v1/mission") is None
    assert topic_of_key("swarm/v1", "swarm/v1/vehicle/uav-01/cmd") is None


@pytest.mark.parametrize(
    "record_type", [VehicleState, Plan, World, PhaseRecord, ApiAction, Command]
)
def test_schemas_are_self_contained_json_schemas(record_type):
    schema = json.loads(schema_bytes(record_type))
    text = json.dumps(schema)
    assert schema["type"] == "object"
    assert "$ref" not in text
    assert "$defs" not in text
    assert "\\\\Z" not in text  # Python's anchor, not an ECMA-262 one
    assert set(schema["required"]) <= set(schema["properties"])


def test_schema_inlines_nested_types():
    plan = json.loads(schema_bytes(Plan))
    path = plan["properties"]["paths"]["items"]
    assert path["type"] == "object"
    assert "positions_m" in path["properties"]
    assert path["properties"]["vehicle_id"]["pattern"].endswith("$")
    state = json.loads(schema_bytes(VehicleState))
    assert "tracking" in json.dumps(state["properties"]["mode"])


def test_metadata_round_trips_through_mcap_strings():
    meta = RecordingMetadata(
        mission_id="m-0123456789",
        namespace="lab/a",
        scenario="holding",
        parameters={"radius_m": 4.0, "formation": "ring", "avoid": True},
        vehicles=["uav-01"],
        software_version="0.1.0",
        started_at_s=1.7e9,
    )
    encoded = meta.to_mcap()
    assert all(isinstance(v, str) for v in encoded.values())
    assert encoded["namespace"] == "lab/a"
    assert RecordingMetadata.from_mcap(encoded) == meta
    assert meta.root == "lab/a/v1"


def test_metadata_rejects_garbage():
    with pytest.raises(ValueError, match="metadata"):
        RecordingMetadata.from_mcap({"mission_id": "m-1", "parameters": "{"})
    with pytest.raises(ValueError, match="invalid recording metadata"):
        RecordingMetadata.from_mcap({"mission_id": "m-1"})


def test_records_encode_as_json_objects():
    for _, record in one_of_each(3):
        assert isinstance(msgspec.json.decode(msgspec.json.encode(record)), dict)
