"""The files under deploy/, checked by the commands that use them.

- ``deploy/zenoh/`` is exactly what ``groundstation deploy init deploy/zenoh
  --vehicles uav-01,uav-02,uav-03 --placeholders`` writes, and Zenoh reads it;
- every command of ``deploy/compose.yaml`` parses with the program's own parser,
  and each service mounts only its own process's files;
- the systemd units' ``ExecStart`` lines, run as written (the install paths moved
  into the test's directory), bring up a router, the ground station and an agent
  that find each other.

What the access control allows and denies: tests/integration/test_deploy_access.py.
"""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import zenoh

from tests.conftest import REPO, Processes, free_port, wait_for
from tests.optional import skip_without

pytestmark = pytest.mark.integration

DEPLOY = REPO / "deploy"
ZENOH_DIR = DEPLOY / "zenoh"
EXAMPLE_VEHICLES = "uav-01,uav-02,uav-03"
SITE = "${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}"
"""Every compose mount's source starts so: no PI_SWARM_SITE, no start (never the
placeholder examples)."""
BIN = Path(sys.executable).parent


def _deploy_init(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "groundstation", "deploy", "init", *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        cwd=REPO,
    )


# --- the examples ---------------------------------------------------------------


def test_the_examples_are_deploy_inits_output(tmp_path: Path) -> None:
    out = tmp_path / "zenoh"
    result = _deploy_init(str(out), "--vehicles", EXAMPLE_VEHICLES, "--placeholders")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in ZENOH_DIR.iterdir()) == sorted(
        p.name for p in out.iterdir()
    )
    for generated in out.iterdir():
        assert (ZENOH_DIR / generated.name).read_bytes() == generated.read_bytes(), (
            f"deploy/zenoh/{generated.name}: regenerate with groundstation deploy "
            f"init deploy/zenoh --vehicles {EXAMPLE_VEHICLES} --placeholders"
        )


@pytest.mark.parametrize(
    "path", sorted(ZENOH_DIR.glob("*.json5")), ids=lambda p: p.name
)
def test_every_example_parses_with_scouting_off(path: Path) -> None:
    config = zenoh.Config.from_file(str(path))
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    mode = json.loads(config.get_json("mode"))
    assert mode == ("router" if path.name == "router.json5" else "client")


def test_the_examples_hold_placeholders_and_no_keys() -> None:
    assert not list(ZENOH_DIR.glob("*.key"))
    assert not list(ZENOH_DIR.glob("*.pem"))
    for line in (ZENOH_DIR / "credentials.txt").read_text().splitlines():
        user, password = line.split(":", 1)
        assert password == f"CHANGE-ME-{user}"


def test_deploy_init_refuses_the_checkout_and_existing_files(tmp_path: Path) -> None:
    inside = _deploy_init(str(REPO / "deploy" / "secrets"), "--vehicles", "uav-01")
    assert inside.returncode == 2
    assert "inside the git checkout" in inside.stderr
    examples = _deploy_init(str(ZENOH_DIR), "--vehicles", EXAMPLE_VEHICLES)
    assert examples.returncode == 2  # real secrets, even in the examples' place
    assert _deploy_init(str(tmp_path), "--vehicles", "uav-01").returncode == 0
    again = _deploy_init(str(tmp_path), "--vehicles", "uav-01")
    assert again.returncode == 2
    assert "--force" in again.stderr
    forced = _deploy_init(str(tmp_path), "--vehicles", "uav-01", "--force")
    assert forced.returncode == 0


def test_the_ca_key_is_written_only_when_asked(tmp_path: Path) -> None:
    plain = tmp_path / "plain"
    assert _deploy_init(str(plain), "--vehicles", "uav-01", "--tls").returncode == 0
    assert (plain / "ca.pem").is_file()
    assert not (plain / "ca.key").exists()
    assert plain.stat().st_mode & 0o777 == 0o700
    kept = tmp_path / "kept"
    result = _deploy_init(str(kept), "--vehicles", "uav-01", "--tls", "--keep-ca-key")
    assert result.returncode == 0, result.stderr
    assert (kept / "ca.key").stat().st_mode & 0o777 == 0o600
    refused = _deploy_init(
        str(tmp_path / "x"),
        "--vehicles",
        "uav-01",
        "--insecure-usrpwd",
        "--keep-ca-key",
    )
    assert refused.returncode == 2
    assert "--keep-ca-key needs TLS" in refused.stderr


