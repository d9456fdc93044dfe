#!/usr/bin/env bash
# DAQP's C sources for the benchmarks of scripts/bench-target.sh: the sdist of
# daqp 0.11.0 from PyPI (pip download in a venv under target/daqp/, the hash
# pinned with --require-hashes and checked again here), its csrc/ and LICENSE
# extracted into target/daqp/daqp-0.11.0/. Nothing is committed: DAQP is
# MIT-licensed (its LICENSE comes along) and is not vendored into the repo.
# Prints the csrc directory on its last line. Needs python3 with venv.
set -euo pipefail
cd "$(dirname "$0")/.."

version=0.11.0
sha256=2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920
base=target/daqp
dest=$base/daqp-$version
stamp=$dest/.sha256

if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$sha256" ] && [ -f "$dest/csrc/src/daqp.c" ]; then
  echo "$dest/csrc"
  exit 0
fi

mkdir -p "$base"
sdist=$base/daqp-$version.tar.gz
if [ ! -f "$sdist" ] || ! echo "$sha256  $sdist" | sha256sum -c --quiet - 2>/dev/null; then
  rm -f "$sdist"
  venv=$base/venv
  [ -x "$venv/bin/pip" ] || python3 -m venv "$venv"
  req=$base/requirements.txt
  echo "daqp==$version --hash=sha256:$sha256" >"$req"
  # --no-binary daqp: the sdist (pip prepares its metadata in an isolated build
  # environment, with wheels of setuptools and Cython: about 15 s)
  echo "bench-daqp-sources: pip download daqp==$version (sdist)" >&2
  "$venv/bin/pip" download -q --disable-pip-version-check --no-deps --no-binary daqp \
    --require-hashes -r "$req" -d "$base" >&2
fi
echo "$sha256  $sdist" | sha256sum -c --quiet - || {
  echo "bench-daqp-sources: $sdist does not have the pinned sha256 $sha256" >&2
  exit 1
}
rm -rf "$dest"
tar -xzf "$sdist" -C "$base" "daqp-$version/csrc" "daqp-$version/LICENSE"
echo "$sha256" >"$stamp"
echo "bench-daqp-sources: DAQP $version's C sources (MIT, $dest/LICENSE) in $dest/csrc" >&2
echo "$dest/csrc"
