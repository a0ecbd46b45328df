#!/usr/bin/env bash
# Run a command with only the loopback network (issue 23): in a fresh network namespace whose one
# interface is lo, so no node of a ROS graph started under it can be reached from another machine,
# whatever address it binds (roscpp's XML-RPC and TCPROS servers bind every interface). Needs the
# right to make a namespace (root, or unprivileged user namespaces) and iproute2; without them the
# command runs on the host's network, with one line saying so. Usage: tools/confined.sh CMD [ARG]...
set -uo pipefail
if [ "${FRICTION_WALK_CONFINED:-}" = 1 ]; then
  exec "$@"  # already inside
fi
if command -v unshare >/dev/null && command -v ip >/dev/null && unshare -n true 2>/dev/null; then
  export FRICTION_WALK_CONFINED=1
  exec unshare -n -- bash -c 'ip link set lo up && exec "$@"' confined "$@"
fi
echo "confined: no network namespace here (needs root or user namespaces, and iproute2): running on the host network" >&2
exec "$@"
