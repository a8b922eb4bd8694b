"""The three programs' settings: flags over environment over defaults, and the
Zenoh config they build (a JSON5 file first, the set fields over it).

Each program is driven through its own parser, the way its ``main`` does it; the
``zenoh.Config`` is built and inspected without opening a session.
"""

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from pydantic import BaseModel

from groundstation.cli import _parser, _router_endpoints, _serve_settings
from groundstation.protocol.settings import ZenohSettings, given_flags
from groundstation.protocol.zenoh_config import zenoh_config
from groundstation.settings import GroundstationSettings
from vehicle_agent.__main__ import build_parser
from vehicle_agent.settings import AgentSettings
from web.__main__ import parse_args
from web.settings import WebSettings

Build = Callable[[list[str]], ZenohSettings]


def _groundstation(argv: list[str]) -> ZenohSettings:
    return _serve_settings(_parser().parse_args(["serve", *argv]))


def _web(argv: list[str]) -> ZenohSettings:
    return parse_args(argv)


def _agent(argv: list[str]) -> ZenohSettings:
    return AgentSettings(**given_flags(build_parser().parse_args(argv), AgentSettings))


PROGRAMS = [
    pytest.param(_groundstation, "GS_", id="groundstation"),
    pytest.param(_web, "WEB_", id="web"),
    pytest.param(_agent, "AGENT_", id="agent"),
]


def _get(config: object, path: str) -> object:
    return json.loads(config.get_json(path))  # type: ignore[attr-defined]


@pytest.fixture
def client_file(tmp_path: Path) -> Path:
    path = tmp_path / "client.json5"
    path.write_text(
        '{\n  mode: "client",  // a comment: JSON5\n'
        '  connect: { endpoints: ["tcp/10.0.0.9:7447"] },\n}\n'
    )
    return path


@pytest.mark.parametrize(
    "settings", [GroundstationSettings, WebSettings, AgentSettings]
)
def test_every_program_has_the_one_zenoh_settings_type(
    settings: type[BaseModel],
) -> None:
    assert issubclass(settings, ZenohSettings)
    assert set(ZenohSettings.model_fields) <= set(settings.model_fields)


