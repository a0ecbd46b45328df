#!/usr/bin/env python3
"""rostest: every TCP socket the ROS graph listens on is reachable from loopback only. A socket
bound to 127.0.0.1 or ::1 is; one bound to every interface (0.0.0.0, ::, as roscpp's XML-RPC and
TCPROS servers are) is only when the network namespace has no interface but lo, which is how
make test runs the graph (tools/confined.sh). Outside such a namespace (a machine that allows
none) the test says so and is skipped: roscpp would then be reachable from the network."""

import ipaddress
import os
import socket
import sys
import unittest

import rosnode
import rospy
import rostest

LISTEN = "0A"


def listening_sockets():
    """(address, port, inode) of every listening TCP socket of this network namespace."""
    out = []
    for path, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        try:
            lines = open(path).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[3] != LISTEN:
                continue
            hexaddr, hexport = f[1].split(":")
            raw = bytes.fromhex(hexaddr)
            if v6:  # four little-endian 32-bit words
                raw = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                addr = ipaddress.IPv6Address(raw)
            else:
                addr = ipaddress.IPv4Address(raw[::-1])
            out.append((addr, int(hexport, 16), int(f[9])))
    return out


def socket_owners():
    """socket inode -> pid, for the processes this user can see."""
    owners = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    owners[int(link[8:-1])] = int(pid)
        except OSError:
            continue
    return owners


class GraphConfinedTest(unittest.TestCase):
    def test_no_graph_process_listens_beyond_loopback(self):
        rospy.init_node("test_graph_confined", anonymous=True)
        deadline = rospy.Time.now() + rospy.Duration(20.0)
        while not {"/friction_mesh", "/rosout"} <= set(rosnode.get_node_names()) and rospy.Time.now() < deadline:
            rospy.sleep(0.2)
        interfaces = sorted(name for _, name in socket.if_nameindex())
        if interfaces != ["lo"]:
            self.skipTest(f"not in a loopback-only network namespace (interfaces {interfaces}); run make test as "
                          f"root or with user namespaces for tools/confined.sh")
        owners = socket_owners()
        sockets = listening_sockets()
        graph = []
        for addr, port, inode in sockets:
            pid = owners.get(inode)
            cmd = open(f"/proc/{pid}/cmdline").read().replace("\0", " ")[:80] if pid else "?"
            graph.append((str(addr), port, cmd))
            reachable_beyond = not addr.is_loopback and not (addr.is_unspecified and interfaces == ["lo"])
            self.assertFalse(reachable_beyond, f"{cmd} listens on {addr}:{port}")
        rospy.loginfo("listening sockets: %s", "; ".join(f"{a}:{p} {c}" for a, p, c in graph))
        everywhere = [g for g in graph if g[0] in ("0.0.0.0", "::")]
        self.assertTrue(everywhere, "expected roscpp's servers bound to every interface: is the mesh node up?")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "graph_confined", GraphConfinedTest, sys.argv)
