"""Test tiers by folder, and a private ROS domain per graph test.

- tests/unit: fast tests of the core and of pure modules, command-line errors in-process
  (`make test-fast`).
- tests/integration: whole runs through the core or the command line (marker `integration`).
- tests/ros: the ROS 2 graph, each test in its own ROS domain (markers `ros`, `integration`).

`slow` is set per test (more than ~10 s); slow tests still run in `make test` and CI.
"""

from __future__ import annotations

from pathlib import Path

import pytest

TIERS = {"unit": (), "integration": ("integration",), "ros": ("ros", "integration")}


def pytest_collection_modifyitems(config, items):
    for item in items:
        tier = Path(str(item.fspath)).parent.name
        for marker in TIERS.get(tier, ()):
            item.add_marker(getattr(pytest.mark, marker))


TEST_DOMAINS = range(1, 50)
"""Domains of tests that join a domain themselves; automatic `siad-sim run`s use 50-101."""


@pytest.fixture
def ros_domain(monkeypatch):
    """A ROS_DOMAIN_ID no other test on this machine uses, with localhost-only discovery.

    Held by a test lock file beside the runs' domain locks (graph.domains, tag "test-"), so
    that xdist workers and parallel pytest sessions never meet, while a `siad-sim run
    --ros-domain ID` of the test can still take the run lock of the same id."""
    from siad_sim_nodes.graph.domains import DomainLock

    lock = DomainLock(pool=TEST_DOMAINS, tag="test-")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(lock.domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    yield lock.domain
    lock.release()
