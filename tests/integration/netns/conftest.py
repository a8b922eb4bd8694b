"""Fixtures of the namespace fault tests: a topology torn down whatever happens."""

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.integration.netns.swarm import HOSTS, Swarm
from tests.integration.netns.topology import Topology, namespaces


@pytest.fixture
def topology(tmp_path: Path) -> Iterator[Topology]:
    with namespaces(HOSTS, tmp_path, "namespace fault tests") as topo:
        yield topo


@pytest.fixture
def swarm(topology: Topology, tmp_path: Path) -> Iterator[Swarm]:
    with Swarm(topology, tmp_path) as s:
        yield s
