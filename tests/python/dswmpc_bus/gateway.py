"""The fault injector: a gateway between the segments of an isolated run
(`dswmpc-sim run --isolate`, or stations started by hand on segments), with
python-can on every segment. Every frame received on one segment is forwarded
to every other segment, unless a fault acts on it:

- drop:      the frame is not forwarded;
- corrupt:   one payload bit is flipped (the CRC must catch it);
- delay:     the frame is held for `ms` milliseconds, then forwarded;
- duplicate: the frame is forwarded twice;
- forge_crc: an extra frame beside the original: a valid layout, one body bit
             flipped and the CRC left as it was (wrong);
- forge_node: an extra frame: the original's payload under the same kind's id
             of a node that does not exist, the CRC recomputed (valid);
- replay:    an extra frame: this stream's frame of `age` frames ago, again
             (a valid CRC, a stale counter and tick).

A fault applies to the frames of some kinds (`kinds`, protocol.classify's
names) at a rate, drawn from one seeded generator. Faults are looked at in
order; the first that fires on a frame acts on it (the forges add frames and
let the original through)."""

import heapq
import queue
import random
import threading
import time
from collections import defaultdict, deque
from dataclasses import dataclass, field

from . import crc, protocol
from .buses import own


@dataclass
class Fault:
    action: str
    kinds: tuple
    rate: float
    ms: float = 0.0
    age: int = 3
    after_tick: int = 0  # only once the plant's Sync tick reached this
    before_tick: int = 1 << 30  # and only while it is below this
    fired: int = 0


ACTIONS = {"drop", "corrupt", "delay", "duplicate", "forge_crc", "forge_node", "replay"}


@dataclass
class Counts:
    received: int = 0
    forwarded: int = 0  # frames sent (per destination segment: counted once per frame)
    by_action: dict = field(default_factory=lambda: defaultdict(int))
    by_action_kind: dict = field(default_factory=lambda: defaultdict(int))
    by_action_id: dict = field(default_factory=lambda: defaultdict(int))
    by_src: dict = field(default_factory=lambda: defaultdict(int))  # (action, kind, "plant"/"node")
    # frames the gateway delivered that no receiver may accept (corrupted, forged)
    bad_from: dict = field(default_factory=lambda: defaultdict(int))  # source segment -> count
    bad_ids: dict = field(default_factory=lambda: defaultdict(int))  # id -> count

    def n(self, action, kind=None):
        if kind is None:
            return self.by_action[action]
        return self.by_action_kind[(action, kind)]


