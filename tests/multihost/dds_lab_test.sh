#!/usr/bin/env bash
# Multi-host DDS on one machine: three network namespaces joined through veth pairs and a
# bridge (tests/multihost/netns_lab.sh). A 614,400-sample drive (10 minutes at 1024 Hz) makes
# a verified round trip between hosts b and c, first with the lab-network profile (multicast
# discovery on the namespace interface), then through a discovery server on host a. Then a
# campaign runs with one node per host through the discovery server and must get below 1 %.
# Skips (exit 77) where network namespaces cannot be made (not root, no iproute2).
set -euo pipefail
rigloop=$1
source_dir=$2
here=$(cd "$(dirname "$0")" && pwd)
source "$here/netns_lab.sh"

if ! why=$(lab_available); then
  echo "SKIP: network namespaces cannot be made or entered here ($why)"
  exit 77
fi
tag="rld$$"
# The run's own DDS partition, as every test program takes one (tests/support/test_partition.cpp).
export RIGLOOP_DDS_PARTITION=${RIGLOOP_DDS_PARTITION:-rigloop-test-$$-$RANDOM}
net=$(( ($$ % 200) + 20 ))
work=$(mktemp -d)
cleanup() {
  jobs -p | xargs -r kill 2>/dev/null || true
  lab_down "$tag"
  rm -rf "$work"
}
trap cleanup EXIT
lab_up "$tag" "$net"
lab_profiles "$source_dir/config/dds" "$work" "$net"

echo "== lab-network profile: echo on host c, ping from host b"
ip netns exec "${tag}_c" "$rigloop" dds echo --dds-profile "$work/lab-3.xml" --count 1 \
  --timeout 60 2>"$work/echo1.log" &
echo_pid=$!
ip netns exec "${tag}_b" "$rigloop" dds ping --dds-profile "$work/lab-2.xml" --samples 614400 \
  --timeout 60 | tee "$work/ping1.out"
wait "$echo_pid"
grep -q "round trip ok: 614400 samples" "$work/ping1.out"

echo "== discovery server on host a, echo on host c, ping from host b"
# The server binary itself: the `fastdds discovery` wrapper starts it as a child and, killed,
# left it running after every test run.
ip netns exec "${tag}_a" fast-discovery-server -x "rigloop_discovery_server@$work/ds-server.xml" \
  >"$work/ds.log" 2>&1 &
ip netns exec "${tag}_c" "$rigloop" dds echo --dds-profile "$work/ds-client-3.xml" --count 1 \
  --timeout 60 2>"$work/echo2.log" &
echo_pid=$!
ip netns exec "${tag}_b" "$rigloop" dds ping --dds-profile "$work/ds-client-2.xml" \
  --samples 614400 --timeout 60 | tee "$work/ping2.out"
wait "$echo_pid"
grep -q "round trip ok: 614400 samples" "$work/ping2.out"

echo "== a campaign across the three hosts (discovery server on a): corrector and campaign on a,"
echo "   identifier on b, rig-sim on c"
node() {  # node HOST N KIND ARGS...
  local host=$1 n=$2; shift 2
  ip netns exec "${tag}_${host}" "$rigloop" node "$@" --dds-profile "$work/ds-client-$n.xml" \
    >"$work/$1-$host.log" 2>&1 &
}
node c 3 rig-sim --rig "$source_dir/config/rigs/msp25_bypass_closed.yaml" --rig-id lab-rig
node b 2 identifier
node a 1 corrector --rig-id lab-rig
ip netns exec "${tag}_a" "$rigloop" campaign --attach --rig-id lab-rig --max-iterations 2 \
  --rig "$source_dir/config/rigs/msp25_bypass_closed.yaml" --out "$work/campaign" \
  --dds-profile "$work/ds-client-1.xml" | tee "$work/campaign.out"
final=$(sed -n 's/.*final e_rel \([0-9.]*\) %.*/\1/p' "$work/campaign.out")
echo "final e_rel across hosts: $final %"
awk -v e="$final" 'BEGIN { exit !(e != "" && e < 1.0) }'
grep -q "played drive" "$work/rig-sim-c.log"
lab_down "$tag"  # every node and the server, before the check below
if pgrep -f "rigloop_discovery_server@$work/" >/dev/null; then
  echo "a discovery server of this test is still running" >&2
  exit 1
fi
echo "multi-host DDS: ok"
