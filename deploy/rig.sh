#!/usr/bin/env bash
# A rig of Linux network namespaces that behave like separate machines on one LAN whose
# switch drops IP multicast: DDS discovery without multicast, a host whose link is cut
# while its processes keep running, all on one machine. Needs root, iproute2 and python3.
#
# Usage:
#   deploy/rig.sh up     --prefix P NAME=ADDR [NAME=ADDR ...]
#   deploy/rig.sh down   --prefix P
#   deploy/rig.sh link   --prefix P NAME down|up
#   deploy/rig.sh exec   --prefix P NAME -- CMD [ARG ...]
#   deploy/rig.sh ping   --prefix P FROM TO        (TO: a NAME or an ADDR)
#   deploy/rig.sh status --prefix P
#   deploy/rig.sh check  --prefix P
#   deploy/rig.sh --help
#
# What `up --prefix hr io=10.77.0.1 est=10.77.0.2` makes:
#   namespace hr-sw   the switch: bridge br0 with mcast_snooping 0 and one port per host,
#                     p0, p1, ... in argument order, each with mcast_flood off and the
#                     host's NAME as its interface alias (that alias is the only record
#                     of which port is whose)
#   namespace hr-io   a host: lo up, eth0 10.77.0.1/24 up (the peer of p0)
#   namespace hr-est  a host: lo up, eth0 10.77.0.2/24 up (the peer of p1)
# Every interface is created inside a namespace and the namespaces are the only state
# (/run/netns/P-*), so `down` leaves nothing in the root namespace.
#
# Input, checked before anything is created (a refusal exits 2 and changes nothing):
#   P     [a-z0-9_]+ and no namespace P-* may exist yet. No '-' in P, so `down --prefix a`
#         can never take the namespaces of a rig "a-b".
#   NAME  [a-z0-9_]+ of at most 32 characters, unique, not "sw" (the switch's namespace).
#   ADDR  a unique IPv4 address A.B.C.D in 10/8, 172.16/12 or 192.168/16. The rig is one
#         /24, so the length is implied: A.B.C.D/24 is accepted, any other length is
#         refused, as is an address outside the first host's /24 or ending in .0 or .255.
# A failure half-way through `up` (or an interrupt) removes what it created.
#
# Why it behaves like the LAN it stands for:
#   - Multicast: with snooping off the bridge treats every group as unregistered and sends
#     it only to ports whose mcast_flood is on; with it off on every port no multicast
#     crosses, while broadcast (ARP) still does. `ip link set multicast off` does not stop
#     it. Each host has a route 224.0.0.0/4 via eth0 so a multicast send succeeds, as on a
#     real LAN, and is dropped at the switch rather than refused by the sender's kernel.
#   - IPv6 is off (addrgenmode none: no link-local addresses): its neighbour discovery is
#     multicast and could not work here anyway.
#   - `link NAME down` sets that host's port in P-sw down: the host's eth0 loses carrier,
#     like a pulled cable, and its processes keep running.
#   - No routes leave the rig: P-sw has no uplink, the hosts have no default route.
#   - Only the network is separate. Hostname, filesystem, /dev/shm and PIDs are shared.
# `check` pings every host from every other and sends to 239.255.0.1:7400 from each host:
# each must hear only its own (looped-back) send. That group and port are DDS domain 0's
# discovery: a participant running in the rig hears its own host's probe, not RTPS, and
# drops it.
#
# Exit status: 0 done, 1 failed (check found a fault, ping got no reply, a command
# failed), 2 bad usage or input.
set -euo pipefail

prog=rig.sh
die() { echo "$prog: $*" >&2; exit 1; }
refuse() { echo "$prog: $*" >&2; exit 2; }
usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"; }

name_re='^[a-z0-9_]+$'