def test_tls_is_the_default_and_passwords_are_asked_for(tmp_path: Path) -> None:
    tls = tmp_path / "tls"
    assert _deploy_init(str(tls), "--vehicles", "uav-01").returncode == 0
    router = zenoh.Config.from_file(str(tls / "router.json5"))
    assert json.loads(router.get_json("listen/endpoints"))[0].startswith("tls/")
    assert not (tls / "credentials.txt").exists()
    assert {"router.pem", "api.pem", "gs.pem", "uav-01.pem"} <= {
        p.name for p in tls.iterdir()
    }
    plain = tmp_path / "plain"
    result = _deploy_init(str(plain), "--vehicles", "uav-01", "--insecure-usrpwd")
    assert result.returncode == 0, result.stderr
    assert (plain / "credentials.txt").is_file()
    assert not list(plain.glob("*.pem"))
    both = _deploy_init(
        str(tmp_path / "both"), "--vehicles", "uav-01", "--tls", "--insecure-usrpwd"
    )
    assert both.returncode == 2


def test_gitignore_covers_a_deployments_secrets() -> None:
    names = [
        "site/credentials.txt",
        "site/router.key",
        "site/gs.pem",
        "deploy/secrets/groundstation.json5",
    ]
    result = subprocess.run(
        ["git", "check-ignore", "--no-index", *names],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )
    assert result.stdout.split() == names


# --- compose ---------------------------------------------------------------------


def _compose() -> dict[str, Any]:
    import yaml

    loaded: dict[str, Any] = yaml.safe_load((DEPLOY / "compose.yaml").read_text())
    return loaded


def _volume(spec: str) -> tuple[str, str]:
    """(source, target) of a compose volume ``SOURCE:TARGET[:ro]``; the source may
    hold a ``${VAR:-default}``."""
    source, target = spec.removesuffix(":ro").rsplit(":", 1)
    return source, target


def _parse_command(argv: list[str]) -> Any:
    """Parse a service's command line with its program's own parser."""
    if argv[0] == "groundstation":
        from groundstation.cli import _parser

        return _parser().parse_args(argv[1:])
    if argv[0] == "vehicle-agent":
        from vehicle_agent.__main__ import build_parser

        return build_parser().parse_args(argv[1:])
    assert argv[:3] == ["python", "-m", "web"], argv
    from web.__main__ import parse_args

    return parse_args(argv[3:])


_COMPOSE_SITE = ("--install-dir", "/etc/pi-swarm/zenoh", "--api-host", "groundstation")
"""How compose.yaml's header says to write its site."""


def _own_files(name: str) -> set[str]:
    """What the service's process may read of a TLS site: its config, its
    certificate and key, the CA's certificate."""
    process = {"router": "router", "groundstation": "gs", "web": "web"}.get(
        name, name.removeprefix("agent-")
    )
    config = {
        "router": "router.json5",
        "groundstation": "groundstation.json5",
        "web": "web.json5",
    }.get(name, f"{name}.json5")
    own = {config, f"{process}.pem", f"{process}.key", "ca.pem"}
    if name == "groundstation":
        own |= {"api.pem", "api.key"}
    return {f"/etc/pi-swarm/zenoh/{f}" for f in own}


