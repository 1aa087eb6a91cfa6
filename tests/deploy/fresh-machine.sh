#!/usr/bin/env bash
# fresh-machine.sh: proves the README quick start on a truly fresh Debian bookworm system.
#
#   tests/deploy/fresh-machine.sh [--worktree] [--keep] [--keep-going] [--skip-test] [--host-ca] [--mirror URL]
#
# 1. debootstrap a minimal bookworm root into a temporary folder (under /var/tmp);
# 2. copy the repository in: `git archive HEAD` (what is committed), or with --worktree the
#    working tree's tracked + untracked-but-not-ignored files (what you are about to commit);
# 3. chroot into it (with /proc, /sys, /dev, /dev/pts, /dev/shm mounted) and run the README's two
#    commands: `./canopy test`, then `./canopy serve --port P` in the background until
#    GET /healthz answers, then SIGTERM it and check that it exits 0;
# 4. unmount everything and delete the root (trap; --keep leaves the root for a look).
#
# Slow (debootstrap + every build dependency + two full builds on this machine's 2 cores):
# it is NOT part of ./canopy test. Run it before a release; it prints each phase's duration.
# Runs the chroot's commands under nice 19 / ionice idle, so durations grow on a busy machine.
# Needs root, network access to a Debian mirror, and about 6 GB free under /var/tmp.
# Logs: tests/artifacts/fresh-machine/*.log (kept after the root is removed).
# --host-ca: behind a TLS-inspecting proxy, trust the host's locally added CAs
# (/usr/local/share/ca-certificates/*.crt) in the root too (NODE_EXTRA_CA_CERTS for npm).
set -euo pipefail
repo=$(cd "$(dirname "$(readlink -f "$0")")/../.." && pwd)

source_mode=head keep=0 skip_test=0 keep_going=0 test_failed=0 host_ca=0
mirror=${CANOPY_DEBIAN_MIRROR:-}  # empty: debootstrap's own default mirror
while [ $# -gt 0 ]; do
  case "$1" in
    --worktree) source_mode=worktree ;;
    --keep) keep=1 ;;
    --keep-going) keep_going=1 ;;  # run ./canopy serve even when ./canopy test failed
    --host-ca) host_ca=1 ;;
    --skip-test) skip_test=1 ;;    # only for debugging this script: goes straight to serve
    --mirror) mirror=$2; shift ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "fresh-machine: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
  shift
done

[ "$(id -u)" -eq 0 ] || { echo "fresh-machine: needs root (debootstrap, chroot, mount)" >&2; exit 1; }
if ! command -v debootstrap >/dev/null; then
  echo "fresh-machine: installing debootstrap" >&2
  apt-get update -qq && apt-get install -y -qq --no-install-recommends debootstrap >/dev/null
fi

logs=$repo/tests/artifacts/fresh-machine
mkdir -p "$logs"
root=$(mktemp -d /var/tmp/canopy-fresh.XXXXXX)
chmod 0755 "$root"   # apt's _apt user and non-root test processes must traverse it
mounts=()
t_start=$(date +%s)
phase_start=$t_start

phase() {  # phase NAME: prints the previous phase's duration and starts a new one
  local now; now=$(date +%s)
  printf 'fresh-machine: [%4ss] %s\n' "$((now - t_start))" "$1" >&2
  phase_start=$now
}

# nice/ionice: the builds inside must not starve whoever else shares the machine.
root_env=(HOME=/root TERM=dumb LANG=C.UTF-8 PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin)
in_root() { nice -n 19 ionice -c 3 chroot "$root" /usr/bin/env -i "${root_env[@]}" "$@"; }

