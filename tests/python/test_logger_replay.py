"""A log as the ecosystem writes it: python-can's own `can.Logger` (its
CanutilsLogWriter for a `.log` file, lines ending in a direction flag)
records Example 1's closed loop over the bus (a plant and four `node`
processes), and `dswmpc-sim replay` re-runs that log through fresh nodes:
every output matches, and every frame of the run was read."""

import re
import time

import can

from dswmpc_bus import buses, procs, runs

SPEC = procs.example(1)
STEPS = 15


def test_a_python_can_log_replays(transport, tmp_path):
    m, _ = runs.spec_info(SPEC)
    tables = runs.lower(SPEC, tmp_path)
    bus = buses.BusSpec.fresh(transport)
    log = tmp_path / "python-can.log"
    listen = bus.open()
    writer = can.Logger(str(log))
    assert type(writer).__name__ == "CanutilsLogWriter", type(writer)
    notifier = can.Notifier(listen, [writer])
    try:
        with runs.Stations(SPEC, tables, lambda k: bus, tmp_path, m, ["--deadline-ms", "30"],
                           ["--period-ms", 50], STEPS) as st:
            st.start_nodes()
            st.start_plant()
            ps, _ = st.finish()
    finally:
        time.sleep(0.3)
        notifier.stop()
        writer.stop()
        listen.shutdown()
    assert ps["ticks"] == STEPS
    lines = log.read_text().splitlines()
    assert len(lines) > STEPS * 10, f"only {len(lines)} lines logged"
    # python-can's format: the direction flag the project's own logs do not write
    assert all(re.search(r" [RT]$", l) for l in lines if "#" in l and not l.split()[2].startswith("2000")), lines[:3]
    out = procs.sim(["replay", log, "--tables", tables], tmp_path, "replay", timeout=120)
    print("\n" + out)
    assert "every replayed output matches the log" in out, out
    ticks = int(re.search(r"(\d+) ticks", out).group(1))
    assert ticks == STEPS, out
    for i in range(1, m + 1):
        n = re.search(rf"node {i - 1} \(subsystem {i}\): (\d+) steps.*?(\d+) match, (\d+) mismatch, (\d+) missing", out)
        assert n, out
        steps, matches, mismatches, missing = map(int, n.groups())
        assert steps == STEPS and matches > 0 and mismatches == 0 and missing == 0, n.group(0)
