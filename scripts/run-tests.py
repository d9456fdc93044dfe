#!/usr/bin/env python3
"""Run the workspace's test binaries, as many at once as there are cores.

`cargo test` runs one test binary after another, and most of ours hold one or
two long tests, so one core idles. This builds them with
`cargo test --workspace --release --no-run`, runs the binaries in parallel
(each in its package's directory with CARGO_MANIFEST_DIR set, as cargo runs it, the
longest of the last run first), prints each binary's output whole when it
ends, then runs the doc tests. Exits non-zero if any binary failed. Writes
each binary's time to target/test-timing.binaries (the order of the next run,
and the slowest list of scripts/test.sh's summary).

Arguments after the script go to every test binary (e.g. a test name filter).
"""

import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TIMES = os.path.join(ROOT, "target", "test-timing.binaries")


def build():
    """The test executables: (name, executable, package directory)."""
    cmd = ["cargo", "test", "--workspace", "--release", "--no-run", "--message-format=json-render-diagnostics"]
    out = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, check=False)
    if out.returncode != 0:
        sys.exit(f"run-tests: `{' '.join(cmd)}` failed ({out.returncode})")
    tests = []
    for line in out.stdout.decode().splitlines():
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            continue
        if msg.get("reason") != "compiler-artifact" or not msg.get("executable"):
            continue
        if not msg.get("profile", {}).get("test"):
            continue
        target = msg["target"]
        pkg_dir = os.path.dirname(msg["manifest_path"])
        name = f"{os.path.basename(pkg_dir)}/{target['kind'][0]}:{target['name']}"
        tests.append((name, msg["executable"], pkg_dir))
    return tests


def previous_times():
    times = {}
    try:
        with open(TIMES) as f:
            for line in f:
                secs, name = line.split(None, 1)
                times[name.strip()] = float(secs)
    except (OSError, ValueError):
        pass
    return times


def run(test, args):
    name, exe, cwd = test
    env = dict(os.environ)
    env["CARGO_MANIFEST_DIR"] = cwd
    start = time.monotonic()
    p = subprocess.run([exe, *args], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, check=False)
    secs = time.monotonic() - start
    text = p.stdout.decode(errors="replace")
    print(f"     Running {name} ({exe}): {secs:.1f} s, exit {p.returncode}\n{text}", flush=True)
    return name, secs, p.returncode


def main():
    args = sys.argv[1:]
    tests = build()
    if not tests:
        sys.exit("run-tests: cargo built no test binary")
    last = previous_times()
    tests.sort(key=lambda t: -last.get(t[0], 0.0))
    jobs = os.cpu_count() or 1
    print(f"run-tests: {len(tests)} test binaries, {jobs} at a time", flush=True)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        results = list(pool.map(lambda t: run(t, args), tests))
    with open(TIMES, "w") as f:
        for name, secs, _ in sorted(results, key=lambda r: -r[1]):
            f.write(f"{secs:8.1f} {name}\n")
    failed = [name for name, _, rc in results if rc != 0]
    doc = subprocess.run(["cargo", "test", "--workspace", "--release", "--doc", *args], cwd=ROOT, check=False)
    if doc.returncode != 0:
        failed.append("doc tests")
    if failed:
        sys.exit("run-tests: failed: " + ", ".join(failed))
    print(f"run-tests: {len(tests)} test binaries and the doc tests passed")


if __name__ == "__main__":
    main()
