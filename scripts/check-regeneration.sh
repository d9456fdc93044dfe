#!/usr/bin/env bash
# build.rs regeneration: editing a spec and running `cargo build` regenerates the
# tables, and the same spec gives byte-identical tables.
set -euo pipefail
cd "$(dirname "$0")/.."
work="$PWD/target/regen-check"
rm -rf "$work"
mkdir -p "$work"
spec="$work/spec.toml"
cp examples/paper/example1.toml "$spec"
export DSWMPC_SPEC="$spec"

tables_file() {
  # the generated file of the most recent build of dswmpc-tables
  ls -t target/release/build/dswmpc-tables-*/out/tables.rs 2>/dev/null | head -n 1
}
build() { cargo build -q --release -p dswmpc-tables; }

build
first=$(sha256sum "$(tables_file)" | cut -d' ' -f1)

# same spec, touched: regenerated, byte-identical
touch "$spec"
build
again=$(sha256sum "$(tables_file)" | cut -d' ' -f1)
if [ "$first" != "$again" ]; then
  echo "regeneration check: the same spec gave different tables" >&2
  exit 1
fi

# edited spec (heavier state weight on subsystem 1): different tables
python3 - "$spec" <<'PY'
import sys
p = sys.argv[1]
s = open(p).read()
marker = 'name = "S1"'
i = s.index(marker)
j = s.index("Q = 1.0", i)
s = s[:j] + "Q = 2.0" + s[j + len("Q = 1.0"):]
open(p, "w").write(s)
PY
build
edited=$(sha256sum "$(tables_file)" | cut -d' ' -f1)
if [ "$first" = "$edited" ]; then
  echo "regeneration check: editing the spec did not regenerate the tables" >&2
  exit 1
fi
grep -q '2.0' "$(tables_file)"

# back to the shipped spec for the rest of the build
unset DSWMPC_SPEC
build
echo "regeneration check: ok (same spec -> identical tables $first; edited spec -> $edited)"
