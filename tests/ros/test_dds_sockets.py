"""Fast DDS binds only the loopback interface and shared memory (issue 12, config/fastdds.xml).

While a run flies, every UDP socket of every process of the run (the orchestrator's
supervisor, the simulation, the deploy logic, the recorder) is read from /proc: each must be
bound to 127.0.0.1 or to a multicast group address, never to 0.0.0.0 or another interface.
Measured before the interface allowlist: 16 sockets on 0.0.0.0 and more on the machine's
other address."""

from __future__ import annotations

import ipaddress
import json
import os
import subprocess
import time
from pathlib import Path

import pytest
from helpers import SIAD_SIM


def socket_inodes(pid: int) -> set[int]:
    inodes = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[8:-1]))
    return inodes


def udp_sockets() -> dict[int, str]:
    """inode: local IPv4 address of every UDP socket on this host (/proc/net/udp, udp6)."""
    table = {}
    for name in ("udp", "udp6"):
        lines = Path(f"/proc/net/{name}").read_text().splitlines()[1:]
        for line in lines:
            fields = line.split()
            local, inode = fields[1].split(":")[0], int(fields[9])
            if name == "udp":
                address = str(ipaddress.IPv4Address(bytes.fromhex(local)[::-1]))
            else:
                address = str(ipaddress.IPv6Address(bytes.fromhex(local)))
            table[inode] = address
    return table


def allowed(address: str) -> bool:
    ip = ipaddress.ip_address(address)
    return ip.is_loopback or ip.is_multicast


@pytest.mark.slow
def test_every_udp_socket_of_a_run_is_on_loopback_or_multicast(tmp_path):
    out = tmp_path / "run"
    # paced at 2x real time: about 11 s of flight, time enough to read every process's sockets
    run = subprocess.Popen(
        [*SIAD_SIM, "run", "--out", str(out), "--no-rrd", "--realtime", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not (out / "processes.json").exists():
            assert run.poll() is None, run.stderr.read()
            assert time.monotonic() < deadline, "the run did not start within 60 s"
            time.sleep(0.1)
        processes = json.loads((out / "processes.json").read_text())
        pids = {"orchestrator": processes["orchestrator"]}
        pids.update({name: p["pid"] for name, p in processes["processes"].items()})

        # processes.json is written once the processes are spawned: wait until each has joined
        # DDS (opened its sockets), then let discovery settle before the final reading
        def read():
            table = udp_sockets()
            return {name: [table[i] for i in socket_inodes(pid) if i in table] for name, pid in pids.items()}

        while not all(read().values()) and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        found = read()
    finally:
        run.wait(timeout=120)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    assert run.returncode == 0, (summary.get("fault"), summary.get("messages"), summary.get("recorded"))
    # every process of the run is a DDS participant and has UDP sockets (none escaped the check)
    assert all(found[name] for name in pids), found
    outside = {name: sorted({a for a in addresses if not allowed(a)}) for name, addresses in found.items()}
    assert not any(outside.values()), outside
