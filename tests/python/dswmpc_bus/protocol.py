"""The frame protocol of docs/frames.md as seen from the bus: ids, DBC
decoding (cantools, the DBC of `dswmpc-sim dbc`), CRCs, and the checks of a
whole run's capture (counters, one Actuation per node per tick, Heartbeats,
Replans only at switches, the frame count the spec predicts)."""

from collections import defaultdict

import cantools

from . import crc

SYNC_ID = 0x080
RECOVERY_ID = 0x081
BASES = {
    "actuation": 0x100,
    "measurement": 0x180,
    "reference": 0x200,
    "replan": 0x280,
    "heartbeat": 0x700,
}
SYNC_FLAG_START_PLAN = 0x01
SYNC_FLAG_END = 0x02
SYNC_FLAG_RECOVERY = 0x04


def classify(can_id):
    """(kind, node index) of a protocol id, or None."""
    if can_id == SYNC_ID:
        return ("sync", None)
    if can_id == RECOVERY_ID:
        return ("recovery", None)
    for kind, base in BASES.items():
        if base <= can_id < base + 0x80:
            return (kind, can_id - base)
    return None


def frame_id(kind, node=None):
    if kind == "sync":
        return SYNC_ID
    if kind == "recovery":
        return RECOVERY_ID
    return BASES[kind] + node


def load_dbc(path):
    return cantools.database.load_file(str(path))


def decode(db, msg):
    """The DBC's signals of msg (raises if it does not decode)."""
    m = db.get_message_by_frame_id(msg.arbitration_id)
    assert len(msg.data) == m.length, (
        f"id {msg.arbitration_id:#x}: {len(msg.data)} bytes, the DBC says {m.length}"
    )
    return m.decode(bytes(msg.data), decode_choices=False)


def wrap16(t):
    return t % 65536


