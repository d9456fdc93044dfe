"""The processor-in-the-loop image (`dswmpc-pil`, scripts/pil-image.sh) as
the tests meet it: its path (DSWMPC_PIL_IMAGE, set by scripts/test-python.sh
and scripts/test-vcan.sh), and QEMU started by hand with the image's UART0 as
a TCP server, for python-can's `slcan` interface to connect to
(`socket://127.0.0.1:PORT`)."""

import os
import pathlib
import shutil
import socket
import subprocess
import time

import can

# the board whose clock the step times are quoted at (NUCLEO-G474RE)
BOARD_HZ = 170_000_000


def image():
    """The image of Example 1, built by the test scripts; fails (never
    skips) without it."""
    p = os.environ.get("DSWMPC_PIL_IMAGE")
    assert p, "DSWMPC_PIL_IMAGE is not set: run the suites through scripts/test-python.sh (scripts/pil-image.sh builds it)"
    p = pathlib.Path(p)
    assert p.is_file(), f"DSWMPC_PIL_IMAGE={p}: no such file (scripts/pil-image.sh)"
    assert shutil.which("qemu-system-arm"), "qemu-system-arm is not installed (scripts/setup.sh)"
    return p


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Emulator:
    """QEMU running the image as node `node` (1-based), its UART0 a TCP server
    on `port` that waits for its client before the core starts; the console
    (semihosting) in logdir/pil-NODE.out. A context manager that kills it."""

    def __init__(self, elf, node, logdir, deadline_us=500_000):
        self.port = free_port()
        self.out_path = pathlib.Path(logdir) / f"pil-{node}.out"
        self._out = open(self.out_path, "w")
        self.proc = subprocess.Popen(
            [
                "qemu-system-arm", "-cpu", "cortex-m4", "-machine", "mps2-an386",
                "-display", "none", "-monitor", "none", "-icount", "shift=0",
                "-semihosting-config",
                f"enable=on,target=native,arg=pil,arg=node={node},arg=deadline_us={deadline_us}",
                "-chardev", f"socket,id=can0,host=127.0.0.1,port={self.port},server=on,wait=on,nodelay=on",
                "-serial", "chardev:can0", "-kernel", str(elf),
            ],
            stdin=subprocess.DEVNULL, stdout=self._out, stderr=subprocess.STDOUT,
        )

    def slcan(self, timeout=20):
        """python-can's slcan bus on the image's socket, opened as python-can
        opens an adapter (bit rate, then `O`): retried until QEMU listens."""
        until = time.monotonic() + timeout
        while True:
            assert self.proc.poll() is None, f"QEMU exited ({self.proc.returncode}): {self.console()}"
            try:
                return can.Bus(
                    interface="slcan",
                    channel=f"socket://127.0.0.1:{self.port}",
                    bitrate=500_000,
                    sleep_after_open=0,
                )
            except can.CanInitializationError:
                assert time.monotonic() < until, f"QEMU did not listen on {self.port} within {timeout} s"
                time.sleep(0.05)

    def ended(self, within=5):
        """True if QEMU exits within `within` s (its socket closes first)."""
        try:
            self.proc.wait(timeout=within)
            return True
        except subprocess.TimeoutExpired:
            return False

    def console(self):
        if not self._out.closed:
            self._out.flush()
        return self.out_path.read_text()

    def wait(self, timeout):
        rc = self.proc.wait(timeout=timeout)
        self._out.close()
        return rc

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._out.close()
        return False


def stats_line(text):
    """The image's `pil stats` line as a dict of ints."""
    line = next(ln for ln in text.splitlines() if ln.startswith("pil stats "))
    return {k: int(v) for k, v in (w.split("=") for w in line.split()[2:])}