cleanup() {
  local rc=$?
  # Processes still running inside the root: only ones this script started (their root is ours).
  for p in /proc/[0-9]*; do
    [ "$(readlink "$p/root" 2>/dev/null)" = "$root" ] && kill -9 "${p#/proc/}" 2>/dev/null || true
  done
  local i
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do
    umount "${mounts[i]}" 2>/dev/null || umount -l "${mounts[i]}" 2>/dev/null || true
  done
  if [ "$keep" -eq 1 ]; then
    echo "fresh-machine: root kept at $root (unmounted)" >&2
  elif mountpoint -q "$root/proc" 2>/dev/null || grep -q " $root/" /proc/mounts; then
    echo "fresh-machine: something is still mounted under $root; NOT deleting it" >&2
  else
    rm -rf --one-file-system "$root"
  fi
  printf 'fresh-machine: total %ss, exit %s\n' "$(($(date +%s) - t_start))" "$rc" >&2
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

mount_in() {  # mount_in TARGET MOUNT-ARGS...
  local target=$root$1; shift
  mkdir -p "$target"
  mount "$@" "$target"
  mounts+=("$target")
}

phase "debootstrap bookworm (minbase) from ${mirror:-the default mirror} into $root"
debootstrap --variant=minbase bookworm "$root" ${mirror:+"$mirror"} >"$logs/debootstrap.log" 2>&1 ||
  { tail -20 "$logs/debootstrap.log" >&2; exit 1; }
cp /etc/resolv.conf "$root/etc/resolv.conf"
if [ "$host_ca" -eq 1 ] && compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
  cat /usr/local/share/ca-certificates/*.crt >"$root/etc/host-extra-ca.pem"
  root_env+=(NODE_EXTRA_CA_CERTS=/etc/host-extra-ca.pem)
fi

phase "copy the repository ($source_mode)"
mkdir -p "$root/src/canopy"
if [ "$source_mode" = head ]; then
  git -C "$repo" archive --format=tar HEAD | tar -x -C "$root/src/canopy"
else
  (cd "$repo" && git ls-files -z --cached --others --exclude-standard |
     tar --null -T - --ignore-failed-read -cf - 2>/dev/null) | tar -x -C "$root/src/canopy"
fi

mount_in /proc -t proc proc
mount_in /sys -t sysfs sysfs
mount_in /dev --bind /dev
mount_in /dev/pts -t devpts devpts -o newinstance,ptmxmode=0666
mount_in /dev/shm -t tmpfs tmpfs -o size=2g

if [ "$skip_test" -eq 0 ]; then
  phase "./canopy test (log: $logs/canopy-test.log)"
  if ! in_root bash -c 'cd /src/canopy && ./canopy test' >"$logs/canopy-test.log" 2>&1; then
    tail -40 "$logs/canopy-test.log" >&2
    echo "fresh-machine: ./canopy test FAILED" >&2
    [ "$keep_going" -eq 1 ] || exit 1
    test_failed=1
  else
    tail -15 "$logs/canopy-test.log" >&2
  fi
fi

port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
phase "./canopy serve --port $port (log: $logs/canopy-serve.log)"
# Not through in_root: a backgrounded shell function is a subshell, and SIGTERM would stop
# that subshell instead of canopy-server. Here every step execs, so $! ends up canopy-server.
nice -n 19 ionice -c 3 chroot "$root" /usr/bin/env -i "${root_env[@]}" bash -c "cd /src/canopy && exec ./canopy serve --port $port" >"$logs/canopy-serve.log" 2>&1 &
serve_pid=$!
ok=0
# serve builds first when the test phase was skipped: allow a long time.
for _ in $(seq 1 1800); do
  if body=$(curl -fsS --max-time 2 "http://127.0.0.1:$port/healthz" 2>/dev/null); then ok=1; break; fi
  kill -0 "$serve_pid" 2>/dev/null || break
  sleep 1
done
if [ "$ok" -ne 1 ]; then
  tail -30 "$logs/canopy-serve.log" >&2
  echo "fresh-machine: ./canopy serve never answered /healthz" >&2
  exit 1
fi
echo "fresh-machine: /healthz -> $body" >&2
kill -TERM "$serve_pid"
serve_rc=0
wait "$serve_pid" || serve_rc=$?
[ "$serve_rc" -eq 0 ] || { echo "fresh-machine: canopy-server exited $serve_rc after SIGTERM" >&2; exit 1; }
if [ "$test_failed" -eq 1 ]; then
  phase "done: ./canopy serve works, ./canopy test FAILED"
  echo "fresh-machine: 1 passed, 1 failed"
  exit 1
fi
if [ "$skip_test" -eq 1 ]; then
  phase "done: ./canopy serve works on a fresh bookworm root (./canopy test skipped)"
  echo "fresh-machine: 1 passed, 0 failed"
  exit 0
fi
phase "done: quick start works on a fresh bookworm root"
echo "fresh-machine: 2 passed, 0 failed"
