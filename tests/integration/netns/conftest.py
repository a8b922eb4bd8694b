"""Fixtures of the namespace fault tests: a topology torn down whatever happens."""

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.integration.netns.swarm import HOSTS, Swarm
from tests.integration.netns.topology import Topology, missing_requirements


@pytest.fixture
def topology(tmp_path: Path) -> Iterator[Topology]:
    reason = missing_requirements()
    if reason is not None:
        pytest.skip(f"namespace fault tests: {reason}")
    topo = Topology(HOSTS, tmp_path)
    try:
        yield topo
    finally:
        topo.close()


@pytest.fixture
def swarm(topology: Topology, tmp_path: Path) -> Iterator[Swarm]:
    s = Swarm(topology, tmp_path)
    try:
        yield s
    finally:
        s.stop_polling()
