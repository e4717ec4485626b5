#!/usr/bin/env bash
# make chroot-test: proves the Dockerfile's steps work on a clean Debian 12 root. It
#   1. debootstraps a minimal bookworm (--variant=minbase) into a folder,
#   2. copies the working tree in and runs the same scripts/install-deps.sh (as root, no sudo),
#   3. configures and builds with CMake exactly as the Dockerfile's build stage does,
#   4. starts splatcastd --demo inside the chroot, checks that /healthz answers 200 and that
#      SIGTERM stops it with exit code 0.
# Slow (packages, a full build): not part of CI. Needs root and debootstrap.
#   scripts/chroot-test.sh [DIR]     DIR defaults to /var/tmp/splatcast-chroot
# Environment: MIRROR (Debian mirror for debootstrap), JOBS (build jobs), KEEP=1 (keep DIR),
#   SPLATCAST_NO_BROWSER (default 1, as in the Dockerfile; 0 installs Chromium too).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DIR="${1:-/var/tmp/splatcast-chroot}"
MIRROR="${MIRROR:-http://deb.debian.org/debian}"
JOBS="${JOBS:-$(nproc)}"
NO_BROWSER="${SPLATCAST_NO_BROWSER:-1}"
step() { echo "chroot-test: [$(date +%H:%M:%S)] $*"; }
fail() { echo "chroot-test: FAILED: $*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || fail "must run as root (debootstrap and chroot)"
command -v debootstrap >/dev/null || fail "debootstrap not installed (apt-get install debootstrap)"
command -v curl >/dev/null || fail "curl not installed on the host"

mounted=()
cleanup() {
  local rc=$?
  if [ -n "${server_pid:-}" ] && kill -0 "$server_pid" 2>/dev/null; then kill -KILL "$server_pid" || true; fi
  for ((i=${#mounted[@]}-1; i>=0; i--)); do umount -l "${mounted[i]}" 2>/dev/null || true; done
  if [ "${KEEP:-0}" != 1 ] && [ $rc -eq 0 ]; then rm -rf --one-file-system "$DIR"; fi
  [ $rc -eq 0 ] || echo "chroot-test: the chroot is kept in $DIR for inspection" >&2
}
trap cleanup EXIT

# 1. A minimal Debian 12 root (reused when a previous run left a complete one).
if [ ! -x "$DIR/usr/bin/apt-get" ]; then
  step "debootstrap --variant=minbase bookworm $DIR"
  mkdir -p "$DIR"
  debootstrap --variant=minbase bookworm "$DIR" "$MIRROR"
else
  step "reusing the Debian root in $DIR"
fi
cp /etc/resolv.conf "$DIR/etc/resolv.conf"
# Behind a TLS-intercepting proxy the host trusts extra CAs: the chroot must too (apt's
# ca-certificates picks them up from here; Node reads the bundle named by NODE_EXTRA_CA_CERTS).
if compgen -G "/usr/local/share/ca-certificates/*.crt" > /dev/null; then
  mkdir -p "$DIR/usr/local/share/ca-certificates"
  cp /usr/local/share/ca-certificates/*.crt "$DIR/usr/local/share/ca-certificates/"
fi
for m in proc sys dev dev/pts; do
  mkdir -p "$DIR/$m"
  case $m in
    proc) mount -t proc proc "$DIR/proc" ;;
    sys) mount -t sysfs sys "$DIR/sys" ;;
    *) mount --bind "/$m" "$DIR/$m" ;;
  esac
  mounted+=("$DIR/$m")
done

# 2. The working tree (tracked and untracked-but-not-ignored files; no build trees, no node_modules).
step "copying the source tree to $DIR/src/splatcast"
rm -rf "$DIR/src/splatcast"
mkdir -p "$DIR/src/splatcast"
(cd "$ROOT" && git ls-files -z --cached --others --exclude-standard | \
   tar --null -T - -cf - 2>/dev/null) | tar -xf - -C "$DIR/src/splatcast"

in_chroot() {
  chroot "$DIR" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive SPLATCAST_NO_BROWSER="$NO_BROWSER" \
    ${NODE_EXTRA_CA_CERTS:+NODE_EXTRA_CA_CERTS="$NODE_EXTRA_CA_CERTS"} \
    /bin/bash -c "cd /src/splatcast && $1"
}

# 3. The README's install script, then the Dockerfile's build commands.
step "scripts/install-deps.sh inside the chroot"
in_chroot "if command -v update-ca-certificates > /dev/null; then update-ca-certificates > /dev/null; fi"
in_chroot "bash scripts/install-deps.sh"
step "cmake configure + build (JOBS=$JOBS)"
in_chroot "cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSPLATCAST_BUILD_TESTS=OFF \
  -DSPLATCAST_BUILD_BENCH=OFF && cmake --build build -j $JOBS"
[ -x "$DIR/src/splatcast/build/server/splatcastd" ] || fail "build/server/splatcastd was not built"
[ -f "$DIR/src/splatcast/client_web/dist/index.html" ] || fail "the web client was not built"

# 4. Start the server (any free port; the chroot shares the host network), probe /healthz.
step "starting splatcastd --demo in the chroot"
rm -f "$DIR/tmp/splatcast.ready"
chroot "$DIR" /usr/bin/env -i HOME=/root PATH=/usr/bin:/bin \
  /src/splatcast/build/server/splatcastd --demo --port 0 --bind 127.0.0.1 \
  --static-dir /src/splatcast/client_web/dist --ready-file /tmp/splatcast.ready \
  > "$DIR/tmp/splatcastd.log" 2>&1 &
server_pid=$!
for _ in $(seq 1 600); do
  [ -s "$DIR/tmp/splatcast.ready" ] && break
  kill -0 "$server_pid" 2>/dev/null || { cat "$DIR/tmp/splatcastd.log" >&2; fail "splatcastd exited during startup"; }
  sleep 1
done
[ -s "$DIR/tmp/splatcast.ready" ] || fail "splatcastd not ready after 600 s"
port="$(sed -n 's/^port=//p' "$DIR/tmp/splatcast.ready")"
code="$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/healthz")"
[ "$code" = 200 ] || fail "/healthz answered $code"
step "/healthz on port $port answered 200"
code="$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/")"
[ "$code" = 200 ] || fail "/ (web client) answered $code"

kill -TERM "$server_pid"
rc=0; wait "$server_pid" || rc=$?
server_pid=""
[ "$rc" -eq 0 ] || { tail -20 "$DIR/tmp/splatcastd.log" >&2; fail "splatcastd exited $rc after SIGTERM"; }
step "SIGTERM: splatcastd exited 0"
echo "chroot-test: ok"