def check_capture(msgs, db, m, horizon, steps, switches):
    """Every check of a clean run's capture; returns (problems, counts).
    msgs: python-can Messages in arrival order; m subsystems; switches: the
    switch ticks (from trajectory.csv)."""
    problems = []
    counts = defaultdict(int)
    last_counter = {}
    sync_tick = None  # tick of the latest Sync
    ended = False
    actuations = defaultdict(set)  # tick -> nodes that answered it
    heartbeats = defaultdict(set)
    replans = defaultdict(lambda: defaultdict(list))  # tick -> node -> rounds
    startup_refs = defaultdict(list)  # node -> (tick, counter) before its first own
    node_ref_ticks = defaultdict(list)
    syncs = []

    def bad(text):
        if len(problems) < 60:
            problems.append(text)

    for k, msg in enumerate(msgs):
        cid, data = msg.arbitration_id, bytes(msg.data)
        what = f"frame {k} id {cid:#05x} [{data.hex()}]"
        if msg.is_error_frame or msg.is_extended_id or msg.is_remote_frame:
            bad(f"{what}: not a standard data frame")
            continue
        kc = classify(cid)
        if kc is None:
            bad(f"{what}: not a protocol id")
            continue
        kind, node = kc
        if node is not None and node >= m:
            bad(f"{what}: node {node} does not exist")
            continue
        counts[kind] += 1
        if not crc.crc_ok(cid, data):
            bad(f"{what}: CRC {data[-crc.crc_len(len(data)):].hex()} != {crc.expected_crc(cid, data).hex()}")
        if len(data) > 8 and not msg.is_fd:
            bad(f"{what}: {len(data)} bytes not sent as CAN FD")
        try:
            s = decode(db, msg)
        except Exception as e:  # noqa: BLE001
            bad(f"{what}: does not decode: {e}")
            continue
        if s["Crc"] != int.from_bytes(data[-crc.crc_len(len(data)):], "little"):
            bad(f"{what}: the DBC's Crc signal disagrees with the last bytes")
        # counters: one stream per id, +1 mod 256
        c = s["Counter"]
        if cid in last_counter and c != (last_counter[cid] + 1) % 256:
            bad(f"{what}: counter {c} after {last_counter[cid]}")
        if cid not in last_counter and c != 0:
            bad(f"{what}: the stream starts at counter {c}, not 0")
        last_counter[cid] = c
        tick = s["Tick"]
        if kind == "sync":
            syncs.append(s)
            if ended and not s["Flags"] & SYNC_FLAG_END:
                bad(f"{what}: a Sync after the end of the run")
            if s["Flags"] & SYNC_FLAG_END:
                ended = True
                if tick != wrap16(steps):
                    bad(f"{what}: end-of-run Sync with tick {tick}, not {steps}")
                continue
            expect = 0 if sync_tick is None else wrap16(sync_tick + 1)
            if tick != expect:
                bad(f"{what}: Sync tick {tick}, expected {expect}")
            if sync_tick is not None:
                missing = set(range(m)) - actuations[sync_tick]
                if missing:
                    bad(f"Sync {tick}: no Actuation of tick {sync_tick} from nodes {sorted(missing)} before it")
            sync_tick = tick
            continue
        if sync_tick is None:
            bad(f"{what}: before the first Sync")
            continue
        if ended:
            bad(f"{what}: after the end of the run")
            continue
        if kind == "actuation":
            if tick != sync_tick:
                bad(f"{what}: Actuation tick {tick} during Sync tick {sync_tick}")
            if node in actuations[tick]:
                bad(f"{what}: a second Actuation of node {node} at tick {tick}")
            actuations[tick].add(node)
        elif kind == "heartbeat":
            if tick != sync_tick:
                bad(f"{what}: Heartbeat tick {tick} during Sync tick {sync_tick}")
            if node in heartbeats[tick]:
                bad(f"{what}: a second Heartbeat of node {node} at tick {tick}")
            heartbeats[tick].add(node)
        elif kind == "replan":
            if tick != sync_tick:
                bad(f"{what}: Replan of tick {tick} during Sync tick {sync_tick}")
            replans[tick][node].append(s["Round"])
        elif kind == "reference":
            if sync_tick == 0 and wrap16(tick - 0) >= 65536 - horizon:
                startup_refs[node].append((tick, c))
            else:
                node_ref_ticks[node].append(tick)
                if tick != sync_tick:
                    bad(f"{what}: Reference of plan tick {tick} during Sync tick {sync_tick}")
        elif kind == "measurement":
            if tick != sync_tick:
                bad(f"{what}: Measurement tick {tick} during Sync tick {sync_tick}")

    # the run as a whole
    if not syncs:
        bad("no Sync at all")
    elif not syncs[0]["Flags"] & SYNC_FLAG_START_PLAN:
        bad(f"the first Sync has flags {syncs[0]['Flags']:#x}, no START_PLAN")
    if not ended:
        bad("no end-of-run Sync")
    if sync_tick is not None and set(range(m)) - actuations[sync_tick]:
        bad(f"the last tick {sync_tick}: Actuations missing")
    for t in range(steps):
        if heartbeats[t] != set(range(m)):
            bad(f"tick {t}: Heartbeats of nodes {sorted(heartbeats[t])}, expected all {m}")
    for t, per_node in replans.items():
        if t not in switches:
            bad(f"Replan frames at tick {t}, not a switch tick ({switches})")
    for t in switches:
        for i in range(m):
            rounds = replans.get(t, {}).get(i, [])
            if rounds != [0]:
                bad(f"switch tick {t}: node {i} sent Replan rounds {rounds}, expected one, its y(0)")
    for i in range(m):
        want = [(wrap16(-horizon + k), k) for k in range(horizon)]
        if startup_refs[i] != want:
            bad(f"node {i}: start-up References (tick, counter) {startup_refs[i]}, expected {want}")
        if node_ref_ticks[i] != list(range(steps)):
            bad(f"node {i}: Reference plan ticks {node_ref_ticks[i][:20]}..., expected 0..{steps - 1}")

    expected = predicted_counts(m, horizon, steps, len(switches))
    for kind, n in expected.items():
        if counts[kind] != n:
            bad(f"{counts[kind]} {kind} frames, the spec predicts {n}")
    return problems, dict(counts)


def predicted_counts(m, horizon, steps, n_switches, end_syncs=3):
    """The frames of a clean run: per tick a Sync, and per node a
    Measurement, an Actuation, a Reference and a Heartbeat; the start-up plan
    (N References per node); one Replan per node per switch; the end Syncs."""
    return {
        "sync": steps + end_syncs,
        "measurement": m * steps,
        "actuation": m * steps,
        "reference": m * steps + m * horizon,
        "heartbeat": m * steps,
        "replan": m * n_switches,
    }
