"""``groundstation deploy init DIR``: a deployment's Zenoh configs and secrets.

Writes into DIR, for the ground station (process ``gs``), the UI (``web``),
each vehicle (``uav-07``, ...) and each planner shard (``shard-a``, ...):

==========================  =====  ==================================================
file                        mode   what
==========================  =====  ==================================================
``router.json5``            0644   the router: listen endpoint, authentication, the
                                   access control of ``acl`` (deny by default), the
                                   per-vehicle message size limits of ``limits``
``groundstation.json5``     0600   client config of ``groundstation serve``
``web.json5``               0600   client config of ``python -m web``
``agent-<id>.json5``        0600   client config of ``vehicle-agent --id <id>``
``planner-shard-S.json5``   0600   with ``--shards``: client config of
                                   ``groundstation planner-shard --shard S``
                                   (process ``shard-S``)
``ca.pem``                  0644   the CA that signed every certificate
``router.pem/.key``         0600   the router's certificate
``<name>.pem/.key``         0600   each process's certificate, common name =
                                   process name
``api.pem/.key``            0600   the REST API's server certificate (``serve
                                   --api-tls-cert/--api-tls-key``) for
                                   ``--api-host`` (default: the router's host)
``ca.key``                  0600   with ``--keep-ca-key`` only: the CA's key
                                   (nothing reads it; keep it offline, or re-run
                                   ``init --force`` for a new CA)
``credentials.txt``         0600   instead of the certificates, with
                                   ``--insecure-usrpwd`` (passwords over plain
                                   TCP): the router's ``user:password``
                                   dictionary, one random password per process
==========================  =====  ==================================================

Every client config is ``mode: "client"`` with the router's endpoint, multicast
scouting off and the process's own credential: its certificate for mutual TLS
(the router names it by the certificate's common name; clients verify the router
against the CA and by name), or with ``--insecure-usrpwd`` a ``usrpwd`` user
named after the process. Paths inside the configs point into ``--install-dir``,
where the processes read the files (default: DIR itself). DIR is made (or
narrowed to) mode 0700: its files are one deployment's secrets, for the account
that runs its processes.

The repository's ``deploy/zenoh/`` is this command's output with
``--placeholders`` (fixed ``CHANGE-ME-...`` passwords, paths under
``/etc/pi-swarm/zenoh``); any other DIR inside a git checkout is refused, so that a
deployment's secrets are never committed.
"""

import argparse
import json
import os
import secrets
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groundstation.deploy.acl import (
    GROUNDSTATION,
    STANDBY,
    WEB,
    SubjectAttribute,
    access_control,
    check_shards,
    check_vehicle_ids,
    shard_process,
)
from groundstation.deploy.limits import router_limits
from groundstation.protocol import DEFAULT_NAMESPACE, Keys

DEFAULT_ROUTER_ENDPOINT = "tcp/router:7447"
"""Where clients find the router by default: the compose service ``router``."""
SYSTEM_DIR = Path("/etc/pi-swarm/zenoh")
"""Where the compose services and the systemd units read the files."""
EXAMPLES_DIR = Path("deploy") / "zenoh"
"""The examples' directory, relative to the checkout."""
CREDENTIALS = "credentials.txt"
ROUTER_CONFIG = "router.json5"
PASSWORD_BYTES = 24
"""Random bytes of each password (URL-safe base64: 32 characters)."""

JSON5_WIDTH = 80
"""Lists and objects that fit in this many columns are written on one line."""

SESSION_LEASE_MS = 2000
"""The Zenoh session lease of the router and the ground stations [ms] (Zenoh's
default is 10 s), with a keep-alive every quarter of it: the router drops a
process that went silent after this long. A leader whose host is cut off loses
its token then and its standby takes over, well before the agents' link-lost
failsafe would land the vehicles (5 s without setpoints); they hold meanwhile.
(The router's own lease decides: with only the clients' shortened, a cut leader
was dropped after 4.8 s, with the router's too after 2.7 s.)"""

SECRET_MODE = 0o600
PUBLIC_MODE = 0o644
SITE_MODE = 0o700
"""The deployment's directory: its owner alone lists and reads it."""


class DeployError(Exception):
    """The deployment cannot be written as asked; the message says why."""


