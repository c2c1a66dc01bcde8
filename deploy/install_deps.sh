#!/usr/bin/env bash
# Installs Harrier's build and run dependencies from Debian 12 packages. Idempotent:
# does nothing (and needs no network) when everything is already installed.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev libceres-dev
  libprotobuf-dev protobuf-compiler
  libspdlog-dev libcli11-dev nlohmann-json3-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools openjdk-17-jre-headless
  coinor-libipopt-dev
  iproute2 python3 gnuplot-nox
  # DDS Security: credentials (deploy/security_setup.sh) and their checks; the rig's capture.
  openssl libssl-dev libtinyxml2-dev tcpdump
  # Record and replay tests: the MCAP reader fuzzer (libFuzzer) and the independent
  # TypeScript reader (tests/mcap_js, npm ci).
  clang libclang-rt-14-dev nodejs
)
# Debian's npm, unless an npm is already there (a NodeSource nodejs bundles its own and
# conflicts with Debian's npm package).
if ! command -v npm > /dev/null 2>&1; then PACKAGES+=(npm); fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install_deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
