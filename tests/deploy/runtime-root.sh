#!/usr/bin/env bash
# runtime-root.sh: the Docker image's runtime stage without Docker. Proves that
# `deploy/install-deps.sh --runtime` is all canopy-server needs on a bare bookworm.
#
#   tests/deploy/runtime-root.sh [--bin DIR] [--mirror URL] [--keep]
#
# Does what deploy/Dockerfile's runtime stage does, in a debootstrap (minbase) root:
# install-deps.sh --runtime, the NVIDIA EGL vendor file, the /opt/canopy layout (build/bin,
# client-web, protocol/canopy-protocol.mjs, server/scenes), user 10001. Then it runs
# canopy-server there as uid 10001 (chroot --userspec), checks `ldd` finds every library,
# GET /healthz answers 200 and GET / serves the viewer, and SIGTERM exits 0.
# Binaries: DIR (default build/bin; build first). Needs root and a Debian mirror; a few minutes.
# Not part of ./canopy test (network + debootstrap); see deploy/README.md.
set -euo pipefail
repo=$(cd "$(dirname "$(readlink -f "$0")")/../.." && pwd)
# mirror empty: debootstrap's own default mirror
bin=$repo/build/bin mirror=${CANOPY_DEBIAN_MIRROR:-} keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin=$2; shift ;;
    --mirror) mirror=$2; shift ;;
    --keep) keep=1 ;;
    -h|--help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "runtime-root: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done
[ "$(id -u)" -eq 0 ] || { echo "runtime-root: needs root" >&2; exit 1; }
[ -x "$bin/canopy-server" ] || { echo "runtime-root: $bin/canopy-server not built" >&2; exit 1; }
command -v debootstrap >/dev/null ||
  { apt-get update -qq && apt-get install -y -qq --no-install-recommends debootstrap >/dev/null; }

logs=$repo/tests/artifacts/runtime-root
mkdir -p "$logs"
root=$(mktemp -d /var/tmp/canopy-runtime.XXXXXX)
chmod 0755 "$root"   # uid 10001 must traverse it
mounts=() server_pid="" passed=0 failed=0 t0=$(date +%s)
ok() { passed=$((passed + 1)); echo "ok   - $*"; }
bad() { failed=$((failed + 1)); echo "FAIL - $*"; }
cleanup() {
  local rc=$? i
  [ -n "$server_pid" ] && kill -KILL "$server_pid" 2>/dev/null || true
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do umount "${mounts[i]}" 2>/dev/null || umount -l "${mounts[i]}" || true; done
  if [ "$keep" -eq 1 ]; then echo "runtime-root: kept $root" >&2
  elif grep -q " $root/" /proc/mounts; then echo "runtime-root: still mounted under $root; not deleting" >&2
  else rm -rf --one-file-system "$root"; fi
  echo "runtime-root: ${passed} passed, ${failed} failed ($(($(date +%s) - t0)) s)"
  [ "$rc" -eq 0 ] && [ "$failed" -ne 0 ] && exit 1
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

echo "runtime-root: debootstrap into $root" >&2
debootstrap --variant=minbase bookworm "$root" ${mirror:+"$mirror"} >"$logs/debootstrap.log" 2>&1 ||
  { tail -20 "$logs/debootstrap.log"; exit 1; }
cp /etc/resolv.conf "$root/etc/resolv.conf"
for m in proc sys dev; do
  mkdir -p "$root/$m"
  case $m in
    proc) mount -t proc proc "$root/proc" ;;
    sys) mount -t sysfs sysfs "$root/sys" ;;
    dev) mount --bind /dev "$root/dev" ;;
  esac
  mounts+=("$root/$m")
done
mount -t tmpfs -o size=256m tmpfs "$root/dev/shm" && mounts+=("$root/dev/shm")