@dataclass(frozen=True)
class DeployOptions:
    """What ``deploy init`` writes; see the module docstring."""

    directory: Path
    vehicle_ids: tuple[str, ...]
    namespace: str = DEFAULT_NAMESPACE
    router_endpoint: str = DEFAULT_ROUTER_ENDPOINT
    listen: str | None = None
    """The router's listen endpoint; None: the endpoint's port on all interfaces."""
    tls: bool = False
    placeholders: bool = False
    install_dir: Path | None = None
    """None: ``SYSTEM_DIR`` with placeholders, else ``directory`` (absolute)."""
    force: bool = False
    standby: bool = False
    """Also a second ground station, the hot standby (``gs-standby``)."""
    shards: tuple[str, ...] = ()
    """Planner shards (``groundstation planner-shard --shard S``), by name."""
    keep_ca_key: bool = False
    """With ``tls``: write the CA's private key too (``ca.key``)."""
    api_hosts: tuple[str, ...] = ()
    """With ``tls``: the names of the REST API's certificate; empty: the router's
    host (and localhost)."""

    def protocol(self) -> str:
        return "tls" if self.tls else "tcp"

    def client_endpoint(self) -> str:
        """``--router-endpoint`` with the protocol of the deployment."""
        _, address = _split_locator(self.router_endpoint)
        return f"{self.protocol()}/{address}"

    def router_host(self) -> str:
        _, address = _split_locator(self.router_endpoint)
        host, _, _ = address.rpartition(":")
        return host.strip("[]")

    def listen_endpoint(self) -> str:
        if self.listen is not None:
            _, address = _split_locator(self.listen)
            return f"{self.protocol()}/{address}"
        _, address = _split_locator(self.router_endpoint)
        _, _, port = address.rpartition(":")
        return f"{self.protocol()}/0.0.0.0:{port}"

    def runtime_dir(self) -> Path:
        if self.install_dir is not None:
            return self.install_dir
        return SYSTEM_DIR if self.placeholders else self.directory.resolve()


@dataclass
class _Files:
    """File name -> (content, mode), in the order they are written."""

    entries: dict[str, tuple[bytes, int]] = field(default_factory=dict)

    def add(self, name: str, content: bytes, mode: int) -> None:
        self.entries[name] = (content, mode)


def _split_locator(locator: str) -> tuple[str, str]:
    protocol, sep, address = locator.partition("/")
    host, colon, port = address.rpartition(":")
    if not sep or not colon or not host or not port.isdigit():
        raise DeployError(f"invalid endpoint {locator!r}: expected e.g. tcp/HOST:7447")
    if protocol not in ("tcp", "tls"):
        raise DeployError(f"endpoint {locator!r}: use tcp/ or tls/")
    return protocol, address


def agent_config_name(vehicle_id: str) -> str:
    return f"agent-{vehicle_id}.json5"


def shard_config_name(shard: str) -> str:
    return f"planner-shard-{shard}.json5"


def client_config_names(
    vehicle_ids: Sequence[str], standby: bool = False, shards: Sequence[str] = ()
) -> dict[str, str]:
    """Process name -> its client config's file name."""
    names = {GROUNDSTATION: "groundstation.json5"}
    if standby:
        names[STANDBY] = "groundstation-standby.json5"
    names[WEB] = "web.json5"
    names.update({v: agent_config_name(v) for v in vehicle_ids})
    names.update({shard_process(s): shard_config_name(s) for s in shards})
    return names


def _json5_value(value: Any, indent: int, used: int = 0) -> str:
    """JSON5 with bare keys: a list or object on one line where it fits in
    ``JSON5_WIDTH`` columns (``indent`` + ``used`` already taken), else one item
    per line, ``indent`` + 2 deep."""
    if isinstance(value, dict):
        items = [
            f"{k}: {_json5_value(v, indent + 2, len(k) + 2)}" for k, v in value.items()
        ]
        flat = "{ " + ", ".join(items) + " }" if items else "{}"
        brackets = "{}"
    elif isinstance(value, list):
        items = [_json5_value(v, indent + 2) for v in value]
        flat = "[" + ", ".join(items) + "]"
        brackets = "[]"
    else:
        return json.dumps(value)
    if indent + used + len(flat) <= JSON5_WIDTH and "\n" not in flat:
        return flat
    pad = " " * (indent + 2)
    inner = "".join(f"{pad}{item},\n" for item in items)
    return f"{brackets[0]}\n{inner}{' ' * indent}{brackets[1]}"


def _json5(header: str, config: dict[str, Any]) -> bytes:
    comment = "".join(f"// {line}".rstrip() + "\n" for line in header.splitlines())
    return (comment + _json5_value(config, 0) + "\n").encode()


