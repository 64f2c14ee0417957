#!/usr/bin/env bash
# A three-host lab network on one machine, for tests: network namespaces <tag>_a, <tag>_b,
# <tag>_c, each with one veth into a bridge in <tag>_hub, addresses 10.231.<net>.1/.2/.3.
# The namespaces have no route anywhere else, so nothing they send can leave them.
#   source tests/multihost/netns_lab.sh; lab_up TAG NET; ...; lab_down TAG
# Requires root and iproute2; lab_available says whether both are there.

# lab_available: true when namespaces can be made AND entered. In a chroot (a fresh Debian root
# made by debootstrap) `ip netns add` works but `ip netns exec` fails ("mount --make-rslave /
# failed: Invalid argument"), so the probe enters its namespace too. The reason it is not
# available goes to stdout.
lab_available() {
  if [ "$(id -u)" -ne 0 ]; then echo "not root"; return 1; fi
  if ! command -v ip >/dev/null 2>&1; then echo "no ip (iproute2)"; return 1; fi
  local probe="rlprobe_$$" why
  if ! why=$(ip netns add "$probe" 2>&1); then echo "ip netns add failed: $why"; return 1; fi
  if ! why=$(ip netns exec "$probe" true 2>&1); then
    ip netns del "$probe" 2>/dev/null || true
    echo "ip netns exec failed: $why"
    return 1
  fi
  ip netns del "$probe"
}

lab_up() {
  local tag=$1 net=$2 i=1 host
  ip netns add "${tag}_hub"
  ip netns exec "${tag}_hub" ip link add br0 type bridge
  ip netns exec "${tag}_hub" ip link set br0 up
  for host in a b c; do
    ip netns add "${tag}_${host}"
    ip link add "${tag}${host}0" netns "${tag}_${host}" type veth peer name "${tag}${host}1" \
      netns "${tag}_hub"
    ip netns exec "${tag}_hub" ip link set "${tag}${host}1" master br0 up
    ip netns exec "${tag}_${host}" ip addr add "10.231.${net}.${i}/24" dev "${tag}${host}0"
    ip netns exec "${tag}_${host}" ip link set "${tag}${host}0" up
    ip netns exec "${tag}_${host}" ip link set lo up
    i=$((i + 1))
  done
}

# lab_down TAG: ends every process still running in the lab's namespaces (TERM, then KILL after
# 5 s) and deletes them, so a test leaves nothing behind.
lab_down() {
  local tag=$1 host pids i
  for host in a b c hub; do
    pids=$(ip netns pids "${tag}_${host}" 2>/dev/null || true)
    [ -n "$pids" ] && kill $pids 2>/dev/null || true
  done
  for i in $(seq 50); do
    pids=""
    for host in a b c hub; do pids="$pids$(ip netns pids "${tag}_${host}" 2>/dev/null || true)"; done
    [ -z "$pids" ] && break
    sleep 0.1
  done
  for host in a b c hub; do
    pids=$(ip netns pids "${tag}_${host}" 2>/dev/null || true)
    [ -n "$pids" ] && kill -KILL $pids 2>/dev/null || true
    ip netns del "${tag}_${host}" 2>/dev/null || true
  done
}

# lab_profiles SRC_CONFIG_DDS OUT_DIR NET: the lab profiles each host of the test uses:
#   OUT/lab-{1,2,3}.xml        lab-network.xml with the host's own interface address
#   OUT/ds-server.xml          discovery-server.xml listening on host 1
#   OUT/ds-client-{1,2,3}.xml  discovery-client.xml on the host's address, server on host 1
#   OUT/qos.xml                the topic QoS beside them
lab_profiles() {
  local src=$1 out=$2 net=$3 i
  mkdir -p "$out"
  cp "$src/qos.xml" "$out/qos.xml"
  sed "s/127\.0\.0\.1/10.231.${net}.1/g" "$src/discovery-server.xml" > "$out/ds-server.xml"
  for i in 1 2 3; do
    sed "s/EDIT-ME-INTERFACE-ADDRESS/10.231.${net}.${i}/" "$src/lab-network.xml" > "$out/lab-$i.xml"
    sed -e "s|<address>127\.0\.0\.1</address><port>11811</port>|<address>10.231.${net}.1</address><port>11811</port>|" \
        -e "s|<address>127\.0\.0\.1</address>|<address>10.231.${net}.${i}</address>|" \
        "$src/discovery-client.xml" > "$out/ds-client-$i.xml"
  done
}