def test_compose_services_run_the_programs_with_their_own_config_only(
    tmp_path: Path,
) -> None:
    site = tmp_path / "site"
    written = _deploy_init(str(site), "--vehicles", EXAMPLE_VEHICLES, *_COMPOSE_SITE)
    assert written.returncode == 0, written.stderr
    services = _compose()["services"]
    assert set(services) == {
        "router",
        "groundstation",
        "agent-uav-01",
        "agent-uav-02",
        "agent-uav-03",
        "web",
    }
    for name, service in services.items():
        argv = shlex.split(service["command"])
        args = _parse_command(argv)
        config = Path(str(args.zenoh_config))
        volumes = dict(_volume(v)[::-1] for v in service["volumes"])
        allowed = _own_files(name)
        assert str(config) in allowed, name
        if name == "router":
            assert argv[:2] == ["groundstation", "router"]
        else:
            assert "--mode" not in argv, name  # the config's client mode applies
            assert "--connect" not in argv, name  # the config's router endpoint
        if name == "groundstation":
            allowed.add("/var/lib/pi-swarm/missions")
        assert set(volumes) == allowed, name
        for target, source in volumes.items():
            if not target.startswith("/etc/pi-swarm/zenoh/"):
                continue
            assert source.startswith(SITE), f"{name}: {source} is not under the site"
            assert (site / source.removeprefix(SITE + "/")).is_file(), source
            # the config names the files where the service mounts them
            if target.endswith((".pem", ".key")):
                assert target in (site / Path(str(config)).name).read_text() or (
                    target.endswith(("api.pem", "api.key"))
                ), f"{name}: {target} is not what its config reads"
        build = service["build"]
        assert build["context"] == ".."
        assert build["dockerfile"] == "deploy/Dockerfile"
    web = _parse_command(shlex.split(services["web"]["command"]))
    assert web.host == "0.0.0.0"
    assert web.api_url == "https://groundstation:8000"
    assert str(web.api_ca_file) == "/etc/pi-swarm/zenoh/ca.pem"
    assert "environment" not in services["web"], "the UI holds no token"
    serve = _parse_command(shlex.split(services["groundstation"]["command"]))
    assert serve.api_host == "0.0.0.0"
    env = services["groundstation"]["environment"]
    assert env["GS_API_TLS_CERT_FILE"] == "/etc/pi-swarm/zenoh/api.pem"
    assert env["GS_API_TLS_KEY_FILE"] == "/etc/pi-swarm/zenoh/api.key"
    from cryptography import x509

    api = x509.load_pem_x509_certificate((site / "api.pem").read_bytes())
    names = api.extensions.get_extension_for_class(x509.SubjectAlternativeName)
    assert "groundstation" in names.value.get_values_for_type(x509.DNSName)


def test_the_image_installs_this_checkout_not_pypi() -> None:
    text = (DEPLOY / "Dockerfile").read_text()
    assert "COPY . /src" in text
    assert 'pip install --no-cache-dir "/src[${EXTRAS}]"' in text
    ignored = (REPO / ".dockerignore").read_text().split()
    assert {".venv", ".git", "*.key", "*.pem", "credentials.txt"} <= set(ignored)


def test_compose_file_is_valid() -> None:
    docker = shutil.which("docker")
    plugin = docker is not None and (
        subprocess.run(
            [docker, "compose", "version"], capture_output=True, timeout=30, check=False
        ).returncode
        == 0
    )
    if not plugin:
        skip_without("docker-compose", "the docker compose plugin is not installed")
    env = {**os.environ, "PI_SWARM_API_TOKEN": "compose-config-check-token"}
    env.pop("PI_SWARM_SITE", None)

    def config(**extra: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [str(docker), "compose", "-f", str(DEPLOY / "compose.yaml"), "config"],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
            env={**env, **extra},
        )

    refused = config()
    assert refused.returncode != 0, "compose started without a site"
    assert "PI_SWARM_SITE" in refused.stderr
    result = config(PI_SWARM_SITE="/nonexistent/site")  # compose checks no file
    assert result.returncode == 0, result.stderr


# --- systemd, run as written -----------------------------------------------------


def _unit(name: str) -> tuple[list[str], dict[str, str]]:
    """A unit's ExecStart (``%i`` = uav-01) and its Environment= settings."""
    text = (DEPLOY / "systemd" / name).read_text()
    for section in ("[Unit]", "[Service]", "[Install]"):
        assert section in text
    lines = text.splitlines()
    exec_start = next(line for line in lines if line.startswith("ExecStart="))
    env = dict(
        line.removeprefix("Environment=").split("=", 1)
        for line in lines
        if line.startswith("Environment=")
    )
    argv = shlex.split(exec_start.removeprefix("ExecStart=").replace("%i", "uav-01"))
    return argv, env


