"""Network namespaces as hosts: a router host and its peers on one bridge.

``Topology`` makes ``pi-<random>-router`` with a bridge ``br0`` at
``10.213.X.1/24`` (X random per topology) and, for each peer host (``gs``,
``agents``, ...), a namespace ``pi-<random>-<host>`` joined to the bridge by a veth
pair: ``eth0`` inside the host at ``10.213.X.(2+i)``, ``p-<host>`` on the bridge in
the router namespace. Every namespace has ``lo`` up and nothing else: no route
leaves it, so traffic only ever goes to addresses inside the namespaces made here.
The veth pairs are created across namespaces directly (``ip -n A link add ... peer
... netns B``): nothing is ever added to the root namespace.

Faults: ``cut(host)``/``restore(host)`` set the bridge end of a host's link down
and up (its TCP connections stay, their packets are lost meanwhile);
``drop_random(host, percent)`` adds an nftables table ``inet chaos`` inside the
host that drops that share of its incoming TCP packets (``numgen random``), and
``clear_drops(host)`` removes it. ``isolate(host)`` adds a table ``inet cut`` that
drops every packet in and out of the host's ``eth0`` (the host cut off by its own
firewall, the link staying up); ``rejoin(host)`` removes it.

Processes run with ``ip netns exec`` (which execs, so the PID is the program's),
each in its own session with its log under the test's tmp dir; ``stop_all`` stops
them by PID. ``close`` stops them, kills whatever is still inside a namespace by
its PID, and deletes the namespaces (which removes their links and rules); it
never raises, so a teardown always runs to its end.

HTTP to a service inside a host goes through ``curl`` run in that namespace
(``http``): the API listens on the host's 127.0.0.1 and is reached from nowhere
else.
"""

import contextlib
import json
import os
import secrets
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

IP = "ip"
NFT = "nft"
CURL = "curl"


