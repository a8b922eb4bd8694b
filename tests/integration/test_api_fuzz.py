"""A property-based fuzz of the running API from its own OpenAPI document
(schemathesis): no input, with the token or without, makes it answer 500, and every
answer conforms to the document. Bounded for ``make test``; the long run is
``schemathesis run http://HOST:PORT/openapi.json -H 'Authorization: Bearer T'``."""

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.specs.openapi.checks import (
    negative_data_rejection,
    positive_data_acceptance,
)

from groundstation.api.app import create_app
from tests.conftest import free_port
from tests.integration.test_api_server import Server
from tests.unit.api.fake_service import AUTH, factory, settings_for

pytestmark = [pytest.mark.integration, pytest.mark.timeout(600)]

EXAMPLES = 25
"""Examples per operation (each sent with the token and without)."""

LENIENT = [negative_data_rejection, positive_data_acceptance]
"""Not checked: FastAPI coerces "1" to 1 on purpose (negative data accepted), and
a request valid by the document can still be refused by what it cannot say: a
scenario's parameters are checked against that scenario's own schema (served by
``GET /scenarios``), vehicles must be alive, a mission must not be flying."""

STREAMING = {"/api/v1/events"}
"""Never-ending responses, not fuzzed here (their parameters are tested apart)."""


def test_no_input_makes_a_server_error_or_breaks_the_document(tmp_path) -> None:
    services: list = []
    app = create_app(
        settings_for(tmp_path / "missions"),
        service_factory=factory(["uav-01", "uav-02", "uav-03"], services),
    )
    fuzzed: list[str] = []
    with Server(app, free_port()) as server:
        schema = schemathesis.openapi.from_url(f"{server.url}/openapi.json")
        for result in schema.get_all_operations():
            operation = result.ok()
            if operation.path in STREAMING:
                continue
            fuzzed.append(f"{operation.method.upper()} {operation.path}")

            @given(case=operation.as_strategy())
            @settings(
                max_examples=EXAMPLES,
                deadline=None,
                database=None,
                suppress_health_check=list(HealthCheck),
            )
            def fuzz(case) -> None:
                case.call_and_validate(headers=AUTH, excluded_checks=LENIENT)
                case.call_and_validate(excluded_checks=LENIENT)

            fuzz()
    assert "POST /api/v1/missions" in fuzzed
    assert len(fuzzed) >= 12, fuzzed
