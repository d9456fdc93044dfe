#!/usr/bin/env bash
# The declared minimum Rust version (workspace.package.rust-version) holds:
# no dependency in the lock file declares a newer one. (Our own code is held
# to it by clippy's incompatible_msrv lint, which reads the same field, in the
# clippy run of the test command.)
set -euo pipefail
cd "$(dirname "$0")/.."
for manifest in Cargo.toml firmware/Cargo.toml firmware/boards/nucleo-g474re/Cargo.toml; do
  cargo metadata --format-version 1 --locked --manifest-path "$manifest" | python3 -c '
import json, sys
m = json.load(sys.stdin)
key = lambda s: tuple((list(map(int, s.split("."))) + [0, 0])[:3])
ours = {p["id"] for p in m["packages"] if p["id"] in m["workspace_members"]}
declared = {p["name"]: p.get("rust_version") for p in m["packages"] if p["id"] in ours}
missing = [n for n, v in declared.items() if not v]
if missing:
    sys.exit(f"check-msrv: {sys.argv[1]}: no rust-version in {missing}")
msrv = max(declared.values(), key=key)
bad = [(p["name"], p["version"], p["rust_version"]) for p in m["packages"]
       if p["id"] not in ours and p.get("rust_version") and key(p["rust_version"]) > key(msrv)]
if bad:
    sys.exit(f"check-msrv: {sys.argv[1]}: rust-version {msrv}, but these dependencies need more: {bad}")
print(f"check-msrv: {sys.argv[1]}: rust-version {msrv} covers every dependency")
' "$manifest"
done
