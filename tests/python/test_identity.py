"""Tables identity on the bus: every Heartbeat carries the first three bytes
of the SHA-256 of the sender's tables (docs/frames.md). A python-can station
that takes node 1's place with another design's digest (a valid CRC, the
current tick) is seen by the plant, which refuses the run at that tick: a non-zero
exit naming the node and both digests, and the End Syncs that stop the real
nodes."""

import threading

from dswmpc_bus import buses, crc, procs, runs

SPEC = procs.example(1)
M = 4
SYNC_ID, HEARTBEAT_1 = 0x080, 0x700
FOREIGN = bytes([0xDE, 0xAD, 0xBF])


def impostor(bus, stop, sent):
    """Answer every Sync with node 1's Heartbeat of that tick, digest FOREIGN."""
    b = bus.open()
    counter = 0
    try:
        while not stop.is_set():
            msg = b.recv(0.05)
            if msg is None or buses.own(msg) or msg.arbitration_id != SYNC_ID:
                continue
            tick = bytes(msg.data[0:2])
            body = tick + bytes([0, counter]) + FOREIGN
            b.send(bus.message(HEARTBEAT_1, crc.seal(HEARTBEAT_1, body + b"\0")))
            sent.append(int.from_bytes(tick, "little"))
            counter = (counter + 1) % 256
    finally:
        b.shutdown()


def test_a_node_of_another_design_is_refused(transport, tmp_path):
    tables = runs.lower(SPEC, tmp_path)
    bus = buses.BusSpec.fresh(transport)
    stop, sent = threading.Event(), []
    th = threading.Thread(target=impostor, args=(bus, stop, sent), daemon=True)
    th.start()
    try:
        with runs.Stations(SPEC, tables, lambda k: bus, tmp_path, M, steps=10) as st:
            # the impostor takes node 1's place
            for i in range(2, M + 1):
                st.start_node(i)
            plant = st.start_plant()
            rc = plant.wait(check=False)
            node_rc = {i: p.wait(check=False) for i, p in st.nodes.items()}
    finally:
        stop.set()
        th.join(5)
    err = plant.stderr()
    assert sent, "the impostor saw no Sync"
    assert rc != 0, f"the plant accepted a node of another design\n{plant.stdout()}"
    assert "node 1 runs tables deadbf" in err and "refused" in err, err
    assert "panicked" not in err, err
    # refused at the first tick the impostor answered, and the real nodes
    # were told to stop (they exit without waiting for their idle timeout)
    assert f"tick {sent[0]}:" in err, err
    assert all(v == 0 for v in node_rc.values()), node_rc