@pytest.mark.parametrize(("build", "prefix"), PROGRAMS)
def test_zenoh_variables_are_honoured_without_flags(
    build: Build, prefix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(f"{prefix}NAMESPACE", "team-b")
    monkeypatch.setenv(f"{prefix}MODE", "client")
    monkeypatch.setenv(f"{prefix}CONNECT", '["tcp/10.0.0.1:7447"]')
    settings = build([])
    assert settings.namespace == "team-b"
    assert settings.keys().root == "team-b/v1"
    assert settings.mode == "client"
    assert settings.connect == ["tcp/10.0.0.1:7447"]


@pytest.mark.parametrize(("build", "prefix"), PROGRAMS)
def test_a_flag_beats_its_variable_and_leaves_the_others(
    build: Build, prefix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(f"{prefix}NAMESPACE", "team-b")
    monkeypatch.setenv(f"{prefix}MODE", "client")
    monkeypatch.setenv(f"{prefix}CONNECT", '["tcp/10.0.0.1:7447"]')
    settings = build(
        ["--namespace", "team-c", "--connect", "tcp/10.0.0.2:7447", "--mode", "peer"]
    )
    assert settings.namespace == "team-c"
    assert settings.mode == "peer"
    assert settings.connect == ["tcp/10.0.0.2:7447"]
    assert build(["--namespace", "team-c"]).mode == "client"


@pytest.mark.parametrize(("build", "prefix"), PROGRAMS)
def test_without_file_or_mode_a_process_is_a_peer_without_scouting(
    build: Build, prefix: str
) -> None:
    del prefix
    config = zenoh_config(build(["--listen", "tcp/127.0.0.1:0"]).endpoints())
    assert _get(config, "mode") == "peer"
    assert _get(config, "scouting/multicast/enabled") is False
    assert _get(config, "listen/endpoints") == ["tcp/127.0.0.1:0"]


@pytest.mark.parametrize(("build", "prefix"), PROGRAMS)
def test_the_config_files_mode_applies_when_no_mode_is_given(
    build: Build, prefix: str, client_file: Path
) -> None:
    del prefix
    config = zenoh_config(build(["--zenoh-config", str(client_file)]).endpoints())
    assert _get(config, "mode") == "client"
    assert _get(config, "connect/endpoints") == ["tcp/10.0.0.9:7447"]


@pytest.mark.parametrize(("build", "prefix"), PROGRAMS)
def test_a_mode_flag_or_variable_beats_the_config_file(
    build: Build, prefix: str, client_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    argv = ["--zenoh-config", str(client_file)]
    config = zenoh_config(build([*argv, "--mode", "peer"]).endpoints())
    assert _get(config, "mode") == "peer"
    assert _get(config, "connect/endpoints") == ["tcp/10.0.0.9:7447"]
    monkeypatch.setenv(f"{prefix}MODE", "peer")
    monkeypatch.setenv(f"{prefix}CONNECT", '["tcp/10.0.0.3:7447"]')
    config = zenoh_config(build(argv).endpoints())
    assert _get(config, "mode") == "peer"
    assert _get(config, "connect/endpoints") == ["tcp/10.0.0.3:7447"]


@pytest.mark.parametrize(("build", "prefix"), PROGRAMS)
def test_the_config_file_can_come_from_the_environment(
    build: Build, prefix: str, client_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(f"{prefix}ZENOH_CONFIG", str(client_file))
    config = zenoh_config(build([]).endpoints())
    assert _get(config, "mode") == "client"


def test_serve_honours_the_gs_variables_of_the_api(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("GS_API_PORT", "8100")
    monkeypatch.setenv("GS_API_TOKEN", "secret")
    monkeypatch.setenv("GS_PLANNER_MODE", "swarm")
    monkeypatch.setenv("GS_RATE_HZ", "20")
    settings = _serve_settings(_parser().parse_args(["serve"]))
    assert (settings.api_port, settings.api_token) == (8100, "secret")
    assert (settings.planner_mode, settings.rate_hz) == ("swarm", 20.0)
    settings = _serve_settings(
        _parser().parse_args(["serve", "--port", "8200", "--host", "0.0.0.0"])
    )
    assert (settings.api_host, settings.api_port) == ("0.0.0.0", 8200)
    assert settings.api_token == "secret"
    assert settings.planner_mode == "swarm"


def test_a_token_on_the_command_line_is_refused_with_where_it_goes(capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        _parser().parse_args(["serve", "--api-token", "s3cret-token"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--api-token would put the secret on the command line" in err
    assert "GS_API_TOKEN" in err
    assert "--api-token-file" in err


def test_a_generated_token_is_kept_in_the_state_dir_and_never_named(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:
    from groundstation.settings import GroundstationSettings

    monkeypatch.delenv("GS_API_TOKEN", raising=False)
    monkeypatch.delenv("GS_API_TOKEN_FILE", raising=False)
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    token, origin = GroundstationSettings().resolved_token()
    path = tmp_path / "pi-swarm" / "api-token"
    assert path.read_text().strip() == token
    assert path.stat().st_mode & 0o777 == 0o600
    assert token not in origin
    assert str(path) in origin
    again, origin = GroundstationSettings().resolved_token()
    assert again == token, "a restart keeps the operators' token"
    assert origin == f"from file {path}"


def test_the_web_flags_reach_their_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WEB_PORT", "8181")
    monkeypatch.setenv("WEB_API_URL", "http://gs:8000")
    settings = parse_args(["--render-rate", "5"])
    assert (settings.port, settings.api_url) == (8181, "http://gs:8000")
    assert settings.render_rate_hz == 5.0
    settings = parse_args(["--port", "9000", "--api", "http://other:8000"])
    assert (settings.port, settings.api_url) == (9000, "http://other:8000")


def test_invalid_web_settings_exit_with_a_clear_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as exc:
        parse_args(["--connect", "127.0.0.1:7447"])
    assert exc.value.code == 2
    assert "invalid locator" in capsys.readouterr().err


def test_the_router_listens_where_its_config_file_says(tmp_path: Path) -> None:
    path = tmp_path / "router.json5"
    path.write_text('{ mode: "router", listen: { endpoints: ["tcp/0.0.0.0:7555"] } }')
    endpoints = _router_endpoints(
        _parser().parse_args(["router", "--zenoh-config", str(path)])
    )
    config = zenoh_config(endpoints)
    assert _get(config, "mode") == "router"
    assert _get(config, "listen/endpoints") == ["tcp/0.0.0.0:7555"]
    endpoints = _router_endpoints(
        _parser().parse_args(
            ["router", "--zenoh-config", str(path), "--listen", "tcp/127.0.0.1:7556"]
        )
    )
    assert _get(zenoh_config(endpoints), "listen/endpoints") == ["tcp/127.0.0.1:7556"]


def test_the_router_without_a_file_listens_on_the_loopback_default() -> None:
    config = zenoh_config(_router_endpoints(_parser().parse_args(["router"])))
    assert _get(config, "mode") == "router"
    assert _get(config, "listen/endpoints") == ["tcp/127.0.0.1:7447"]


def test_the_api_certificate_and_key_go_together(tmp_path) -> None:
    from pydantic import ValidationError

    from groundstation.settings import GroundstationSettings

    with pytest.raises(ValidationError, match="go together"):
        GroundstationSettings(api_tls_cert_file=tmp_path / "api.pem")
    both = GroundstationSettings(
        api_tls_cert_file=tmp_path / "api.pem", api_tls_key_file=tmp_path / "api.key"
    )
    assert both.api_scheme() == "https"
    assert GroundstationSettings().api_scheme() == "http"


def test_an_empty_certificate_variable_means_plain_http(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from groundstation.settings import GroundstationSettings

    monkeypatch.setenv("GS_API_TLS_CERT_FILE", "")
    monkeypatch.setenv("GS_API_TLS_KEY_FILE", "")
    assert GroundstationSettings().api_scheme() == "http"
