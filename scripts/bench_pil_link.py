"""The emulated serial link's receive rate (docs/benchmarks.md, "Processor in
the loop"): QEMU runs the PIL image (scripts/pil-image.sh) with its UART0 a
TCP client of this script, which opens the channel and sends bursts of N
`V` commands (2 bytes each) and times the N answers. Prints microseconds
per received byte per burst size.

    python3 scripts/bench_pil_link.py firmware/target/pil/example1.elf
"""

import socket
import subprocess
import sys
import time


def main(elf):
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    qemu = subprocess.Popen(
        ["qemu-system-arm", "-cpu", "cortex-m4", "-machine", "mps2-an386",
         "-display", "none", "-monitor", "none", "-icount", "shift=0",
         "-semihosting-config", "enable=on,target=native,arg=pil,arg=node=1,arg=deadline_us=3000",
         "-chardev", f"socket,id=can0,host=127.0.0.1,port={port},nodelay=on",
         "-serial", "chardev:can0", "-kernel", elf],
        stdout=subprocess.DEVNULL,
    )
    try:
        conn, _ = listener.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

        def burst(payload, answers):
            t = time.perf_counter()
            conn.sendall(payload)
            got = b""
            while got.count(b"\r") < answers:
                got += conn.recv(65536)
            return time.perf_counter() - t

        burst(b"O\r", 1)
        for n in (1, 10, 100, 1000):
            dt = burst(b"V\r" * n, n)
            print(f"{n:5d} commands ({2 * n} bytes in): {dt * 1e3:8.2f} ms, {dt / (2 * n) * 1e6:6.1f} us per byte")
    finally:
        qemu.kill()
        qemu.wait()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "firmware/target/pil/example1.elf")
