"""With the defaults no process of the running system listens off the loopback interface: the system
brought up as the make targets and the launch helpers do it (``ros_env`` with no ROS_IP,
ROS_HOSTNAME or ROS_MASTER_URI of the user's, ``roslaunch -p <port> dual_arm_htn system.launch``),
then every listening socket of roslaunch and of every process it started (the master, rosout, the
nodes) listed.

The listening sockets of a process are its socket file descriptors (``/proc/<pid>/fd``) matched by
inode with the kernel's socket tables (``/proc/<pid>/net/tcp``, ``tcp6``, ``udp``, ``udp6``). Brings
the whole system up: run it under the system lock, as the rostests.
"""

from __future__ import annotations

import ipaddress
import os
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import pytest
import rosgraph

from dual_arm_htn.ros.launching import free_port, ros_env, stop_launch

TIMEOUT = 90.0  # wall s for the system's services to appear
SERVICES = ("/motion/plan", "/perception/observe", "/htn/plan")
#: The nodes that must be up when the sockets are listed (sim:=true, no executive).
NODES = {
    "/rosout",
    "/robot_state_publisher",
    "/wam_driver",
    "/motion_planner",
    "/perception",
    "/htn_planner",
}
TCP_LISTEN = "0A"  # the kernel's TCP state number of a listening socket
UDP_UNCONNECTED = "07"  # a bound, unconnected UDP socket: it receives from anyone
STATES = {"tcp": TCP_LISTEN, "tcp6": TCP_LISTEN, "udp": UDP_UNCONNECTED, "udp6": UDP_UNCONNECTED}


def _address(hex_addr: str):
    """The IP address of a /proc/net table entry (IPv4: one host-order word, IPv6: four)."""
    raw = bytes.fromhex(hex_addr)
    return ipaddress.ip_address(b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4)))


def _is_loopback(addr) -> bool:
    return (getattr(addr, "ipv4_mapped", None) or addr).is_loopback


def listening_sockets(pid: int) -> list:
    """(protocol, address, port) of every socket of ``pid`` that accepts connections or
    datagrams."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:  # closed since the listing
            continue
        if target.startswith("socket:["):
            inodes.add(target[len("socket:[") : -1])
    found = []
    for proto, state in STATES.items():
        table = Path(f"/proc/{pid}/net/{proto}")
        if not table.exists():
            continue
        for line in table.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == state and fields[9] in inodes:
                host, port = fields[1].split(":")
                found.append((proto, _address(host), int(port, 16)))
    return found


def descendants(root: int) -> set:
    """``root`` and every process below it (roslaunch's nodes run in sessions of their own, so
    the parent links are followed, not the session)."""
    children = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            ppid = int(stat[stat.rindex(")") + 2 :].split()[1])
            children.setdefault(ppid, []).append(int(d.name))
    found, todo = set(), [root]
    while todo:
        pid = todo.pop()
        found.add(pid)
        todo.extend(children.get(pid, []))
    return found


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    """(roslaunch process, master) of the system without the executive, on the defaults."""
    tmp = tmp_path_factory.mktemp("loopback")
    user = ("ROS_IP", "ROS_HOSTNAME", "ROS_MASTER_URI")
    port = free_port()
    env = ros_env(port, base={k: v for k, v in os.environ.items() if k not in user})
    env["ROS_HOME"] = str(tmp)
    cmd = ["roslaunch", "-p", str(port), "dual_arm_htn", "system.launch", "executive:=false"]
    with open(tmp / "roslaunch.log", "w") as log:
        proc = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
    master = rosgraph.Master("/test_loopback", master_uri=env["ROS_MASTER_URI"])
    try:
        deadline = time.monotonic() + TIMEOUT
        while True:
            try:
                pubs, subs, srvs = master.getSystemState()
                nodes = {n for _, ns in pubs + subs + srvs for n in ns}
                if set(SERVICES) <= {s for s, _ in srvs} and NODES <= nodes:
                    break
            except OSError:  # the master is not up yet
                pass
            assert proc.poll() is None, f"roslaunch ended: {(tmp / 'roslaunch.log').read_text()}"
            assert time.monotonic() < deadline, f"the system did not come up in {TIMEOUT} s"
            time.sleep(0.5)
        yield proc, master
    finally:
        stop_launch(proc)


def test_the_listing_sees_a_socket_on_every_interface():
    """The check can fail: a process listening on 0.0.0.0 is listed, and not as loopback."""
    code = (
        "import socket, sys, time\n"
        "s = socket.socket(); s.bind(('0.0.0.0', 0)); s.listen()\n"
        "print(s.getsockname()[1], flush=True); time.sleep(30)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=env)
    try:
        port = int(proc.stdout.readline())
        mine = [a for _, a, p in listening_sockets(proc.pid) if p == port]
    finally:
        proc.kill()
        proc.wait()
    assert len(mine) == 1 and not _is_loopback(mine[0]), mine


def test_no_process_of_the_system_listens_off_loopback(system):
    proc, master = system
    pids = descendants(proc.pid)
    # Every node's own pid is among them (the listing covers the nodes, not only roslaunch).
    node_pids = {}
    for name in NODES:
        code, _, pid = xmlrpc.client.ServerProxy(master.lookupNode(name)).getPid("/test_loopback")
        assert code == 1, name
        node_pids[name] = pid
    assert set(node_pids.values()) <= pids, (node_pids, pids)
    listening = {pid: listening_sockets(pid) for pid in pids}
    for name, pid in node_pids.items():  # each serves XML-RPC at least: the listing sees them
        assert listening[pid], f"{name} (pid {pid}) has no listening socket"
    off = {
        f"{Path(f'/proc/{pid}/comm').read_text().strip()} (pid {pid})": [
            f"{proto} {addr}:{port}" for proto, addr, port in socks if not _is_loopback(addr)
        ]
        for pid, socks in listening.items()
    }
    off = {name: socks for name, socks in off.items() if socks}
    total = sum(len(s) for s in listening.values())
    print(f"{total} listening sockets in {len(pids)} processes, {len(off)} processes off loopback")
    assert not off, f"listening off the loopback interface: {off}"