class Gateway:
    def __init__(self, spec, segments, faults=(), seed=1, m=4):
        for f in faults:
            assert f.action in ACTIONS, f.action
        self.spec = spec
        self.m = m
        self.faults = list(faults)
        self.rng = random.Random(seed)
        self.lock = threading.Lock()
        self.buses = [spec.station(k).open() for k in range(segments)]
        self.specs = [spec.station(k) for k in range(segments)]
        self.counts = Counts()
        self.history = defaultdict(lambda: deque(maxlen=16))
        self.tick = -1
        self._stop = threading.Event()
        self._delayed = []  # heap of (due, seq, seg, id, data)
        self._held_until = {}  # id -> when its last held frame goes out
        self._seq = 0
        self._cv = threading.Condition(self.lock)
        self.errors = []
        # one thread forwards, in the order frames came in: a frame goes out
        # to every segment before the next frame does (as a broadcast bus
        # would), so no station sees an answer before what it answers
        self._fifo = queue.Queue()
        self._threads = [
            threading.Thread(target=self._rx, args=(k,), daemon=True) for k in range(segments)
        ] + [threading.Thread(target=self._timer, daemon=True), threading.Thread(target=self._forwarder, daemon=True)]

    def start(self):
        for t in self._threads:
            t.start()
        return self

    def stop(self):
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        for t in self._threads:
            t.join(timeout=5)
        for b in self.buses:
            b.shutdown()
        assert not self.errors, f"the gateway failed: {self.errors[:3]}"
        return self.counts

    # -- forwarding
    def _send(self, src, can_id, data):
        self._fifo.put((src, can_id, data))

    def _forwarder(self):
        try:
            while not (self._stop.is_set() and self._fifo.empty()):
                try:
                    src, can_id, data = self._fifo.get(timeout=0.05)
                except queue.Empty:
                    continue
                self._out(src, can_id, data)
        except Exception as e:  # noqa: BLE001
            self.errors.append(repr(e))

    def _out(self, src, can_id, data):
        for k, b in enumerate(self.buses):
            if k != src:
                b.send(self.specs[k].message(can_id, data))
        with self.lock:
            self.counts.forwarded += 1

    def _timer(self):
        try:
            while not self._stop.is_set():
                with self._cv:
                    now = time.monotonic()
                    if not self._delayed or self._delayed[0][0] > now:
                        wait = 0.05 if not self._delayed else min(0.05, self._delayed[0][0] - now)
                        self._cv.wait(timeout=wait)
                        continue
                    _, _, src, cid, data = heapq.heappop(self._delayed)
                self._send(src, cid, data)
        except Exception as e:  # noqa: BLE001
            self.errors.append(repr(e))

    def _rx(self, src):
        bus = self.buses[src]
        try:
            while not self._stop.is_set():
                msg = bus.recv(timeout=0.05)
                if msg is None or own(msg):
                    continue
                self._handle(src, msg)
        except Exception as e:  # noqa: BLE001
            self.errors.append(repr(e))

    def _handle(self, src, msg):
        cid, data = msg.arbitration_id, bytes(msg.data)
        original = data
        kc = protocol.classify(cid)
        kind = kc[0] if kc else "other"
        extra = []
        action = None
        with self.lock:
            self.counts.received += 1
            if kind == "sync" and len(data) == 7:
                self.tick = int.from_bytes(data[0:2], "little")
            hist = self.history[cid]
            for f in self.faults:
                if (
                    kind in f.kinds
                    and f.after_tick <= self.tick < f.before_tick
                    and self.rng.random() < f.rate
                ):
                    action = f.action
                    f.fired += 1
                    break
            if action == "corrupt":
                bit = self.rng.randrange(len(data) * 8)
                data = bytearray(data)
                data[bit // 8] ^= 1 << (bit % 8)
                data = bytes(data)
            elif action == "forge_crc":
                n = crc.crc_len(len(data))
                bit = self.rng.randrange((len(data) - n) * 8)
                forged = bytearray(data)
                forged[bit // 8] ^= 1 << (bit % 8)
                extra.append((cid, bytes(forged)))
            elif action == "forge_node":
                fake = kc[1] + self.m if kc[1] is not None else None
                if fake is None:
                    action = None  # a Sync has no node
                else:
                    fid = protocol.frame_id(kind, fake)
                    extra.append((fid, crc.seal(fid, data)))
            elif action == "replay":
                f_age = next(f.age for f in self.faults if f.action == "replay")
                if len(hist) >= f_age:
                    extra.append((cid, hist[-f_age]))
                else:
                    action = None
            hist.append(original)
            if action:
                self.counts.by_action[action] += 1
                self.counts.by_action_kind[(action, kind)] += 1
                self.counts.by_action_id[(action, cid)] += 1
                self.counts.by_src[(action, kind, "plant" if src == 0 else "node")] += 1
                if action == "corrupt":
                    self.counts.bad_from[src] += 1
                    self.counts.bad_ids[cid] += 1
                elif action in ("forge_crc", "forge_node"):
                    self.counts.bad_from[src] += 1
                    self.counts.bad_ids[extra[0][0]] += 1
            # a CAN sender's queue keeps its order: a frame held back holds
            # back the later frames of its stream (no reordering in a stream)
            now = time.monotonic()
            hold = None
            if action == "delay":
                hold = now + next(f.ms for f in self.faults if f.action == "delay") / 1000
            elif action != "drop" and self._held_until.get(cid, 0.0) > now:
                hold = self._held_until[cid]
            if hold is not None:
                hold = max(hold, self._held_until.get(cid, 0.0))
                self._held_until[cid] = hold
                copies = 2 if action == "duplicate" else 1
                for _ in range(copies):
                    self._seq += 1
                    heapq.heappush(self._delayed, (hold, self._seq, src, cid, data))
                self._cv.notify_all()
        if action != "drop" and hold is None:
            self._send(src, cid, data)
            if action == "duplicate":
                self._send(src, cid, data)
        for fid, fdata in extra:
            self._send(src, fid, fdata)


class Injector:
    """Frames sent onto a shared bus from a thread: garbage (random ids and
    lengths), error frames, or a flood of one id at a rate; only while the run
    is on (from the first Sync to the end-of-run Sync), so that every frame in
    `sent` reached stations that were listening."""

    def __init__(self, spec, mode, rate_hz, seed=1, flood_id=0x001):
        assert mode in ("garbage", "error", "flood")
        self.spec, self.mode, self.rate, self.flood_id = spec, mode, rate_hz, flood_id
        self.rng = random.Random(seed)
        self.bus = spec.open()
        self.sent = []  # (id, data)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._watch = threading.Thread(target=self._watcher, daemon=True)
        self.active = threading.Event()  # from the first Sync to the end-of-run Sync
        self.ended = threading.Event()
        self.before = 0  # frames sent before the run (not counted in sent)
        self.error = None

    def _watcher(self):
        try:
            while not self._stop.is_set():
                m = self.bus.recv(timeout=0.05)
                if m is None or m.arbitration_id != protocol.SYNC_ID or len(m.data) != 7:
                    continue
                if m.data[4] & protocol.SYNC_FLAG_END:
                    self.active.clear()
                    self.ended.set()
                elif not self.ended.is_set():
                    self.active.set()
        except Exception as e:  # noqa: BLE001
            self.error = e

    def _one(self):
        r = self.rng
        if self.mode == "error":
            return self.spec.message(0x4, bytes(8), error=True), (None, b"")
        if self.mode == "flood":
            data = bytes(r.randrange(256) for _ in range(8))
            return self.spec.message(self.flood_id, data), (self.flood_id, data)
        # garbage: half on the ids the plant and the nodes listen to
        if r.random() < 0.5:
            kind = r.choice(["actuation", "measurement", "reference", "heartbeat", "replan", "sync"])
            cid = protocol.frame_id(kind, None if kind == "sync" else r.randrange(4))
        else:
            cid = r.randrange(0x800)
        n = r.choice([0, 1, 3, 5, 7, 8, 12, 16, 20, 24, 32, 48, 64])
        data = bytes(r.randrange(256) for _ in range(n))
        return self.spec.message(cid, data), (cid, data)

    def _loop(self):
        period = 1.0 / self.rate
        nxt = time.monotonic()
        try:
            while not self._stop.is_set():
                if not self.active.is_set():
                    self._stop.wait(0.002)
                    nxt = time.monotonic()
                    continue
                msg, rec = self._one()
                self.bus.send(msg)
                self.sent.append(rec)
                nxt += period
                d = nxt - time.monotonic()
                if d > 0:
                    self._stop.wait(d)
        except Exception as e:  # noqa: BLE001
            self.error = e

    def start(self):
        self._watch.start()
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self._watch.join(timeout=5)
        self.bus.shutdown()
        assert self.error is None, f"the injector failed: {self.error!r}"
        return self.sent
