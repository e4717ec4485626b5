#!/usr/bin/env bash
# Installs every Debian package splatcast needs to build, test and run. Idempotent: packages
# already present are skipped, and apt is not touched at all when nothing is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libboost-dev
  liblo-dev liblo-tools
  libwebsockets-dev libssl-dev
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev ffmpeg
  libprotobuf-dev protobuf-compiler
  libegl-dev libgl-dev libopengl-dev libegl-mesa0 libgl1-mesa-dri libosmesa6-dev glslang-tools
  libzip-dev zlib1g-dev libpng-dev
  libhwy-dev
  libspdlog-dev libcli11-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libopus-dev
  python3 python3-numpy
)

# Web client: Debian's Chromium for the browser tests; Node.js and npm from Debian only when no npm
# is installed (the build machines bring their own Node.js, and Debian's npm conflicts with it).
# SPLATCAST_NO_BROWSER=1 (the Dockerfile build stage) leaves Chromium out: it is only for tests.
if [ "${SPLATCAST_NO_BROWSER:-0}" != "1" ]; then PACKAGES+=(chromium); fi
if ! command -v npm >/dev/null 2>&1; then PACKAGES+=(nodejs npm); fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all Debian packages present"
fi

# The web client's locked npm packages; again only when the lock file changed since the last
# install (npm ci records its own copy in node_modules/.package-lock.json).
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
WEB="$ROOT/client_web"
if [ -f "$WEB/package-lock.json" ]; then
  if [ ! -f "$WEB/node_modules/.package-lock.json" ] || \
     [ "$WEB/package-lock.json" -nt "$WEB/node_modules/.package-lock.json" ]; then
    echo "install-deps: npm ci in client_web"
    (cd "$WEB" && npm ci --no-audit --no-fund)
  else
    echo "install-deps: client_web npm packages present"
  fi
fi
