# Shared by the system tests that need separate hosts (sourced, bash): a rig of network
# namespaces from deploy/rig.sh that is removed however the test ends.
#
#   source "$(dirname "$0")/rig_common.sh"
#   rig_skip_unless_root
#   rig_up "hr$$" io=10.77.0.1 est=10.77.0.2    # hosts hr<pid>-io, hr<pid>-est
#   "$RIG_SH" exec --prefix "$RIG_PREFIX" io -- some_process &
#
# rig_up owns the EXIT trap from then on: an EXIT trap set before it is kept and runs
# after rig_down; one set after it replaces the rig's (call rig_down from it then).
# INT and TERM exit 130 and 143, which runs the EXIT trap. Bash runs a trap only once the
# foreground command ends, so a test blocks in `wait`, not in a long foreground command,
# to be torn down as soon as it is interrupted. A script started with `&` by a
# non-interactive shell ignores SIGINT from birth and bash cannot trap it then: such a
# script is stopped with TERM. One rig per test; a prefix unique to the run ("name$$")
# keeps concurrent runs apart.

RIG_SH="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../deploy" && pwd)/rig.sh"
RIG_PREFIX=""

# ctest's skip code when the rig cannot be built here.
rig_skip_unless_root() {
  if [ "$(id -u)" -ne 0 ]; then
    echo "SKIP: needs root to create network namespaces"
    exit 77
  fi
  if ! command -v ip > /dev/null || ! ip netns list > /dev/null 2>&1; then
    echo "SKIP: ip netns is unavailable"
    exit 77
  fi
  if ! command -v python3 > /dev/null; then
    echo "SKIP: python3 (the rig's check) is not installed"
    exit 77
  fi
}

# rig_up PREFIX NAME=ADDR ...: creates the rig and arms its removal.
rig_up() {
  local prefix="$1"; shift
  local -a hosts=("$@")
  if ! [[ $prefix =~ ^[a-z0-9_]+$ ]]; then
    echo "rig_up: bad prefix '$prefix': want [a-z0-9_]+" >&2
    return 2
  fi
  if [ -n "$RIG_PREFIX" ]; then
    echo "rig_up: rig '$RIG_PREFIX' is already up (one rig per test)" >&2
    return 2
  fi
  # Someone else's rig under this prefix must not be armed for removal below.
  if ip netns list 2> /dev/null | grep -Eq "^$prefix-[a-z0-9_]+( |\$)"; then
    echo "rig_up: prefix '$prefix' is in use" >&2
    return 2
  fi
  # Armed before the rig exists: an interrupt while `up` runs still removes it.
  RIG_PREFIX=$prefix
  local old
  old=$(trap -p EXIT)
  if [ -n "$old" ]; then
    eval "set -- $old"  # trap -- 'CMD' EXIT
    old=$3
  fi
  # shellcheck disable=SC2064
  trap "rig_down${old:+; $old}" EXIT
  trap 'exit 130' INT
  trap 'exit 143' TERM
  local rc=0
  "$RIG_SH" up --prefix "$prefix" "${hosts[@]}" || rc=$?
  # A failed `up` has removed what it made.
  [ "$rc" -eq 0 ] || RIG_PREFIX=""
  return "$rc"
}

# Kills what still runs in the rig's hosts, then removes the rig. Safe to call twice.
rig_down() {
  [ -n "$RIG_PREFIX" ] || return 0
  local prefix="$RIG_PREFIX" ns pids _
  # Up to 1 s: a killed process leaves the namespace only once it has exited.
  for _ in 1 2 3 4 5 6 7 8 9 10; do
    pids=""
    for ns in $(ip netns list 2> /dev/null | awk -v re="^$prefix-[a-z0-9_]+\$" '$1 ~ re { print $1 }'); do
      pids+=" $(ip netns pids "$ns" 2> /dev/null | grep -vx "$$" | xargs || true)"
    done
    pids=$(xargs <<< "$pids")
    [ -n "$pids" ] || break
    # shellcheck disable=SC2086
    kill -KILL $pids 2> /dev/null || true
    # Reaps the test's own background jobs among them, and with them bash's "Killed" notes.
    # shellcheck disable=SC2086
    wait $pids 2> /dev/null || true
    sleep 0.1
  done
  "$RIG_SH" down --prefix "$prefix" > /dev/null || true
  RIG_PREFIX=""
}
