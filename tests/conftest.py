"""Test tiers by folder, and a private ROS domain per graph test.

- tests/unit: fast tests of the core and of pure modules, command-line errors in-process
  (`make test-fast`).
- tests/integration: whole runs through the core or the command line (marker `integration`).
- tests/ros: the ROS 2 graph, each test in its own ROS domain (markers `ros`, `integration`).

`slow` is set per test (more than ~10 s); slow tests still run in `make test` and CI.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import pytest

TIERS = {"unit": (), "integration": ("integration",), "ros": ("ros", "integration")}
_domains = itertools.count()


def pytest_collection_modifyitems(config, items):
    for item in items:
        tier = Path(str(item.fspath)).parent.name
        for marker in TIERS.get(tier, ()):
            item.add_marker(getattr(pytest.mark, marker))


@pytest.fixture
def ros_domain(monkeypatch):
    """A ROS_DOMAIN_ID no other test of this session uses, with localhost-only discovery.

    Domains 1..49 are spread by process id so that parallel pytest sessions (and xdist
    workers) on one machine are unlikely to meet; automatic `siad-sim run`s use 50-101.
    """
    domain = 1 + (os.getpid() * 7 + next(_domains)) % 49
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain
