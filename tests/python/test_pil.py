"""Processor in the loop: the firmware image `dswmpc-pil` (Example 1's
tables, scripts/pil-image.sh) on the emulated Cortex-M4F as a live station
of the bus, beside host nodes and python-can.

- `dswmpc-sim run --pil`: node 1, then every node, as the image (QEMU, its
  serial CAN link bridged by `dswmpc-sim pil`); the trajectory must equal the
  all-host f32 run's bit for bit, the sniffer's capture must pass the
  protocol checks, and no deadline may pass.
- python-can's own `slcan` interface on the image's socket, as with a USB-CAN
  adapter: this test is the bridge between the image and the bus of a plant
  and three host nodes started by hand, and decodes every frame the image
  sends with the generated DBC.

The transport is the `transport` fixture (UDP multicast here; vcan in
tests/python/vcan)."""

import json
import threading

import can
import pytest

from dswmpc_bus import buses, pil, procs, protocol, runs, trajectory

SPEC = procs.example(1)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The in-process f32 run of Example 1 (the nodes' arithmetic of the target)."""
    out = tmp_path_factory.mktemp("pil-ref") / "inproc"
    return out, runs.inproc(SPEC, out)


@pytest.mark.parametrize("which", ["1", "all"])
def test_pil_nodes_equal_the_host_run(which, reference, transport, tmp_path):
    image = pil.image()
    ref_dir, ref = reference
    m, horizon = runs.spec_info(SPEC)
    db = protocol.load_dbc(runs.dbc(SPEC, tmp_path))
    bus = buses.BusSpec.fresh(transport)
    rec = buses.Recorder(bus).start()
    try:
        # the plant waits for every Actuation (no period); its deadline is
        # only the limit of a lost one, long enough for the emulated core
        # (in the VM: an emulator under an emulator)
        res, _ = runs.run(SPEC, tmp_path / "bus", bus=bus,
                          extra=["--pil", f"{which}={image}", "--deadline-ms", procs.ms(3000)],
                          timeout=procs.TIMEOUT_SCALE * 300)
    finally:
        msgs = rec.stop()
    rows = trajectory.rows(tmp_path / "bus")
    steps = len(rows) // m
    switches = trajectory.switch_ticks(rows)
    problems, counts = protocol.check_capture(msgs, db, m, horizon, steps, switches)
    assert not problems, "\n".join(problems)
    d = trajectory.diff(ref_dir, tmp_path / "bus")
    assert not d, "the PIL run differs from the host f32 run:\n" + "\n".join(d[:30])
    assert res["violations"] == ref["violations"] == 0

    report = json.loads((tmp_path / "bus" / "bus.json").read_text())
    plant = report["plant"]
    assert (plant["missing"], plant["late"], plant["deadline_ticks"]) == (0, 0, 0), plant
    images = [n for n in report["nodes"] if n["station"].endswith("(PIL)")]
    assert len(images) == (m if which == "all" else 1)
    for n in images:
        assert n["steps"] == steps and n["forced"] == 0 and n["missed_ticks"] == 0, n
        assert n["rejected"] == 0, n
        assert 0 < n["instructions_mean"] <= n["instructions_worst"], n
        us = n["instructions_worst"] * 1e6 / pil.BOARD_HZ
        print(f"\n{n['station']}: worst step {n['instructions_worst']} instructions "
              f"({us:.1f} us at 170 MHz), mean {n['instructions_mean']}")
    # the image's steps are in the rows: its instruction counts as solve_ns
    node1 = [r for r in rows if r["subsystem"] == "1"]
    assert all(0 < int(r["solve_ns"]) <= images[0]["instructions_worst"] for r in node1)


def test_a_period_too_short_for_the_image_degrades_without_stopping(transport, tmp_path):
    """At a 10 ms period the image's serial link alone takes longer than a
    tick (QEMU hands the UART one received byte every 0.1-0.2 ms, and node
    1 receives some 200 SLCAN bytes a tick): the image's deadline alarms fire
    (forced steps on its own clock), the plant counts the Actuations missing
    or late at its deadline and applies its fallback, and the run ends
    cleanly with the constraints kept. The image steps to the end: it
    neither crashes nor goes silent. Once a tick ended before it stepped, it
    is behind its link and steps as soon as its Measurement is in, until a
    step has its references again (without that rule it stepped at 3 of 30
    ticks here, the first three)."""
    image = pil.image()
    m, _ = runs.spec_info(SPEC)
    steps = 30
    bus = buses.BusSpec.fresh(transport)
    res, text = runs.run(SPEC, tmp_path / "bus", bus=bus, timeout=procs.TIMEOUT_SCALE * 300,
                         extra=["--pil", f"1={image}", "--period-ms", procs.ms(10), "--steps", steps])
    report = json.loads((tmp_path / "bus" / "bus.json").read_text())
    plant = report["plant"]
    node1 = report["nodes"][0]
    print(f"\nperiod 10 ms: plant missing {plant['missing']} late {plant['late']}, "
          f"image steps {node1['steps']} forced {node1['forced']} missed {node1['missed_ticks']}, violations {res['violations']}")
    assert plant["missing"] + plant["late"] > 0, plant
    # every tick is a step of the image or counted as missed: a Sync (or
    # the end of the run) came, through the backlog of the link, before the
    # image stepped
    assert node1["station"] == "node 1 (PIL)", node1
    assert node1["steps"] + node1["missed_ticks"] == steps, node1
    assert node1["forced"] > 0, node1
    # not silent: the image's steps reach into the run's second half
    rows = trajectory.rows(tmp_path / "bus")
    stepped = [int(r["t"]) for r in rows if r["subsystem"] == "1" and int(r["solve_ns"]) > 0]
    assert len(stepped) == node1["steps"], (stepped, node1)
    assert stepped and max(stepped) >= steps // 2, stepped
    assert res["violations"] == 0
    assert "% of the 10 ms period" in text


class Bridge:
    """python-can's slcan bus (the image) joined to the test's bus: what the
    image sends is recorded and forwarded, every other station's frame goes
    down the link (the image filters by its own acceptance rule)."""

    def __init__(self, slcan, spec, ended):
        self.slcan, self.spec, self.ended = slcan, spec, ended
        self.bus = spec.open()
        self.sent_by_image = []
        self.error = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self):
        try:
            while not self._stop.is_set():
                msg = self.slcan.recv(timeout=0.0005)
                if msg is not None:
                    self.sent_by_image.append(msg)
                    self.bus.send(self.spec.message(msg.arbitration_id, msg.data))
                msg = self.bus.recv(timeout=0.0005)
                if msg is not None and not buses.own(msg) and not msg.is_error_frame:
                    self.slcan.send(msg)
        except Exception as e:  # noqa: BLE001 - reported by stop()
            # the link closes when the image ends on the end-of-run Sync
            if not self.ended():
                self.error = e

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self.bus.shutdown()
        try:
            self.slcan.shutdown()  # sends C: the image may have ended already
        except can.CanOperationError:
            pass
        assert self.error is None, f"the bridge failed: {self.error!r}"
        return self.sent_by_image


