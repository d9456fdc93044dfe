"""dswmpc-sim runs: `run` (in process or over a bus), `dbc`, `lower`, and the
stations of a bus started by hand (`node` x M and `plant`), with the stats
lines they print."""

import os
import pathlib
import shutil
import tomllib

from . import stats
from .procs import Procs, sim


def spec_info(spec):
    """(subsystems, horizon) of a spec file."""
    d = tomllib.loads(pathlib.Path(spec).read_text())
    return len(d["subsystem"]), int(d["horizon"])


def dbc(spec, tmp):
    out = pathlib.Path(tmp) / (pathlib.Path(spec).stem + ".dbc")
    sim(["dbc", spec, "--out", out], tmp, f"dbc-{out.stem}", timeout=60)
    return out


def prebuilt(name):
    """A file or directory made beforehand on the host (scripts/test-vcan.sh
    sets DSWMPC_PREBUILT: in the VM, without KVM, every design takes a
    minute), or None."""
    d = os.environ.get("DSWMPC_PREBUILT")
    if d and (pathlib.Path(d) / name).exists():
        return pathlib.Path(d) / name
    return None


def inproc(spec, out, steps=15):
    """The in-process run of spec (`run --bus inproc`) in out; the summary line."""
    pre = prebuilt(f"inproc-{pathlib.Path(spec).stem}-{steps}")
    if pre is not None:
        shutil.copytree(pre, out)
        return stats.run_line((pre / "stdout.txt").read_text())
    res, _ = run(spec, out, extra=["--steps", steps])
    return res


def carried_tables(spec):
    """The tables file of spec made before the suite, or None (another
    spec): scripts/test-python.sh lowers the paper examples once, and
    scripts/test-vcan.sh gives the VM's own design (or, with --suites, the
    host's file, the bytes its design check compares with); both set
    DSWMPC_TABLES_DIR."""
    d = os.environ.get("DSWMPC_TABLES_DIR")
    p = pathlib.Path(d or ".") / (pathlib.Path(spec).stem + "-tables.bin")
    return p if d and p.exists() else None


def lower(spec, tmp):
    """The tables file of spec: the one carried in (carried_tables), else
    made now."""
    pre = carried_tables(spec)
    if pre is not None:
        return pre
    out = pathlib.Path(tmp) / (pathlib.Path(spec).stem + "-tables.bin")
    sim(["lower", spec, "--out", out], tmp, f"lower-{out.stem}", timeout=120)
    return out


def run(spec, out, bus=None, extra=(), timeout=120, name=None):
    """`dswmpc-sim run SPEC --out OUT --no-plots [--bus B] EXTRA`; the parsed
    summary line and the whole stdout."""
    out = pathlib.Path(out)
    args = ["run", spec, "--out", out, "--no-plots"]
    if bus is not None:
        args += ["--bus", bus.arg()]
    args += list(extra)
    # the tables made once before the suite, not a design per run (minutes
    # in the VM under TCG, seconds on the host); the tests still compare the
    # run with an in-process run of the same tables
    pre = carried_tables(spec)
    if pre is not None and "--controller" not in args:
        args += ["--tables", pre]
    text = sim(args, out.parent, name or f"run-{out.name}", timeout=timeout)
    return stats.run_line(text), text


class Stations:
    """M node processes and a plant, each on the bus spec `bus_of(k)` (k = 0
    the plant, k = i node i), started by hand: a context manager that kills
    whatever is left. `start_nodes()`, then `start_plant()`, then `finish()`."""

    def __init__(self, spec, tables, bus_of, workdir, m, node_args=(), plant_args=(), steps=15, timeout=120):
        self.spec, self.tables, self.bus_of = spec, tables, bus_of
        self.work = pathlib.Path(workdir)
        self.m, self.steps, self.timeout = m, steps, timeout
        self.node_args, self.plant_args = list(node_args), list(plant_args)
        self.procs = Procs(self.work)
        self.nodes = {}
        self.plant = None
        self.out = self.work / "out"

    def __enter__(self):
        self.procs.__enter__()
        return self

    def __exit__(self, *exc):
        return self.procs.__exit__(*exc)

    def start_node(self, i, tag=""):
        p = self.procs.start(
            f"node-{i}{tag}",
            ["node", "--tables", self.tables, "--id", i, "--bus", self.bus_of(i).arg(),
             "--record", self.work / f"node-{i}{tag}.jsonl", *self.node_args],
            timeout=self.timeout,
        )
        p.wait_for_line("dswmpc-node ready", timeout=30)
        self.nodes[i] = p
        return p

    def start_nodes(self):
        for i in range(1, self.m + 1):
            self.start_node(i)

    def start_plant(self, wait_ms=200):
        self.plant = self.procs.start(
            "plant",
            ["plant", self.spec, "--tables", self.tables, "--bus", self.bus_of(0).arg(),
             "--out", self.out, "--steps", self.steps, "--wait-ms", wait_ms, *self.plant_args],
            timeout=self.timeout,
        )
        return self.plant

    def finish(self):
        """Wait for the plant and every node; (plant stats, {i: node stats})."""
        self.plant.wait()
        ps = stats.plant_line(self.plant.stdout())
        ns = {}
        for i, p in self.nodes.items():
            p.wait()
            ns[i] = stats.node_line(p.stdout())
        return ps, ns
