#!/usr/bin/env bash
# Installs the Debian packages shearjam needs, only those that are missing.
set -euo pipefail
packages=(g++ cmake make libeigen3-dev libboost-dev libboost-program-options-dev libgtest-dev
          libbenchmark-dev nlohmann-json3-dev python3 python3-matplotlib python3-numpy)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}" >&2
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
