"""A node dies and comes back: `lower`, four `node` processes and a `plant
--period-ms 50 --steps 80` started by hand on one bus; node 2 is killed
(SIGKILL) at about tick 20 and started again at about tick 30. The plant must
finish; node 2's Actuations are missing only while it was down (status
NoActuation: the plant applies its packet once, then the terminal law scaled
into U); once back it steps again and is Optimal within N + 2 ticks of its
first step. The violations of summary.json are reported (pytest -s), not
asserted: ten ticks without the node are a fault in every tick, outside what
the design guarantees (docs/notes.md, "Single faults"). A node killed and
started again within one tick rejoins instead (the last test)."""

import signal
import time

import pytest

from dswmpc_bus import buses, procs, runs, trajectory

SPEC = procs.example(1)
STEPS = 80
PERIOD_MS = 50


class TickWatch:
    """The latest Sync tick on the bus, from a python-can listener."""

    def __init__(self, spec):
        self.rec = buses.Recorder(spec).start()

    def tick(self):
        for _, m in reversed(self.rec.frames[-50:]):
            if m.arbitration_id == 0x080 and len(m.data) == 7 and not m.data[4] & 0x02:
                return int.from_bytes(m.data[:2], "little")
        return -1

    def wait_tick(self, t, timeout):
        until = time.monotonic() + timeout
        while time.monotonic() < until:
            if self.tick() >= t:
                return self.tick()
            time.sleep(0.005)
        raise AssertionError(f"tick {t} not reached within {timeout} s (at {self.tick()})")


@pytest.fixture(scope="module")
def restart(tmp_path_factory):
    """The run, once for the tests below (over the module's transport)."""
    return _restart_run("udp" if not _in_vm() else "vcan", tmp_path_factory.mktemp("restart"))


def _in_vm():
    import os

    return os.environ.get("DSWMPC_IN_VM") == "1"


def _restart_run(transport, tmp_path):
    m, horizon = runs.spec_info(SPEC)
    tables = runs.lower(SPEC, tmp_path)
    bus = buses.BusSpec.fresh(transport)
    watch = TickWatch(bus)
    node_args = ["--deadline-ms", "30", "--idle-timeout-s", "20"]
    try:
        with runs.Stations(SPEC, tables, lambda k: bus, tmp_path, m, node_args, ["--period-ms", PERIOD_MS], STEPS) as st:
            st.start_nodes()
            st.start_plant()
            killed_at = watch.wait_tick(20, timeout=60)
            st.nodes[2].kill(signal.SIGKILL)
            assert not st.nodes[2].alive()
            start_at = watch.wait_tick(30, timeout=30)
            st.start_node(2, tag="-restarted")
            ready_at = watch.tick()
            ps, ns = st.finish()
    finally:
        frames = watch.rec.stop()
    assert len(frames) > STEPS * 10, f"only {len(frames)} frames seen"
    assert ps["ticks"] == STEPS

    rows = trajectory.rows(st.out)
    status = {int(r["t"]): r["status"] for r in rows if r["subsystem"] == "2"}
    assert len(status) == STEPS
    down = sorted(t for t, s in status.items() if s == "NoActuation")
    s = trajectory.summary(st.out)
    print(
        f"\nrestart: killed at tick {killed_at}, restarted at tick {start_at} (ready at {ready_at}); "
        f"node 2 NoActuation at ticks {down[0] if down else None}..{down[-1] if down else None} ({len(down)} ticks); "
        f"violations {s['violations']}, SSE {s['sse']['total']:.3f}, plant {ps}, restarted node {ns[2]}"
    )
    print("node 2 statuses:", " ".join(f"{t}:{status[t]}" for t in range(killed_at - 1, min(STEPS, ready_at + horizon + 6))))
    return dict(rows=rows, status=status, down=down, killed_at=killed_at, start_at=start_at,
                ready_at=ready_at, horizon=horizon, summary=s, plant=ps, nodes=ns)