def test_python_can_slcan_bridges_and_decodes_the_image(reference, transport, tmp_path):
    image = pil.image()
    ref_dir, _ = reference
    m, _ = runs.spec_info(SPEC)
    tables = runs.lower(SPEC, tmp_path)
    db = protocol.load_dbc(runs.dbc(SPEC, tmp_path))
    bus = buses.BusSpec.fresh(transport)
    with pil.Emulator(image, 1, tmp_path) as emu:
        bridge = Bridge(emu.slcan(timeout=procs.TIMEOUT_SCALE * 20), bus,
                        ended=emu.ended)
        try:
            with runs.Stations(SPEC, tables, lambda k: bus, tmp_path, m,
                               timeout=procs.TIMEOUT_SCALE * 120) as st:
                for i in range(2, m + 1):
                    st.start_node(i)
                st.start_plant(wait_ms=500)
                ps, _ = st.finish()
                rc = emu.wait(timeout=procs.TIMEOUT_SCALE * 30)
        finally:
            sent = bridge.stop()
        console = emu.console()
    assert rc == 0, console
    image_stats = pil.stats_line(console)
    assert image_stats["steps"] == 15 and image_stats["forced"] == 0, image_stats
    assert image_stats["malformed"] == 0 and image_stats["unsendable"] == 0, image_stats

    # every frame the image sent is one of node 1's and decodes with the DBC
    kinds = {}
    for msg in sent:
        kind, node = protocol.classify(msg.arbitration_id)
        assert node == 0, f"the image sent {msg.arbitration_id:#x}, not one of node 1's ids"
        signals = protocol.decode(db, msg)
        kinds.setdefault(kind, []).append(signals)
    assert {"actuation", "reference", "heartbeat"} <= set(kinds), sorted(kinds)
    # its Actuations are the steps the plant applied to subsystem 1
    rows = {int(r["t"]): r for r in trajectory.rows(st.out) if r["subsystem"] == "1"}
    acts = {a["Tick"]: a for a in kinds["actuation"]}
    assert sorted(acts) == sorted(rows), (sorted(acts), sorted(rows))
    for t, a in acts.items():
        assert a["Iterations"] == int(rows[t]["iterations"]), (t, a, rows[t])
        assert float(a["U0"]) == pytest.approx(float(rows[t]["u1"]), abs=1e-6), (t, a, rows[t])
    # and the plant's trajectory is the in-process run's
    ref_rows = [r for r in trajectory.rows(ref_dir)]
    got_rows = trajectory.rows(st.out)
    for col in ("x1", "x2", "u1", "mode"):
        diff = [(a["t"], a["subsystem"]) for a, b in zip(ref_rows, got_rows) if a[col] != b[col]]
        assert not diff, f"{col} differs from the in-process run at {diff[:10]}"
    print(f"\npython-can slcan bridge: the image sent {len(sent)} frames "
          f"({ {k: len(v) for k, v in kinds.items()} }), plant {ps}")


