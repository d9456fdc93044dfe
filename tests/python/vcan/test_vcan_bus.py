"""The host's bus suites over virtual CAN (socketcan, CAN FD) in the VM. The
VM has no KVM: every design, and so every `run` and `plant` start, takes a
minute or two, so this is a subset: the sniffer on vcan0 (example 1),
`run --isolate` through the gateway on vcan0..vcan4, error frames
(python-can Message(is_error_frame=True)) on a shared vcan0, and node 1 as
the firmware image on the emulated core (`run --pil`). The test bodies
are the host's (tests/python/test_*.py, imported as modules so that pytest
collects only the tests named here); the `transport` fixture
(vcan/conftest.py) makes them open socketcan. The tables and the in-process
reference runs are made on the host beforehand (scripts/test-vcan.sh,
DSWMPC_PREBUILT); timeouts and the bus clocks are scaled
(DSWMPC_TIMEOUT_SCALE, DSWMPC_TIME_SCALE)."""

import test_faults as faults
import test_pil as pil_tests
import test_protocol as protocol_tests
from test_faults import inproc, tables  # noqa: F401 - fixtures, used by name
from test_pil import reference  # noqa: F401 - a fixture, used by name


def test_vcan_sniffer_example1(transport, tmp_path):
    protocol_tests.test_sniffer(1, transport, tmp_path)


def test_vcan_gateway_passthrough_run_isolate(transport, tmp_path, inproc):  # noqa: F811
    faults.test_gateway_passthrough_run_isolate(transport, tmp_path, inproc)


def test_vcan_error_frames(transport, tmp_path, tables, inproc):  # noqa: F811
    faults.test_shared_bus_noise("error", 300, transport, tmp_path, tables, inproc)


def test_vcan_pil_node1(transport, tmp_path, reference):  # noqa: F811
    pil_tests.test_pil_nodes_equal_the_host_run("1", reference, transport, tmp_path)