# --- the runtime stage, step by step (deploy/Dockerfile) ----------------------------------------
cp "$repo/deploy/install-deps.sh" "$root/tmp/install-deps.sh"
if chroot "$root" /tmp/install-deps.sh --runtime >"$logs/install.log" 2>&1; then
  ok "install-deps.sh --runtime on bare bookworm ($(chroot "$root" dpkg-query -W | wc -l) packages in the root)"
else
  tail -20 "$logs/install.log"; bad "install-deps.sh --runtime"; exit 1
fi
mkdir -p "$root/usr/share/glvnd/egl_vendor.d"
printf '{\n  "file_format_version": "1.0.0",\n  "ICD": {"library_path": "libEGL_nvidia.so.0"}\n}\n' \
  >"$root/usr/share/glvnd/egl_vendor.d/10_nvidia.json"
o=$root/opt/canopy
mkdir -p "$o/build/bin" "$o/protocol" "$o/server"
cp "$bin/canopy-server" "$bin/canopy-load" "$o/build/bin/"
cp -r "$repo/client-web" "$o/client-web"
cp "$repo/protocol/canopy-protocol.mjs" "$o/protocol/"
cp -r "$repo/server/scenes" "$o/server/scenes"
chroot "$root" groupadd --gid 10001 canopy
chroot "$root" useradd --uid 10001 --gid 10001 --no-create-home --home-dir /opt/canopy --shell /usr/sbin/nologin canopy

missing=$(chroot "$root" ldd /opt/canopy/build/bin/canopy-server /opt/canopy/build/bin/canopy-load | grep 'not found' || true)
if [ -z "$missing" ]; then ok "ldd: every library of canopy-server and canopy-load is installed"
else bad "ldd: missing libraries: $missing"; fi
chroot "$root" ls /usr/lib/x86_64-linux-gnu/libEGL_mesa.so.0 >/dev/null 2>&1 &&
  ok "Mesa EGL (llvmpipe) present" || bad "Mesa EGL missing"

# --- run it like the image does: uid 10001, XDG_CACHE_HOME=/tmp/canopy-cache -------------------
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
chroot --userspec=10001:10001 "$root" /usr/bin/env -i HOME=/opt/canopy XDG_CACHE_HOME=/tmp/canopy-cache \
  NVIDIA_VISIBLE_DEVICES=all NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility \
  /opt/canopy/build/bin/canopy-server --host 127.0.0.1 --port "$port" >"$logs/server.log" 2>&1 &
server_pid=$!
up=0
for _ in $(seq 1 600); do
  curl -fsS --max-time 2 "http://127.0.0.1:$port/healthz" >"$logs/healthz.json" 2>/dev/null && { up=1; break; }
  kill -0 "$server_pid" 2>/dev/null || break
  sleep 0.2
done
if [ "$up" -eq 1 ]; then ok "canopy-server as uid 10001: /healthz $(cat "$logs/healthz.json")"
else cat "$logs/server.log"; bad "canopy-server never answered /healthz"; exit 1; fi
# Same check as the Dockerfile's HEALTHCHECK.
code=$(curl -sS -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/healthz")
[ "$code" = 200 -o "$code" = 503 ] && ok "HEALTHCHECK command passes (/healthz $code)" || bad "HEALTHCHECK: $code"
curl -fsS --max-time 5 "http://127.0.0.1:$port/" | grep -qi '<script' &&
  ok "GET / serves client-web from /opt/canopy/client-web" || bad "GET / is not the viewer"
curl -fsS --max-time 5 -o /dev/null "http://127.0.0.1:$port/protocol/canopy-protocol.mjs" &&
  ok "GET /protocol/canopy-protocol.mjs" || bad "GET /protocol/canopy-protocol.mjs"
kill -TERM "$server_pid"
rc=0
wait "$server_pid" || rc=$?
server_pid=""
[ "$rc" -eq 0 ] && ok "SIGTERM: exit 0" || bad "SIGTERM: exit $rc"