def _refused(args, tmp_path, name):
    """dswmpc-sim ARGS must fail with a message; its stderr."""
    p = procs.Proc(name, args, tmp_path, timeout=120)
    rc = p.wait(check=False)
    assert rc != 0, f"{name} was not refused:\n{p.describe()}"
    return p.stderr()


def test_bad_pil_arguments_are_refused_by_name(transport, tmp_path):
    """The image of other tables, a node the plant has not, an image that is
    not there, --pil without a real bus: each a clear refusal, no run."""
    image = pil.image()
    bus = buses.BusSpec.fresh(transport)
    other = runs.lower(procs.example(2), tmp_path)
    err = _refused(["pil", "--image", image, "--tables", other, "--id", 1, "--bus", bus.arg()],
                   tmp_path, "other-tables")
    assert "digest" in err and "DSWMPC_TABLES_RS" in err, err
    base = ["run", SPEC, "--no-plots", "--out", tmp_path / "out"]
    err = _refused([*base, "--bus", bus.arg(), "--pil", f"9={image}"], tmp_path, "node-9")
    assert "--pil 9" in err and "1..=4" in err, err
    err = _refused([*base, "--pil", f"1={image}"], tmp_path, "inproc")
    assert "--pil needs a real bus" in err, err
    err = _refused([*base, "--bus", bus.arg(), "--pil", "1"], tmp_path, "no-image")
    assert "expected K=IMAGE" in err, err
    err = _refused(["pil", "--image", tmp_path / "missing.elf", "--spec", SPEC, "--id", 1,
                    "--bus", bus.arg()], tmp_path, "missing")
    assert "missing.elf" in err and "no such file" in err, err
