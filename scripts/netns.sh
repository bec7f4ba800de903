#!/usr/bin/env bash
# Runs a command inside a private network namespace that has only loopback, so DDS discovery
# multicast can never leave this host (DEVELOPERS.md, "DDS safety"). Every test, example run
# or CI step that starts a DDS participant goes through this script.
#   usage: scripts/netns.sh CMD [ARGS...]
set -euo pipefail
if [ "$#" -eq 0 ]; then
  echo "usage: $0 CMD [ARGS...]" >&2
  exit 2
fi
# Inside the namespace: loopback up with multicast, and the multicast range routed to it.
exec unshare -n bash -c '
  set -e
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
  exec "$@"
' netns "$@"