def _password(opts: DeployOptions, name: str) -> str:
    if opts.placeholders:
        return f"CHANGE-ME-{name}"
    return secrets.token_urlsafe(PASSWORD_BYTES)


def _scouting() -> dict[str, Any]:
    return {"multicast": {"enabled": False}, "gossip": {"enabled": False}}


def _router_config(opts: DeployOptions, attribute: SubjectAttribute) -> dict[str, Any]:
    where = opts.runtime_dir()
    transport: dict[str, Any]
    if opts.tls:
        transport = {
            "link": {
                "protocols": ["tls"],
                "tls": {
                    "root_ca_certificate": str(where / "ca.pem"),
                    "listen_private_key": str(where / "router.key"),
                    "listen_certificate": str(where / "router.pem"),
                    "enable_mtls": True,
                },
            }
        }
    else:
        transport = {"auth": {"usrpwd": {"dictionary_file": str(where / CREDENTIALS)}}}
    transport.setdefault("link", {})["tx"] = {
        "lease": SESSION_LEASE_MS,
        "keep_alive": 4,
    }
    return {
        "mode": "router",
        "listen": {"endpoints": [opts.listen_endpoint()]},
        "scouting": _scouting(),
        "transport": transport,
        "access_control": access_control(
            Keys(opts.namespace),
            opts.vehicle_ids,
            attribute,
            opts.standby,
            opts.shards,
        ),
        **router_limits(Keys(opts.namespace), opts.vehicle_ids),
    }


def _client_config(
    opts: DeployOptions, name: str, password: str | None
) -> dict[str, Any]:
    where = opts.runtime_dir()
    transport: dict[str, Any]
    if password is None:
        transport = {
            "link": {
                "tls": {
                    "root_ca_certificate": str(where / "ca.pem"),
                    "connect_private_key": str(where / f"{name}.key"),
                    "connect_certificate": str(where / f"{name}.pem"),
                    "enable_mtls": True,
                    "verify_name_on_connect": True,
                }
            }
        }
    else:
        transport = {"auth": {"usrpwd": {"user": name, "password": password}}}
    if name in (GROUNDSTATION, STANDBY) or name in map(shard_process, opts.shards):
        link = transport.setdefault("link", {})
        link["tx"] = {"lease": SESSION_LEASE_MS, "keep_alive": 4}
    return {
        "mode": "client",
        "connect": {"endpoints": [opts.client_endpoint()]},
        "scouting": _scouting(),
        "transport": transport,
    }


_COMMANDS = {
    GROUNDSTATION: "groundstation serve --zenoh-config {file}",
    STANDBY: "groundstation serve --zenoh-config {file}  (the hot standby)",
    WEB: "python -m web --zenoh-config {file}",
}


def _command(opts: DeployOptions, name: str) -> str:
    """The process's command line, ``{file}`` for its client config."""
    if name in _COMMANDS:
        return _COMMANDS[name]
    for shard in opts.shards:
        if name == shard_process(shard):
            return (
                f"groundstation planner-shard --shard {shard} --zenoh-config {{file}}"
            )
    return f"vehicle-agent --id {name} --backend sim|mavlink --zenoh-config {{file}}"


def _client_header(opts: DeployOptions, name: str, file_name: str) -> str:
    path = opts.runtime_dir() / file_name
    command = _command(opts, name).format(file=path)
    how = "its certificate (CN)" if opts.tls else "its user name"
    return (
        f"Zenoh client session of process {name!r} (groundstation deploy init).\n"
        f"  {command}\n"
        f"The router names it by {how}; its rules are in router.json5.\n"
        + _SECRET_NOTE[opts.placeholders]
    )


_SECRET_NOTE = {
    False: "Secret: keep mode 0600, never commit.",
    True: "Example: the password is a placeholder; a real deployment's files come "
    "from\n`groundstation deploy init DIR` with DIR outside the checkout.",
}


def _router_header(opts: DeployOptions) -> str:
    path = opts.runtime_dir() / ROUTER_CONFIG
    how = (
        "mutual TLS: each process's certificate common name is its subject"
        if opts.tls
        else f"usrpwd against {CREDENTIALS}: each process's user name is its subject"
    )
    return (
        "Zenoh router of a pi-swarm deployment (groundstation deploy init).\n"
        f"  groundstation router --zenoh-config {path}\n"
        f"Authentication: {how}.\n"
        "Access control: default deny; one policy per process (gs, web, each "
        "vehicle,\neach planner shard), checked on ingress and egress of every "
        "session;\nsee groundstation/deploy/acl.py."
    )