def _moved(text: str, site: Path, state: Path) -> str:
    """The unit's install paths moved into the test's directories."""
    text = text.replace("/opt/pi-swarm/bin/", f"{BIN}/")
    text = text.replace("/etc/pi-swarm/zenoh", str(site))
    return re.sub(r"/var/(lib|cache)/pi-swarm", str(state), text)


def test_the_units_run_the_programs_with_their_configs_only() -> None:
    router, _ = _unit("zenoh-router.service")
    assert router[1:] == [
        "router",
        "--zenoh-config",
        "/etc/pi-swarm/zenoh/router.json5",
    ]
    serve, env = _unit("groundstation.service")
    assert serve[1:] == [
        "serve",
        "--zenoh-config",
        "/etc/pi-swarm/zenoh/groundstation.json5",
    ]
    assert env["GS_API_TOKEN_FILE"].startswith("/var/lib/pi-swarm/")
    agent, env = _unit("vehicle-agent@.service")
    assert agent[1:] == [
        "--id",
        "uav-01",
        "--zenoh-config",
        "/etc/pi-swarm/zenoh/agent-uav-01.json5",
    ]
    assert env["AGENT_BACKEND"] in ("sim", "mavlink")


def test_the_units_exec_start_lines_bring_up_a_swarm(
    tmp_path: Path, processes: Processes
) -> None:
    port = free_port()
    site = tmp_path / "site"
    state = tmp_path / "state"
    state.mkdir()
    endpoint = f"tcp/127.0.0.1:{port}"
    result = _deploy_init(
        str(site),
        "--vehicles",
        "uav-01",
        "--router-endpoint",
        endpoint,
        "--listen",
        endpoint,
    )
    assert result.returncode == 0, result.stderr
    api_port = free_port()
    started = {}
    for unit, extra_env in (
        ("zenoh-router.service", {}),
        ("groundstation.service", {"GS_API_PORT": str(api_port)}),
        # no autopilot here: the unit's other backend
        ("vehicle-agent@.service", {"AGENT_BACKEND": "sim"}),
    ):
        argv, env = _unit(unit)
        argv = [_moved(a, site, state) for a in argv]
        env = {k: _moved(v, site, state) for k, v in env.items()} | extra_env
        # numba's cache of this checkout: a cold one compiles for minutes here
        env.pop("NUMBA_CACHE_DIR", None)
        # Processes runs sys.executable: the console script is a Python file
        started[unit] = processes.start(unit, *argv, env=env)
        if unit == "zenoh-router.service":
            wait_for(
                lambda: "listening on" in processes.log("zenoh-router.service"),
                30,
                "the router to listen",
            )
    import httpx

    from web.api_client import tls_verify

    # the unit serves the API over HTTPS, with the site's certificate
    client = httpx.Client(
        base_url=f"https://127.0.0.1:{api_port}",
        timeout=5.0,
        verify=tls_verify(site / "ca.pem"),
    )

    def uav01_alive() -> bool:
        for unit, proc in started.items():
            assert proc.poll() is None, processes.log(unit)
        if not token_file.exists():
            return False
        token = token_file.read_text().strip()
        try:
            response = client.get(
                "/api/v1/vehicles", headers={"Authorization": f"Bearer {token}"}
            )
        except httpx.HTTPError:
            return False
        vehicles = response.json() if response.status_code == 200 else []
        return any(
            v["vehicle_id"] == "uav-01"
            and v["alive"]
            and v["state_age_s"] is not None
            and v["state_age_s"] < 2.0
            for v in vehicles
        )

    token_file = state / "api-token"  # the unit's GS_API_TOKEN_FILE, generated
    wait_for(uav01_alive, 80, "uav-01 alive with fresh states in the API")
    assert token_file.stat().st_mode & 0o777 == 0o600