def test_node_restart_missing_only_while_down(restart):
    """The plant ends; node 2's Actuations are missing exactly while it was
    down, and after its restart it answers every tick; the others never miss."""
    r = restart
    status, down, killed_at, start_at, ready_at = r["status"], r["down"], r["killed_at"], r["start_at"], r["ready_at"]
    rows = r["rows"]
    # missing only while down: a contiguous run of ticks from the kill to the restart
    assert down, "node 2 was killed but never missed an Actuation"
    assert down == list(range(down[0], down[-1] + 1)), f"NoActuation ticks not contiguous: {down}"
    assert killed_at <= down[0] <= killed_at + 1
    assert start_at <= down[-1] + 1 <= ready_at + 2, (down, start_at, ready_at)
    back = down[-1] + 1
    assert all(status[t] != "NoActuation" for t in range(back, STEPS))
    assert r["nodes"][2]["steps"] == STEPS - back
    # the other nodes never missed a tick
    for row in rows:
        if row["subsystem"] != "2":
            assert row["status"] != "NoActuation", row


def test_node_restart_recovers(restart):
    """After the restart node 2 steps once without a plan (NoPlan: it has no
    windows), the plant restarts every node from a coordinated plan of the
    state then (docs/frames.md, "Start-up"), and node 2 is Optimal within
    N + 2 ticks of its first step and stays on a plan."""
    status, down, horizon = restart["status"], restart["down"], restart["horizon"]
    back = down[-1] + 1
    window = [status[t] for t in range(back, min(STEPS, back + horizon + 3))]
    assert window.count("NoPlan") <= 1, window
    assert all(s in ("Optimal", "NoPlan") or s.startswith("Fallback") for s in window), window
    assert all(status[t] != "NoPlan" for t in range(back + 2, STEPS)), status
    assert "Optimal" in window, window
    assert status[STEPS - 1] == "Optimal"


QUICK_STEPS = 30
QUICK_PERIOD_MS = 300


def _heartbeat_of(frames, node_id, tick):
    """The state byte of node `node_id`'s (1-based) Heartbeat of `tick`, if seen."""
    for m in frames:
        if m.arbitration_id == 0x700 + node_id - 1 and int.from_bytes(m.data[:2], "little") == tick:
            return m.data[2]
    return None


def test_node_restarted_within_a_tick_rejoins(tmp_path):
    """A node killed right after its step of tick 10 and started again at
    once is back before the next Sync (period 300 ms). It asks to rejoin in
    its Heartbeat (state 0x0F), the plant applies its packet, and the next
    tick's Recovery lets it back in with the windows the plant keeps
    (docs/notes.md, "A restarted node"): one input missing, no NoPlan step,
    no restart of the others, Optimal from the tick after on."""
    m, horizon = runs.spec_info(SPEC)
    tables = runs.lower(SPEC, tmp_path)
    bus = buses.BusSpec.fresh("udp" if not _in_vm() else "vcan")
    watch = TickWatch(bus)
    node_args = ["--deadline-ms", "150", "--idle-timeout-s", "20"]
    try:
        with runs.Stations(SPEC, tables, lambda k: bus, tmp_path, m, node_args,
                           ["--period-ms", QUICK_PERIOD_MS], QUICK_STEPS) as st:
            st.start_nodes()
            st.start_plant()
            watch.wait_tick(10, timeout=60)
            # node 2's Actuation of tick 10 (id 0x101): its step is done
            until = time.monotonic() + 5
            while time.monotonic() < until and not any(
                mm.arbitration_id == 0x101 and int.from_bytes(mm.data[:2], "little") == 10
                for _, mm in watch.rec.frames[-60:]
            ):
                time.sleep(0.002)
            st.nodes[2].kill(signal.SIGKILL)
            killed_at = watch.tick()
            st.start_node(2, tag="-restarted")
            ps, ns = st.finish()
    finally:
        frames = watch.rec.stop()
    assert killed_at == 10, f"killed at tick {killed_at}, not right after its step of tick 10"
    rows = trajectory.rows(st.out)
    status = {int(r["t"]): r["status"] for r in rows if r["subsystem"] == "2"}
    missing = sorted(t for t, s in status.items() if s == "NoActuation")
    print(f"\nquick restart: node 2 missing at {missing}; plant {ps}; restarted node {ns[2]}")
    assert missing == [11], missing
    assert _heartbeat_of(frames, 2, 11) == 0x0F, "no rejoin request in the Heartbeat of tick 11"
    assert ps["rejoins"] == 1 and ps["restarts"] == 0, ps
    assert ns[2]["rejoins"] == 1, ns[2]
    assert all(status[t] == "Optimal" for t in range(12, QUICK_STEPS)), status
    for row in rows:
        if row["subsystem"] != "2":
            assert row["status"] == "Optimal", row
    assert trajectory.summary(st.out)["violations"] == 0