def deployment_files(opts: DeployOptions) -> dict[str, tuple[bytes, int]]:
    """File name -> (content, mode) of the deployment, nothing written yet.

    Raises:
        DeployError: the options contradict each other or a value is invalid.
    """
    try:
        check_vehicle_ids(opts.vehicle_ids)
        check_shards(opts.shards, opts.vehicle_ids)
        Keys(opts.namespace)
    except ValueError as exc:
        raise DeployError(str(exc)) from None
    if opts.tls and opts.placeholders:
        raise DeployError("--placeholders writes no keys: leave out --tls")
    if opts.keep_ca_key and not opts.tls:
        raise DeployError(
            "--keep-ca-key needs TLS: --insecure-usrpwd makes no CA to keep"
        )
    opts.client_endpoint()
    opts.listen_endpoint()
    files = _Files()
    names = client_config_names(opts.vehicle_ids, opts.standby, opts.shards)
    attribute: SubjectAttribute = "cert_common_names" if opts.tls else "usernames"
    files.add(
        ROUTER_CONFIG,
        _json5(_router_header(opts), _router_config(opts, attribute)),
        PUBLIC_MODE,
    )
    passwords: dict[str, str | None] = {}
    if opts.tls:
        passwords = dict.fromkeys(names)
    else:
        passwords = {name: _password(opts, name) for name in names}
        lines = "".join(f"{name}:{pw}\n" for name, pw in passwords.items())
        files.add(CREDENTIALS, lines.encode(), SECRET_MODE)
    for name, file_name in names.items():
        config = _client_config(opts, name, passwords[name])
        files.add(
            file_name,
            _json5(_client_header(opts, name, file_name), config),
            SECRET_MODE,
        )
    if opts.tls:
        _add_certificates(files, opts, list(names))
    return files.entries


def _add_certificates(files: _Files, opts: DeployOptions, names: list[str]) -> None:
    from groundstation.deploy.tls import CertificateAuthority

    ca = CertificateAuthority()
    files.add("ca.pem", ca.key_pair.certificate_pem, PUBLIC_MODE)
    if opts.keep_ca_key:
        files.add("ca.key", ca.key_pair.private_key_pem, SECRET_MODE)
    hosts = tuple(dict.fromkeys((opts.router_host(), "localhost")))
    router = ca.issue("router", hosts)
    files.add("router.pem", router.certificate_pem, SECRET_MODE)
    files.add("router.key", router.private_key_pem, SECRET_MODE)
    api_hosts = tuple(dict.fromkeys((*(opts.api_hosts or hosts), "localhost")))
    api = ca.issue("api", api_hosts)
    files.add("api.pem", api.certificate_pem, SECRET_MODE)
    files.add("api.key", api.private_key_pem, SECRET_MODE)
    for name in names:
        pair = ca.issue(name)
        files.add(f"{name}.pem", pair.certificate_pem, SECRET_MODE)
        files.add(f"{name}.key", pair.private_key_pem, SECRET_MODE)


def _git_checkout(path: Path) -> Path | None:
    for parent in (path, *path.parents):
        if (parent / ".git").exists():
            return parent
    return None


def check_directory(opts: DeployOptions) -> None:
    """Refuse a DIR inside a git checkout, except the examples with placeholders.

    Raises:
        DeployError: DIR is inside a checkout (or is not a directory).
    """
    target = opts.directory.resolve()
    if target.exists() and not target.is_dir():
        raise DeployError(f"{opts.directory} is not a directory")
    checkout = _git_checkout(target)
    if checkout is None:
        return
    if opts.placeholders and target == checkout / EXAMPLES_DIR:
        return
    raise DeployError(
        f"{opts.directory} is inside the git checkout {checkout}: a deployment's "
        "secrets must never be committed; write them elsewhere (the examples: "
        f"{EXAMPLES_DIR} with --placeholders)"
    )


