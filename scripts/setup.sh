#!/usr/bin/env bash
# Install what building and testing dswmpc needs on a fresh Debian machine:
# a font for the plots,
# and the Cortex-M4F target for the firmware build. Idempotent and quiet when
# everything is already there.
set -euo pipefail

debs=(fonts-dejavu-core pkg-config cmake qemu-system-arm)
missing=()
for p in "${debs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if command -v rustup >/dev/null 2>&1; then
  if ! rustup target list --installed | grep -qx thumbv7em-none-eabihf; then
    echo "setup: adding the thumbv7em-none-eabihf target"
    rustup target add thumbv7em-none-eabihf >/dev/null
  fi
  for c in rustfmt clippy llvm-tools; do
    rustup component list --installed | grep -q "^$c" || rustup component add "$c" >/dev/null
  done
fi