def missing_requirements() -> str | None:
    """Why namespace tests cannot run here, or None."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    for tool in (IP, NFT, CURL):
        if shutil.which(tool) is None:
            return f"{tool!r} is not installed"
    probe = f"pi-probe-{secrets.token_hex(3)}"
    made = subprocess.run(
        [IP, "netns", "add", probe], capture_output=True, text=True, timeout=10
    )
    if made.returncode != 0:
        return f"cannot make a network namespace here: {made.stderr.strip()}"
    subprocess.run([IP, "netns", "delete", probe], capture_output=True, timeout=10)
    return None


def _run(*args: str, check: bool = True, timeout: float = 10.0) -> str:
    proc = subprocess.run(
        list(args), capture_output=True, text=True, timeout=timeout, check=False
    )
    if check and proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)}: rc {proc.returncode}: {proc.stderr}")
    return proc.stdout


@dataclass(frozen=True)
class Response:
    status: int
    body: Any
    """The decoded JSON body, or the text if it is not JSON."""


@contextlib.contextmanager
def namespaces(hosts: Sequence[str], tmp_path: Path, what: str) -> Iterator["Topology"]:
    """A test's hosts as namespaces, removed after it; the test (``what``) is
    skipped where namespaces cannot be made here."""
    reason = missing_requirements()
    if reason is not None:
        pytest.skip(f"{what}: {reason}")
    topo = Topology(tuple(hosts), tmp_path)
    try:
        yield topo
    finally:
        topo.close()


class Topology:
    """Namespaces on one bridge; see the module docstring."""

    def __init__(self, hosts: Sequence[str], log_dir: Path) -> None:
        self.tag = secrets.token_hex(3)
        self.subnet = 1 + secrets.randbelow(254)
        self.log_dir = log_dir
        self.router_ns = self.ns("router")
        self.hosts = list(hosts)
        self.children: list[tuple[str, subprocess.Popen[bytes]]] = []
        self._made: list[str] = []
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    # ---------------------------------------------------------------- names

    def ns(self, host: str) -> str:
        return f"pi-{self.tag}-{host}"

    def addr(self, host: str) -> str:
        """The host's address (the router's is ``.1``)."""
        if host == "router":
            return f"10.213.{self.subnet}.1"
        return f"10.213.{self.subnet}.{2 + self.hosts.index(host)}"

    @staticmethod
    def bridge_port(host: str) -> str:
        return f"p-{host}"[:15]

    # ------------------------------------------------------------ building

    def _add_ns(self, name: str) -> None:
        _run(IP, "netns", "add", name)
        self._made.append(name)
        _run(IP, "-n", name, "link", "set", "lo", "up")

    def _build(self) -> None:
        r = self.router_ns
        self._add_ns(r)
        _run(IP, "-n", r, "link", "add", "br0", "type", "bridge")
        _run(IP, "-n", r, "addr", "add", f"{self.addr('router')}/24", "dev", "br0")
        _run(IP, "-n", r, "link", "set", "br0", "up")
        for host in self.hosts:
            name = self.ns(host)
            self._add_ns(name)
            port = self.bridge_port(host)
            _run(
                IP, "-n", r, "link", "add", port, "type", "veth",
                "peer", "name", "eth0", "netns", name,
            )  # fmt: skip
            _run(IP, "-n", r, "link", "set", port, "master", "br0")
            _run(IP, "-n", r, "link", "set", port, "up")
            _run(IP, "-n", name, "addr", "add", f"{self.addr(host)}/24", "dev", "eth0")
            _run(IP, "-n", name, "link", "set", "eth0", "up")

    # -------------------------------------------------------------- faults

    def cut(self, host: str) -> None:
        """Take the host's link down (at the bridge)."""
        _run(IP, "-n", self.router_ns, "link", "set", self.bridge_port(host), "down")

    def restore(self, host: str) -> None:
        _run(IP, "-n", self.router_ns, "link", "set", self.bridge_port(host), "up")

    def drop_random(self, host: str, percent: int) -> None:
        """Drop ``percent`` % of the TCP packets arriving in ``host``."""
        if not 0 < percent < 100:
            raise ValueError("percent must be in (0, 100)")
        name = self.ns(host)
        nft = (IP, "netns", "exec", name, NFT)
        _run(*nft, "add", "table", "inet", "chaos")
        _run(
            *nft, "add", "chain", "inet", "chaos", "in",
            "{ type filter hook input priority 0; }",
        )  # fmt: skip
        _run(
            *nft, "add", "rule", "inet", "chaos", "in", "meta", "l4proto", "tcp",
            "numgen", "random", "mod", "100", "<", str(percent), "counter", "drop",
        )  # fmt: skip

    def drop_counter(self, host: str) -> int:
        """Packets the random-drop rule dropped so far."""
        out = _run(
            IP, "netns", "exec", self.ns(host), NFT, "-j",
            "list", "chain", "inet", "chaos", "in",
        )  # fmt: skip
        for item in json.loads(out)["nftables"]:
            rule = item.get("rule")
            if rule is None:
                continue
            for expr in rule["expr"]:
                if "counter" in expr:
                    return int(expr["counter"]["packets"])
        return 0

    def isolate(self, host: str) -> None:
        """Drop every packet entering or leaving the host's ``eth0``."""
        nft = (IP, "netns", "exec", self.ns(host), NFT)
        _run(*nft, "add", "table", "inet", "cut")
        for chain, hook, match in (
            ("in", "input", "iifname"),
            ("out", "output", "oifname"),
        ):
            _run(
                *nft, "add", "chain", "inet", "cut", chain,
                f"{{ type filter hook {hook} priority 0; }}",
            )  # fmt: skip
            _run(*nft, "add", "rule", "inet", "cut", chain, match, "eth0", "drop")

    def rejoin(self, host: str) -> None:
        _run(IP, "netns", "exec", self.ns(host), NFT, "delete", "table", "inet", "cut")

    def clear_drops(self, host: str) -> None:
        _run(
            IP, "netns", "exec", self.ns(host), NFT, "delete", "table", "inet", "chaos"
        )

    # ------------------------------------------------------------ processes

    def start(
        self,
        name: str,
        host: str,
        *argv: str,
        env: dict[str, str | None] | None = None,
    ) -> subprocess.Popen[bytes]:
        """Run ``argv`` inside ``host``; its output goes to ``<name>.log``.

        ``env`` is added to this process's environment (None removes a variable).
        """
        environ = {**os.environ, "OMP_WAIT_POLICY": "passive"}
        for key, value in (env or {}).items():
            if value is None:
                environ.pop(key, None)
            else:
                environ[key] = value
        log = (self.log_dir / f"{name}.log").open("ab")
        proc = subprocess.Popen(
            [IP, "netns", "exec", self.ns(host), *argv],
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            env=environ,
        )
        log.close()
        self.children.append((name, proc))
        return proc

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text(errors="replace")

    def kill(self, proc: subprocess.Popen[bytes], sig: int = signal.SIGKILL) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        proc.wait(10)

    def stop_all(self) -> None:
        for _, proc in self.children:
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGTERM)
        for _, proc in self.children:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(5)

    # ------------------------------------------------------------------ http

    def http(
        self,
        host: str,
        method: str,
        url: str,
        *,
        token: str | None = None,
        body: Any = None,
        timeout_s: float = 5.0,
    ) -> Response:
        """An HTTP request made inside ``host``; status 0 if it got no answer."""
        args = [
            IP, "netns", "exec", self.ns(host), CURL, "-s", "-X", method,
            "--max-time", str(timeout_s), "-w", "\n%{http_code}",
        ]  # fmt: skip
        if token is not None:
            args += ["-H", f"Authorization: Bearer {token}"]
        if body is not None:
            args += ["-H", "Content-Type: application/json", "-d", json.dumps(body)]
        proc = subprocess.run(
            [*args, url], capture_output=True, text=True, timeout=timeout_s + 5
        )
        text, _, code = proc.stdout.rpartition("\n")
        status = int(code) if code.isdigit() else 0
        try:
            decoded: Any = json.loads(text)
        except ValueError:
            decoded = text
        return Response(status, decoded)

    # -------------------------------------------------------------- teardown

    def close(self) -> None:
        """Stop every process, then delete every namespace; never raises."""
        with contextlib.suppress(Exception):
            self.stop_all()
        for name in reversed(self._made):
            with contextlib.suppress(Exception):
                pids = _run(IP, "netns", "pids", name, check=False).split()
                for pid in pids:
                    with contextlib.suppress(ProcessLookupError, ValueError):
                        os.kill(int(pid), signal.SIGKILL)
                if pids:
                    time.sleep(0.2)
            with contextlib.suppress(Exception):
                _run(IP, "netns", "del", name, check=False)
        self._made.clear()