def write_deployment(opts: DeployOptions) -> list[Path]:
    """Write the deployment's files into ``opts.directory``; their paths.

    Raises:
        DeployError: see ``check_directory`` and ``deployment_files``; or a file
            exists and ``opts.force`` is false (then nothing is written).
        OSError: a file cannot be written.
    """
    check_directory(opts)
    files = deployment_files(opts)
    directory = opts.directory
    existing = [name for name in files if (directory / name).exists()]
    if existing and not opts.force:
        raise DeployError(
            f"{directory} already holds {', '.join(existing)}: --force overwrites"
        )
    directory.mkdir(parents=True, exist_ok=True, mode=SITE_MODE)
    if not opts.placeholders:  # the examples in the checkout hold no secret
        os.chmod(directory, SITE_MODE)
    written = []
    for name, (content, mode) in files.items():
        path = directory / name
        path.unlink(missing_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(content)
        os.chmod(path, mode)  # not narrowed by the umask
        written.append(path)
    return written


# ---------------------------------------------------------------- command line


def add_init_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``groundstation deploy init``."""
    parser.add_argument("directory", type=Path, metavar="DIR", help="where to write")
    parser.add_argument(
        "--vehicles",
        required=True,
        metavar="ID,ID,...",
        help="the vehicle ids, comma-separated (uav-01,uav-02,...)",
    )
    auth = parser.add_mutually_exclusive_group()
    auth.add_argument(
        "--tls",
        dest="tls",
        action="store_true",
        default=None,
        help="the default: TLS with a new CA, the router on tls/, every process "
        "with a certificate (mutual TLS, subjects by common name), the REST API's "
        "certificate too",
    )
    auth.add_argument(
        "--insecure-usrpwd",
        dest="tls",
        action="store_false",
        help="passwords over plain TCP instead of TLS: anyone on the network reads "
        "every message (a lab network only)",
    )
    parser.add_argument(
        "--namespace",
        default=DEFAULT_NAMESPACE,
        help=f"the swarm namespace of the rules (default {DEFAULT_NAMESPACE}); run "
        "every process with the same --namespace",
    )
    parser.add_argument(
        "--router-endpoint",
        default=DEFAULT_ROUTER_ENDPOINT,
        metavar="tcp/HOST:PORT",
        help="where the clients reach the router (default "
        f"{DEFAULT_ROUTER_ENDPOINT}); with --tls HOST is in the router's "
        "certificate",
    )
    parser.add_argument(
        "--listen",
        default=None,
        metavar="tcp/ADDRESS:PORT",
        help="where the router listens (default: the router endpoint's port on "
        "0.0.0.0)",
    )
    parser.add_argument(
        "--install-dir",
        type=Path,
        default=None,
        metavar="PATH",
        help="where the processes will read these files, for the paths inside the "
        f"configs (default: DIR; with --placeholders {SYSTEM_DIR})",
    )
    parser.add_argument(
        "--placeholders",
        action="store_true",
        help="CHANGE-ME passwords instead of random ones: the repository's "
        f"examples in {EXAMPLES_DIR}",
    )
    parser.add_argument(
        "--standby",
        action="store_true",
        help="also a second ground station, gs-standby, with the rules of gs: "
        "either leads, the other is its hot standby",
    )
    parser.add_argument(
        "--shards",
        default="",
        metavar="NAME,NAME,...",
        help="also a credential per planner shard (groundstation planner-shard "
        "--shard NAME; process shard-NAME): it puts only its own plan and token and "
        "hears the ticks and the shards' plans",
    )
    parser.add_argument(
        "--api-host",
        action="append",
        default=[],
        metavar="HOST",
        help="with --tls, a name or address of the ground station's REST API for "
        "its certificate (api.pem), repeatable (default: the router's host)",
    )
    parser.add_argument(
        "--keep-ca-key",
        action="store_true",
        help="with --tls, also write the CA's private key (ca.key, 0600), to sign "
        "more certificates later; without it the key is never written",
    )
    parser.add_argument("--force", action="store_true", help="overwrite existing files")


def run_init(args: argparse.Namespace) -> int:
    """``groundstation deploy init``; 0 when written, 2 when refused."""
    vehicle_ids = tuple(v.strip() for v in args.vehicles.split(",") if v.strip())
    opts = DeployOptions(
        directory=args.directory,
        vehicle_ids=vehicle_ids,
        namespace=args.namespace,
        router_endpoint=args.router_endpoint,
        listen=args.listen,
        tls=(not args.placeholders) if args.tls is None else args.tls,
        placeholders=args.placeholders,
        install_dir=args.install_dir,
        force=args.force,
        standby=args.standby,
        shards=tuple(s.strip() for s in args.shards.split(",") if s.strip()),
        keep_ca_key=args.keep_ca_key,
        api_hosts=tuple(args.api_host),
    )
    try:
        written = write_deployment(opts)
    except DeployError as exc:
        print(f"groundstation deploy init: {exc}", file=sys.stderr)
        return 2
    for path in written:
        print(f"{oct(path.stat().st_mode & 0o777)[2:]} {path}")
    return 0
