#!/usr/bin/env bash
# Installs the Debian packages that building and testing orientd need, and only those missing.
# Usage: scripts/install-deps.sh [extra-package ...]   (apt-get as root, else through sudo)
set -euo pipefail

packages=(cmake make gcc pkg-config libuv1-dev libcjson-dev libsodium-dev libcmocka-dev python3
  clang-format libsystemd-dev help2man dpkg-dev
  libwebsockets-dev libwebsockets-evlib-uv libjs-three nodejs
  python3-websockets chromium chromium-driver python3-selenium
  libnats-dev nats-server "$@")

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done
[[ ${#missing[@]} -eq 0 ]] && exit 0

echo "install-deps: installing missing Debian packages: ${missing[*]}"
sudo=()
[[ $(id -u) -eq 0 ]] || sudo=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