# Namespaces of rig P, one a line: P-sw and P-<NAME>, nothing else.
rig_namespaces() {
  local p="$1" ns
  ip netns list 2>/dev/null | while read -r ns _; do
    [[ $ns == "$p"-* && ${ns#"$p"-} =~ $name_re ]] && echo "$ns"
  done
  return 0
}

# Hosts of rig P as "NAME PORT" lines in port order, read from the switch's port aliases.
rig_hosts() {
  local p="$1"
  ip -n "$p-sw" -o link show master br0 2>/dev/null |
    sed -n 's/^[0-9]*: p\([0-9]*\)@[^ ]*: .*\\ *alias \([a-z0-9_]*\)$/\1 \2/p' |
    sort -n | awk '{ print $2, "p" $1 }'
}

host_port() {
  local p="$1" name="$2" port
  port=$(rig_hosts "$p" | awk -v n="$name" '$1 == n { print $2 }')
  [ -n "$port" ] || die "no host '$name' in rig '$p' (hosts: $(rig_hosts "$p" | awk '{print $1}' | xargs))"
  echo "$port"
}

host_addr() {
  ip -n "$1-$2" -4 -o addr show dev eth0 2>/dev/null | awk '{ print $4; exit }'
}

need_rig() {
  rig_namespaces "$1" | grep -qx "$1-sw" || die "no rig '$1' (no namespace $1-sw)"
}

need_root() {
  [ "$(id -u)" -eq 0 ] || die "must run as root (creates network namespaces)"
  command -v ip > /dev/null || die "iproute2's ip is not installed"
}

# The traffic tests of `check` and `ping`, in python3: sockets are made inside each host's
# namespace (setns) and keep working there after the process returns to its own, so one
# process pings every pair at once and listens on every host at once.
rig_py() {
  python3 - "$@" <<'PY'
import ctypes, os, select, socket, struct, sys, time

CLONE_NEWNET = 0x40000000
GROUP, PORT = "239.255.0.1", 7400
libc = ctypes.CDLL(None, use_errno=True)


def setns(fd, what):
    if libc.setns(fd, CLONE_NEWNET) != 0:
        err = ctypes.get_errno()
        raise OSError(err, "setns %s: %s" % (what, os.strerror(err)))


def in_netns(ns, make):
    home = os.open("/proc/self/ns/net", os.O_RDONLY)
    target = os.open("/run/netns/" + ns, os.O_RDONLY)
    try:
        setns(target, ns)
        try:
            return make()
        finally:
            setns(home, "back")
    finally:
        os.close(home)
        os.close(target)


def checksum(b):
    if len(b) % 2:
        b += b"\0"
    s = sum(struct.unpack("!%dH" % (len(b) // 2), b))
    s = (s >> 16) + (s & 0xFFFF)
    s += s >> 16
    return ~s & 0xFFFF


def echo_request(ident, seq):
    body = b"harrier-rig"
    head = struct.pack("!BBHHH", 8, 0, 0, ident, seq)
    return struct.pack("!BBHHH", 8, 0, checksum(head + body), ident, seq) + body


def ping(pairs, timeout=1.0, tries=3):
    """pairs: (src_ns, dst_addr). Returns the indexes of pairs that got no echo reply."""
    socks = {}
    for ns, _ in pairs:
        if ns not in socks:
            socks[ns] = in_netns(ns, lambda: socket.socket(
                socket.AF_INET, socket.SOCK_RAW, socket.IPPROTO_ICMP))
    owner = {s: ns for ns, s in socks.items()}
    ident = os.getpid() & 0xFFFF
    pending = set(range(len(pairs)))
    for _ in range(tries):
        for i in pending:
            ns, dst = pairs[i]
            try:
                socks[ns].sendto(echo_request(ident, i), (dst, 0))
            except OSError:
                pass  # no carrier or no neighbour: counts as no reply
        deadline = time.monotonic() + timeout
        while pending and time.monotonic() < deadline:
            ready, _, _ = select.select(list(socks.values()), [], [],
                                        max(0.0, deadline - time.monotonic()))
            for s in ready:
                try:
                    data, (src, _) = s.recvfrom(2048)
                except OSError:
                    continue
                ihl = (data[0] & 0x0F) * 4
                if len(data) < ihl + 8:
                    continue
                kind, _, _, rid, seq = struct.unpack("!BBHHH", data[ihl:ihl + 8])
                if (kind == 0 and rid == ident and seq in pending
                        and pairs[seq] == (owner[s], src)):
                    pending.discard(seq)
        if not pending:
            break
    for s in socks.values():
        s.close()
    return sorted(pending)


def multicast(hosts, listen=1.0):
    """hosts: (name, ns, addr). Every host joins GROUP on eth0 and sends to it once
    (twice, a little apart). Returns (deaf, leaks): hosts that did not hear their own
    looped-back send (their listener proves nothing) and (sender, receiver) pairs
    that crossed the switch."""
    rx, tx = {}, {}
    for name, ns, addr in hosts:
        def make_rx(addr=addr):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((GROUP, PORT))
            s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                         socket.inet_aton(GROUP) + socket.inet_aton(addr))
            return s

        def make_tx(addr=addr):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(addr))
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            return s

        rx[name] = in_netns(ns, make_rx)
        tx[name] = in_netns(ns, make_tx)
    heard = {name: set() for name in rx}
    listener = {s: name for name, s in rx.items()}
    for _ in range(2):
        for name, s in tx.items():
            try:
                s.sendto(name.encode(), (GROUP, PORT))
            except OSError:
                pass  # no carrier: the host then also misses its own send and is reported
        time.sleep(0.05)
    deadline = time.monotonic() + listen
    while time.monotonic() < deadline:
        ready, _, _ = select.select(list(rx.values()), [], [],
                                    max(0.0, deadline - time.monotonic()))
        for s in ready:
            data, _ = s.recvfrom(2048)
            heard[listener[s]].add(data.decode(errors="replace"))
    for s in list(rx.values()) + list(tx.values()):
        s.close()
    deaf = [n for n in heard if n not in heard[n]]
    leaks = [(src, n) for n in heard for src in sorted(heard[n]) if src != n]
    return deaf, leaks


def main():
    mode, args = sys.argv[1], sys.argv[2:]
    if mode == "ping":  # src_ns dst_addr
        return 1 if ping([(args[0], args[1])]) else 0
    # check: name:ns:addr ...
    hosts = [tuple(a.split(":")) for a in args]
    ok = True
    pairs, labels = [], []
    for name, ns, _ in hosts:
        for other, _, addr in hosts:
            if other != name:
                pairs.append((ns, addr))
                labels.append("%s -> %s (%s)" % (name, other, addr))
    failed = ping(pairs)
    for i in failed:
        print("unicast FAILED: %s: no echo reply" % labels[i])
    print("unicast: %d/%d host pairs answer ping" % (len(pairs) - len(failed), len(pairs)))
    ok = ok and not failed
    deaf, leaks = multicast(hosts)
    for n in deaf:
        print("multicast FAILED: %s did not hear its own send to %s:%d, so its listener "
              "proves nothing" % (n, GROUP, PORT))
    for src, n in leaks:
        print("multicast FAILED: %s's send to %s:%d reached %s" % (src, GROUP, PORT, n))
    if not deaf and not leaks:
        print("multicast blocked: %s:%d sent from each of %d hosts reached no other host "
              "(each heard its own)" % (GROUP, PORT, len(hosts)))
    return 0 if ok and not deaf and not leaks else 1


sys.exit(main())
PY
}

# The octets of a valid private IPv4 address (no leading zeros) or nothing.
ipv4_octets() {
  local o='(0|[1-9][0-9]{0,2})'
  [[ $1 =~ ^$o\.$o\.$o\.$o$ ]] || return 1
  local i
  for i in 1 2 3 4; do (( BASH_REMATCH[i] <= 255 )) || return 1; done
  echo "${BASH_REMATCH[1]} ${BASH_REMATCH[2]} ${BASH_REMATCH[3]} ${BASH_REMATCH[4]}"
}

cmd_up() {
  local p="$1"; shift
  [ $# -gt 0 ] || refuse "up: no hosts given (want NAME=ADDR ...)"
  local taken
  taken=$(rig_namespaces "$p")
  [ -z "$taken" ] ||
    refuse "prefix '$p' is in use: namespaces $(xargs <<< "$taken") exist (deploy/rig.sh down --prefix $p removes them)"

  local -a names=() addrs=()
  local spec name addr ip len octets net="" n
  local -a o
  declare -A seen_name=() seen_ip=()
  for spec in "$@"; do
    [[ $spec == *=* ]] || refuse "bad host '$spec': want NAME=ADDR"
    name=${spec%%=*}; addr=${spec#*=}
    [[ $name =~ $name_re && ${#name} -le 32 ]] ||
      refuse "bad host name '$name' in '$spec': want [a-z0-9_]+, at most 32 characters"
    [ "$name" != sw ] || refuse "bad host name 'sw': it is the switch's namespace $p-sw"
    [ -z "${seen_name[$name]:-}" ] || refuse "duplicate host name '$name'"
    ip=${addr%%/*}
    if [[ $addr == */* ]]; then
      len=${addr#*/}
      [ "$len" = 24 ] || refuse "bad address '$addr' for host '$name': the rig is one /24 (give A.B.C.D or A.B.C.D/24)"
    fi
    octets=$(ipv4_octets "$ip") ||
      refuse "bad address '$addr' for host '$name': not an IPv4 address A.B.C.D"
    read -r -a o <<< "$octets"
    (( o[0] == 10 || (o[0] == 172 && o[1] >= 16 && o[1] <= 31) || (o[0] == 192 && o[1] == 168) )) ||
      refuse "bad address '$addr' for host '$name': not in a private range (10/8, 172.16/12, 192.168/16)"
    (( o[3] != 0 && o[3] != 255 )) ||
      refuse "bad address '$addr' for host '$name': .${o[3]} is the /24's network or broadcast address"
    n="${o[0]}.${o[1]}.${o[2]}"
    [ -z "$net" ] && net=$n
    [ "$n" = "$net" ] ||
      refuse "bad address '$addr' for host '$name': not in $net.0/24 with host '${names[0]}' (the rig is one /24)"
    [ -z "${seen_ip[$ip]:-}" ] || refuse "duplicate address '$ip': hosts '${seen_ip[$ip]}' and '$name'"
    seen_name[$name]=1; seen_ip[$ip]=$name
    names+=("$name"); addrs+=("$ip")
  done

  # A namespace name taken between the check and here (a concurrent `up`) fails this
  # before anything of ours exists: nothing to remove.
  ip netns add "$p-sw" 2> /dev/null || refuse "prefix '$p' is in use: cannot create namespace $p-sw"
  rig_up_done=0
  rig_up_prefix=$p
  trap 'rig_up_undo' EXIT
  trap 'exit 1' INT TERM HUP

  local sw="$p-sw" i port
  ip -n "$sw" link set lo up
  ip -n "$sw" link add br0 type bridge mcast_snooping 0
  ip -n "$sw" link set br0 addrgenmode none
  ip -n "$sw" link set br0 up
  for i in "${!names[@]}"; do
    name=${names[$i]}; port="p$i"
    local host="$p-$name"
    ip netns add "$host"
    ip -n "$host" link set lo up
    ip -n "$sw" link add "$port" type veth peer name eth0 netns "$host"
    ip -n "$sw" link set "$port" alias "$name" addrgenmode none master br0
    bridge -n "$sw" link set dev "$port" mcast_flood off
    ip -n "$sw" link set "$port" up
    ip -n "$host" link set eth0 addrgenmode none
    ip -n "$host" addr add "${addrs[$i]}/24" dev eth0
    ip -n "$host" link set eth0 up
    ip -n "$host" route add 224.0.0.0/4 dev eth0
  done
  rig_up_done=1
  for i in "${!names[@]}"; do
    printf '%-16s %-24s %-16s port p%d\n' "${names[$i]}" "$p-${names[$i]}" "${addrs[$i]}/24" "$i"
  done
  echo "rig '$p' up: ${#names[@]} hosts on bridge br0 in $p-sw, multicast blocked"
}

rig_up_undo() {
  local rc=$?
  trap - EXIT INT TERM HUP
  if [ "${rig_up_done:-1}" != 1 ]; then
    echo "$prog: up failed, removing what it created" >&2
    remove_rig "$rig_up_prefix" || true
    [ "$rc" -ne 0 ] || rc=1
  fi
  exit "$rc"
}

remove_rig() {
  local p="$1" ns pids
  for ns in $(rig_namespaces "$p"); do
    pids=$(ip netns pids "$ns" 2> /dev/null | xargs || true)
    [ -z "$pids" ] ||
      echo "$prog: warning: processes still in $ns ($pids) keep its network alive until they exit" >&2
    ip netns del "$ns"
  done
}

cmd_down() {
  local p="$1" list
  list=$(rig_namespaces "$p")
  if [ -z "$list" ]; then
    echo "rig '$p': nothing to remove"
    return 0
  fi
  remove_rig "$p"
  echo "rig '$p' down: removed $(xargs <<< "$list")"
}

cmd_link() {
  local p="$1" name="${2:-}" state="${3:-}" port
  if [ $# -ne 3 ] || [[ $state != up && $state != down ]]; then
    refuse "usage: link --prefix P NAME down|up"
  fi
  need_rig "$p"
  port=$(host_port "$p" "$name")
  ip -n "$p-sw" link set dev "$port" "$state"
  echo "$name: link $state (port $port in $p-sw)"
}

cmd_exec() {
  local p="$1" name="${2:-}"
  if [ $# -lt 4 ] || [ "$3" != -- ]; then
    refuse "usage: exec --prefix P NAME -- CMD [ARG ...]"
  fi
  shift 3
  need_rig "$p"
  host_port "$p" "$name" > /dev/null
  exec ip netns exec "$p-$name" "$@"
}

cmd_ping() {
  local p="$1" from="${2:-}" to="${3:-}" addr
  [ $# -eq 3 ] || refuse "usage: ping --prefix P FROM TO"
  need_rig "$p"
  host_port "$p" "$from" > /dev/null
  if ipv4_octets "$to" > /dev/null; then
    addr=$to
  else
    host_port "$p" "$to" > /dev/null
    addr=$(host_addr "$p" "$to"); addr=${addr%/*}
  fi
  if rig_py ping "$p-$from" "$addr"; then
    echo "$from -> $to ($addr): reply"
  else
    echo "$from -> $to ($addr): no reply"
    return 1
  fi
}

cmd_status() {
  local p="$1" name port line state flood procs flags_re='<([^>]*)>'
  need_rig "$p"
  echo "rig '$p': switch $p-sw, bridge br0 ($(ip -n "$p-sw" -d -o link show br0 | grep -o 'mcast_snooping [0-9]'))"
  printf '%-16s %-24s %-16s %-5s %-5s %-12s %s\n' NAME NAMESPACE ADDRESS PORT LINK MCAST_FLOOD PROCS
  while read -r name port; do
    line=$(ip -n "$p-sw" -d -o link show dev "$port")
    state=down
    [[ $line =~ $flags_re && ,${BASH_REMATCH[1]}, == *,UP,* ]] && state=up
    flood=$(grep -o 'mcast_flood [a-z]*' <<< "$line" | cut -d' ' -f2 || true)
    procs=$(ip netns pids "$p-$name" 2> /dev/null | wc -l)
    printf '%-16s %-24s %-16s %-5s %-5s %-12s %s\n' "$name" "$p-$name" \
      "$(host_addr "$p" "$name")" "$port" "$state" "${flood:-?}" "$procs"
  done < <(rig_hosts "$p")
}

cmd_check() {
  local p="$1" name port ok=1 line addr
  local -a hosts=()
  need_rig "$p"
  command -v python3 > /dev/null || die "check needs python3"
  ip -n "$p-sw" -d -o link show br0 | grep -q 'mcast_snooping 0' ||
    { echo "switch FAILED: br0 in $p-sw has multicast snooping on"; ok=0; }
  while read -r name port; do
    line=$(ip -n "$p-sw" -d -o link show dev "$port")
    grep -q 'mcast_flood off' <<< "$line" ||
      { echo "switch FAILED: port $port ($name) floods multicast"; ok=0; }
    addr=$(host_addr "$p" "$name")
    [ -n "$addr" ] || { echo "host FAILED: $name has no IPv4 address on eth0"; ok=0; continue; }
    hosts+=("$name:$p-$name:${addr%/*}")
  done < <(rig_hosts "$p")
  [ ${#hosts[@]} -ge 2 ] || die "check needs at least two hosts in rig '$p'"
  [ "$ok" = 0 ] || echo "switch: br0 mcast_snooping 0, mcast_flood off on ${#hosts[@]} ports"
  rig_py check "${hosts[@]}" || ok=0
  if [ "$ok" = 1 ]; then
    echo "check passed: rig '$p'"
  else
    echo "check FAILED: rig '$p'"
    return 1
  fi
}

main() {
  local cmd="${1:-}"
  case "$cmd" in
    -h|--help|help) usage; return 0 ;;
    up|down|link|exec|ping|status|check) shift ;;
    "") usage >&2; exit 2 ;;
    *) refuse "unknown command '$cmd' (see --help)" ;;
  esac
  local prefix="" arg
  local -a rest=()
  while [ $# -gt 0 ]; do
    arg=$1
    case "$arg" in
      --prefix) [ $# -ge 2 ] || refuse "--prefix needs a value"; prefix=$2; shift 2 ;;
      --prefix=*) prefix=${arg#--prefix=}; shift ;;
      -h|--help) usage; return 0 ;;
      --) rest+=("$@"); break ;;
      *) rest+=("$arg"); shift ;;
    esac
  done
  [ -n "$prefix" ] || refuse "$cmd: --prefix P is required"
  [[ $prefix =~ $name_re ]] || refuse "bad prefix '$prefix': want [a-z0-9_]+"
  need_root
  "cmd_$cmd" "$prefix" "${rest[@]}"
}

main "$@"
