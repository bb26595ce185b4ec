"""The controller as users run it: `animajaw run` on a serial port (a virtual bus on a pty),
killed outright (the bus watchdog stops the servos) or losing its port (a clear non-zero exit)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from animajaw.control.records import End, TickRecord, parse_record
from animajaw.hw.sdk import PacketHandler, PortHandler

pytestmark = pytest.mark.pty
BAUD = 1_000_000


def _start_bus(tmp_path):
    out = open(tmp_path / "bus.out", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "animajaw", "virtual-bus", "--servo", "1:xm430-w350",
                             "--baud", str(BAUD)], stdout=out, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        out.seek(0)
        line = out.readline().strip()
        if line:
            return proc, line
        time.sleep(0.05)
    proc.kill()
    raise RuntimeError("virtual-bus printed no device path")


def _start_run(tmp_path, device, telemetry):
    # a 400 ms watchdog: on a loaded machine (load 6-8 on 2 cores) the controller's own stalls
    # reach 150 ms, and a 100 ms watchdog expired before the kill this test is about; the SDK's
    # 16 ms adapter latency for the reply timeouts: with 2 ms the starved bus process missed five
    # replies in a row and the run ended (servo lost) before the bus was killed
    return subprocess.Popen(
        [sys.executable, "-m", "animajaw", "run", "--rig", "hinge-xm430", "--motion", "chew",
         "--param", "cycles=60", "--port", device, "--baud", str(BAUD), "--latency-ms", "16",
         "--configure", "--watchdog-ms", "400", "--telemetry", str(telemetry)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_ticks(path, n, run, timeout_s=120.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().count('"type":"tick"') >= n:
            return
        if run.poll() is not None:
            raise AssertionError(f"the run ended early ({run.returncode}): {run.stderr.read()[-2000:]}")
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} ticks in {path} after {timeout_s} s")


@pytest.fixture
def processes():
    procs = []
    yield procs
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


def test_killed_controller_leaves_the_servos_stopped_by_the_watchdog(tmp_path, processes):
    bus, device = _start_bus(tmp_path)
    processes.append(bus)
    telemetry = tmp_path / "run.jsonl"
    run = _start_run(tmp_path, device, telemetry)
    processes.append(run)
    _wait_ticks(telemetry, 150, run)
    run.send_signal(signal.SIGKILL)  # no chance to stop the servos itself
    run.wait(timeout=10)
    time.sleep(1.0)  # well past the 400 ms watchdog
    port = PortHandler(device)
    assert port.openPort() and port.setBaudRate(BAUD)
    ph = PacketHandler(2.0)
    try:
        watchdog, result, _ = ph.read1ByteTxRx(port, 1, 98)
        assert result == 0 and watchdog == 0xFF  # expired
        torque, _, _ = ph.read1ByteTxRx(port, 1, 64)
        assert torque == 1  # holding, not limp
        first, _, _ = ph.read4ByteTxRx(port, 1, 132)
        moving, _, _ = ph.read1ByteTxRx(port, 1, 122)
        time.sleep(0.2)
        second, _, _ = ph.read4ByteTxRx(port, 1, 132)
        assert moving == 0 and first == second  # stopped mid-motion
        # the goal can no longer move it: the servo refuses until the watchdog is cleared
        _, error = ph.write4ByteTxRx(port, 1, 116, first + 100)
        assert error & 0x7F == 0x04
    finally:
        port.closePort()
    # everything up to the kill is in the telemetry
    lines = telemetry.read_text().splitlines()
    ticks = [parse_record(json.loads(x)) for x in lines[:-1] if '"type":"tick"' in x]
    assert len(ticks) >= 140  # the last line may have been cut by the kill
    assert all(isinstance(t, TickRecord) for t in ticks)
    assert [t.k for t in ticks] == sorted(t.k for t in ticks)


def test_vanishing_port_ends_the_run_with_a_clear_message(tmp_path, processes):
    bus, device = _start_bus(tmp_path)
    processes.append(bus)
    telemetry = tmp_path / "run.jsonl"
    run = _start_run(tmp_path, device, telemetry)
    processes.append(run)
    _wait_ticks(telemetry, 100, run)
    bus.kill()  # the pty disappears under the controller
    out, err = run.communicate(timeout=30)
    assert run.returncode in (3, 4), err
    last = err.strip().splitlines()[-1]
    assert last.startswith("animajaw run: ") and str(telemetry) in last
    assert "lost" in last
    end = parse_record(json.loads(telemetry.read_text().splitlines()[-1]))
    assert isinstance(end, End) and end.exit_code == run.returncode
