"""The pty way in: ``python -m animajaw virtual-bus`` as a separate process, driven by the
unmodified ``dynamixel_sdk.PortHandler`` on the device it prints (and by ``socket://`` through
``animajaw.hw.sdk.UrlPortHandler`` on its TCP port).

These run in real time, so timing checks are loose lower bounds only. Every server started
here is killed in the fixture's finaliser whatever happens in the test.
"""

from __future__ import annotations

import os
import re
import select
import signal
import subprocess
import sys
import time

import pytest
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler, PortHandler

from animajaw.hw.sdk import UrlPortHandler

pytestmark = pytest.mark.pty

BAUD = 57600
LED, PROFILE_VELOCITY, PRESENT_POSITION = 65, 112, 132
START_TIMEOUT_S = 20.0
READY = re.compile(r"serving .* at (\d+) bps")
TCP = re.compile(r"socket://127\.0\.0\.1:(\d+)")


def _readline(stream, timeout_s: float) -> str:
    ready, _, _ = select.select([stream], [], [], timeout_s)
    if not ready:
        raise TimeoutError(f"no line from the virtual bus within {timeout_s} s")
    return stream.readline()


class Server:
    def __init__(self, proc, device, link, banner):
        self.proc, self.device, self.link, self.banner = proc, device, link, banner
        self.started_s = time.monotonic()  # about when it began serving (the fault clock's 0)

    def tcp_port(self) -> int:
        m = TCP.search(self.banner)
        assert m, self.banner
        return int(m.group(1))


@pytest.fixture
def start_bus(tmp_path):
    procs = []

    def start(*extra, link_name="dxl", servos=("1:xm430-w350", "2:xl330-m288"), baud=BAUD):
        link = tmp_path / link_name
        cmd = [sys.executable, "-m", "animajaw", "virtual-bus", "--baud", str(baud), "--link", str(link)]
        for servo in servos:
            cmd += ["--servo", servo]
        cmd += list(extra)
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(proc)
        device = _readline(proc.stdout, START_TIMEOUT_S).strip()
        banner = _readline(proc.stderr, START_TIMEOUT_S)
        assert READY.search(banner), banner
        return Server(proc, device, link, banner)

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            stream.close()


@pytest.fixture
def ph():
    return PacketHandler(2.0)


def _open(name, baud=BAUD):
    port = PortHandler(name)
    assert port.openPort()  # the SDK opens at 1 Mbps ...
    assert port.setBaudRate(baud)  # ... and closes and reopens at the new rate
    return port


def test_sdk_ping_read_write_and_sync_read(start_bus, ph):
    server = start_bus()
    assert re.fullmatch(r"/dev/pts/\d+", server.device), server.device
    assert os.path.islink(server.link) and os.path.realpath(server.link) == server.device
    port = _open(server.device)
    try:
        # no --wire-time: a long read is quicker than its bytes would take on the wire
        assert _timed_read(ph, port, 200, repeats=5) < 0.9 * (200 + 11) * 10 / BAUD
        assert ph.ping(port, 1) == (1020, COMM_SUCCESS, 0)
        assert ph.ping(port, 2) == (1200, COMM_SUCCESS, 0)
        assert ph.ping(port, 3)[1] == COMM_RX_TIMEOUT
        assert ph.write1ByteTxRx(port, 2, LED, 1) == (COMM_SUCCESS, 0)
        assert ph.read1ByteTxRx(port, 2, LED) == (1, COMM_SUCCESS, 0)
        assert ph.write4ByteTxRx(port, 1, PROFILE_VELOCITY, 123456 % 32768) == (COMM_SUCCESS, 0)
        assert ph.read4ByteTxRx(port, 1, PROFILE_VELOCITY) == (123456 % 32768, COMM_SUCCESS, 0)
        assert ph.read2ByteTxRx(port, 1, 0) == (1020, COMM_SUCCESS, 0)
        group = GroupSyncWrite(port, ph, PROFILE_VELOCITY, 4)
        group.addParam(1, list((77).to_bytes(4, "little")))
        group.addParam(2, list((88).to_bytes(4, "little")))
        assert group.txPacket() == COMM_SUCCESS
        read = GroupSyncRead(port, ph, PROFILE_VELOCITY, 24)  # 112 .. 135
        read.addParam(1)
        read.addParam(2)
        assert read.txRxPacket() == COMM_SUCCESS
        assert read.getData(1, PROFILE_VELOCITY, 4) == 77 and read.getData(2, PROFILE_VELOCITY, 4) == 88
        assert read.getData(1, PRESENT_POSITION, 4) == 2048 and read.getData(2, PRESENT_POSITION, 4) == 2048
    finally:
        port.closePort()


def test_port_close_reopen_and_baud_changes(start_bus, ph):
    server = start_bus()
    port = _open(str(server.link))  # through the link this time
    try:
        assert ph.ping(port, 1)[1:] == (COMM_SUCCESS, 0)
        assert port.setBaudRate(BAUD)  # closes and reopens the port
        assert ph.ping(port, 2)[1:] == (COMM_SUCCESS, 0)
        port.closePort()
        assert port.openPort() and port.setBaudRate(BAUD)
        assert ph.ping(port, 1)[1:] == (COMM_SUCCESS, 0)
        # a client at the wrong baud hears nothing, as on a real bus
        assert port.setBaudRate(1_000_000)
        assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT
        assert ph.read1ByteTxRx(port, 2, LED)[1] == COMM_RX_TIMEOUT
        assert port.setBaudRate(BAUD)
        assert ph.ping(port, 1) == (1020, COMM_SUCCESS, 0)
        assert ph.ping(port, 2) == (1200, COMM_SUCCESS, 0)
        # a second client after the first closed (one at a time, as on a serial port)
        port.closePort()
        other = _open(server.device)
        try:
            assert ph.ping(other, 2) == (1200, COMM_SUCCESS, 0)
            # a servo's Baud Rate change takes effect after its reply; the client follows it
            assert ph.write1ByteTxRx(other, 1, 8, 3) == (COMM_SUCCESS, 0)  # 3 = 1 Mbps
            assert ph.ping(other, 1)[1] == COMM_RX_TIMEOUT
            assert ph.ping(other, 2)[1] == COMM_SUCCESS
            assert other.setBaudRate(1_000_000)
            assert ph.ping(other, 1) == (1020, COMM_SUCCESS, 0)
            assert ph.ping(other, 2)[1] == COMM_RX_TIMEOUT
        finally:
            other.closePort()
    finally:
        port.closePort()
    assert server.proc.poll() is None


def _timed_read(ph, port, length, repeats=3):
    best = float("inf")
    for _ in range(repeats):
        t = time.monotonic()
        data, comm, error = ph.readTxRx(port, 1, 0, length)
        best = min(best, time.monotonic() - t)
        assert comm == COMM_SUCCESS and error == 0 and len(data) == length
    return best


def test_wire_time_makes_a_read_take_the_bytes_time(start_bus, ph):
    length = 200
    wire_s = (length + 11) * 10 / BAUD  # the status packet's bytes at 57600 bps, 10 bits each
    server = start_bus("--wire-time")
    port = _open(server.device)
    try:
        assert _timed_read(ph, port, length) >= 0.9 * wire_s  # ~37 ms
    finally:
        port.closePort()


def test_wire_time_counts_the_instructions_bytes_too(start_bus, ph):
    """A Sync Read naming 201 IDs (ID 1 first) is 215 bytes: ID 1 hears it when its last byte
    is in, 37 ms after the first at 57600 bps (10 bits a byte), and answers after its 0.5 ms
    Return Delay Time with 15 bytes: 40 ms in all, where timing only the reply gave 3 ms."""
    ids = [1, *range(10, 210)]
    request_bytes = 7 + 1 + 4 + len(ids) + 2
    due_s = (request_bytes + 15) * 10 / BAUD + 250 * 2e-6
    server = start_bus("--wire-time")
    port = _open(server.device)
    try:
        t = time.monotonic()
        assert ph.syncReadTx(port, PRESENT_POSITION, 4, ids, len(ids), False) == COMM_SUCCESS
        data, comm, error = ph.readRx(port, 1, 4)
        elapsed = time.monotonic() - t
        assert (comm, error, len(data)) == (COMM_SUCCESS, 0, 4)
        assert elapsed >= 0.99 * due_s, (elapsed, due_s)
    finally:
        port.closePort()


@pytest.mark.parametrize("sig, client_open", [(signal.SIGTERM, True), (signal.SIGINT, False)])
def test_signal_stops_cleanly_and_removes_the_link(start_bus, ph, sig, client_open):
    server = start_bus()
    port = _open(server.device)
    try:
        assert ph.ping(port, 1)[1] == COMM_SUCCESS
        if not client_open:
            port.closePort()
        server.proc.send_signal(sig)
        assert server.proc.wait(timeout=10) == 0
        assert not os.path.lexists(server.link)
        assert "stopped" in server.proc.stderr.read()
    finally:
        port.closePort()


def _garbage(seed: int) -> bytes:
    """Random bytes and broken packets (bad CRCs, absurd lengths, lone headers)."""
    import random

    rng = random.Random(seed)
    parts = [rng.randbytes(rng.randint(1, 64)) for _ in range(200)]
    parts += [b"\xff\xff\xfd\x00\x01\xff\xff\x02", b"\xff\xff\xfd\x00\xfe\x07\x00\x02\x84\x00"] * 20
    rng.shuffle(parts)
    return b"".join(parts)


def test_tcp_socket_clients(start_bus, ph):
    import serial
    import socket

    server = start_bus("--tcp", "0")
    # garbage first, on both ways in: the server must survive it and answer what follows
    with serial.Serial(server.device, BAUD, timeout=0) as raw:
        raw.write(_garbage(1))
    with socket.create_connection(("127.0.0.1", server.tcp_port()), timeout=5) as sock:
        sock.sendall(_garbage(2))
    time.sleep(0.05)  # longer than the 1.5 ms after which a partial packet is dropped
    assert server.proc.poll() is None
    port = UrlPortHandler(f"socket://127.0.0.1:{server.tcp_port()}")
    assert port.openPort() and port.setBaudRate(BAUD)
    try:
        assert ph.ping(port, 1) == (1020, COMM_SUCCESS, 0)
        assert ph.ping(port, 2) == (1200, COMM_SUCCESS, 0)
        assert ph.write1ByteTxRx(port, 1, LED, 1) == (COMM_SUCCESS, 0)
        assert ph.read1ByteTxRx(port, 1, LED) == (1, COMM_SUCCESS, 0)
        read = GroupSyncRead(port, ph, PRESENT_POSITION, 4)
        read.addParam(1)
        read.addParam(2)
        assert read.txRxPacket() == COMM_SUCCESS and read.getData(2, PRESENT_POSITION, 4) == 2048
    finally:
        port.closePort()
    # the pty serves the same bus: it sees what the TCP client wrote
    pty = _open(server.device)
    try:
        assert ph.read1ByteTxRx(pty, 1, LED) == (1, COMM_SUCCESS, 0)
        # a pty client at another baud does not deafen TCP clients (a socket has no baud)
        assert pty.setBaudRate(1_000_000)
        assert ph.ping(pty, 1)[1] == COMM_RX_TIMEOUT
        port = UrlPortHandler(f"socket://127.0.0.1:{server.tcp_port()}")
        assert port.openPort()
        try:
            assert ph.ping(port, 1) == (1020, COMM_SUCCESS, 0)
        finally:
            port.closePort()
        assert ph.ping(pty, 1)[1] == COMM_RX_TIMEOUT  # and the pty client is still at 1 Mbps
    finally:
        pty.closePort()


def test_protocol1_ax12a_over_the_pty(start_bus):
    server = start_bus(servos=("1:ax-12a", "5:ax-12a"), baud=1_000_000)
    ph1 = PacketHandler(1.0)
    port = _open(server.device, baud=1_000_000)
    try:
        assert ph1.ping(port, 1) == (12, COMM_SUCCESS, 0)
        assert ph1.ping(port, 5) == (12, COMM_SUCCESS, 0)
        assert ph1.read2ByteTxRx(port, 5, 36) == (512, COMM_SUCCESS, 0)
        assert ph1.write2ByteTxRx(port, 5, 32, 200) == (COMM_SUCCESS, 0)
        assert ph1.read2ByteTxRx(port, 5, 32) == (200, COMM_SUCCESS, 0)
        assert ph1.write2ByteTxRx(port, 5, 30, 2000) == (COMM_SUCCESS, 0x08)  # range flag
        assert port.setBaudRate(57600)
        assert ph1.ping(port, 1)[1] == COMM_RX_TIMEOUT
    finally:
        port.closePort()


def test_faults_option_mutes_and_cuts_power(start_bus, ph):
    server = start_bus("--faults", "mute=2,lose=1@2s")
    port = _open(server.device)
    try:
        assert ph.ping(port, 2)[1] == COMM_RX_TIMEOUT
        if time.monotonic() - server.started_s < 1.8:  # (a loaded machine may be slower)
            assert ph.ping(port, 1) == (1020, COMM_SUCCESS, 0)
        time.sleep(max(0.0, server.started_s + 2.5 - time.monotonic()))
        assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT
    finally:
        port.closePort()


def _cli_error(capsys, *args, code: int = 1) -> str:
    """Run ``animajaw virtual-bus ARGS`` in this process (it fails before serving): its one line."""
    from animajaw.cli import main

    assert main(["virtual-bus", *args]) == code
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("args, code, words", [
    (["--servo", "1:no-such-servo"], 2, ["no-such-servo"]),
    (["--servo", "1:xm430-w350", "--faults", "drop=2"], 2, ["drop", "probability"]),
    (["--servo", "1:xm430-w350", "--faults", "lose=3@1s"], 2, ["servo 3", "a servo of the bus (1)"]),
    (["--servo", "1:xm430-w350", "--link", "{tmp}/no/dxl"], 1, ["--link", "{tmp}/no/dxl", "No such file"]),
    (["--servo", "1:xm430-w350", "--servo", "1:xl330-m288"], 2, ["each ID once", "1:xl330-m288"]),
    (["--servo", "1:xm430-w350", "--baud", "12345"], 2, ["12345", "a baud rate"]),
    (["--servo", "1:xm430-w350", "--baud", "19200"], 2, ["19200", "servo 1 (xm430-w350) can be set to"]),
])
def test_bad_arguments_fail_with_one_line(capsys, tmp_path, args, code, words):
    line = _cli_error(capsys, *[a.format(tmp=tmp_path) for a in args], code=code)
    assert line.startswith("animajaw virtual-bus: error: ")
    for word in words:
        assert word.format(tmp=tmp_path) in line, line


def test_link_never_replaces_an_existing_file(capsys, tmp_path):
    precious = tmp_path / "precious.txt"
    precious.write_text("recorded data")
    line = _cli_error(capsys, "--servo", "1:xm430-w350", "--link", str(precious))
    assert "--link" in line and "it would be replaced" in line, line
    assert precious.read_text() == "recorded data"


def test_faults_are_counted_printed_and_logged(start_bus, ph, tmp_path, monkeypatch):
    """What the bus injected is said when it stops (each kind counted) and, with --fault-log,
    written one JSON line per event as it happens: the counts agree with the log."""
    import json

    import dynamixel_sdk.port_handler

    # every timeout here must be a dropped reply, not a late one: the SDK's reply timeout is
    # twice its module's latency timer plus 2 ms, 34 ms, which a starved bus process missed
    # under load 7 on the 2 cores (a late reply counted as a drop)
    monkeypatch.setattr(dynamixel_sdk.port_handler, "LATENCY_TIMER", 100)

    log = tmp_path / "faults.jsonl"
    server = start_bus("--faults", "drop=0.5,mute=2,seed=3", "--fault-log", str(log))
    assert "faults drop=0.5,mute=2,seed=3" in server.banner
    port = _open(server.device)
    try:
        answers = [ph.ping(port, 1)[1] for _ in range(20)]
    finally:
        port.closePort()
    server.proc.send_signal(signal.SIGINT)
    assert server.proc.wait(timeout=10) == 0
    err = server.proc.stderr.read()
    events = [json.loads(line) for line in log.read_text().splitlines()]
    drops = sum(1 for e in events if e["kind"] == "drop")
    assert drops == answers.count(COMM_RX_TIMEOUT) and 0 < drops < 20
    assert [e for e in events if e["kind"] == "mute"] == [{"t_s": 0.0, "servo": 2, "kind": "mute", "detail": "on"}]
    assert f"faults injected: {drops} drop, 1 mute; each one in {log}" in err


def test_the_fault_log_replaces_an_existing_file_only_when_asked(start_bus, capsys, tmp_path):
    log = tmp_path / "faults.jsonl"
    log.write_text("an earlier run's log\n")
    line = _cli_error(capsys, "--servo", "1:xm430-w350", "--faults", "drop=0.5", "--fault-log", str(log))
    assert "--fault-log" in line and "a new file (use --overwrite" in line, line
    assert log.read_text() == "an earlier run's log\n"
    server = start_bus("--faults", "mute=2", "--fault-log", str(log), "--overwrite")
    server.proc.send_signal(signal.SIGINT)
    assert server.proc.wait(timeout=10) == 0
    assert log.read_text() == '{"t_s": 0.0, "servo": 2, "kind": "mute", "detail": "on"}\n'


def test_tcp_port_in_use_fails_with_one_line(capsys):
    import socket

    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        line = _cli_error(capsys, "--servo", "1:xm430-w350", "--tcp", str(port))
    assert "--tcp" in line and str(port) in line and "in use" in line, line


def _stopped(proc, timeout_s: float = 5.0) -> None:
    """SIGSTOP ``proc`` and wait until the kernel has stopped it (state T)."""
    os.kill(proc.pid, signal.SIGSTOP)
    deadline = time.monotonic() + timeout_s
    while open(f"/proc/{proc.pid}/stat").read().rsplit(")", 1)[1].split()[0] != "T":
        assert time.monotonic() < deadline, "the virtual bus did not stop"
        time.sleep(0.001)


def test_a_flush_right_after_a_sync_write_loses_what_the_pty_still_holds_not_over_tcp(start_bus, ph):
    """What the README says of the pty way in: bytes a client wrote that the server has not
    read yet are still in the pty, and a client that discards its pending output
    (``reset_output_buffer``, tcflush TCOFLUSH) right after an instruction that gets no reply (a
    Sync Write) throws them away, where a real UART has already sent them. Over TCP nothing is
    lost. The server is held (SIGSTOP) and its side of the pty kept full (4 KB of line noise
    first, which the servos ignore), as on a busy machine, so the Sync Write is still in the pty
    when the client flushes."""
    import serial

    from animajaw.protocol.constants import BROADCAST_ID, Instruction
    from animajaw.protocol.packet2 import encode_instruction
    from animajaw.protocol.params import build_sync_write

    def sync_write(value):
        return encode_instruction(BROADCAST_ID, Instruction.SYNC_WRITE,
                                  build_sync_write(PROFILE_VELOCITY, 4, [(1, value.to_bytes(4, "little"))]))

    def arrives(client, port, value):
        _stopped(server.proc)
        try:
            client.write(bytes(4096) + sync_write(value))
            client.reset_output_buffer()
        finally:
            os.kill(server.proc.pid, signal.SIGCONT)
        got, comm, error = ph.read4ByteTxRx(port, 1, PROFILE_VELOCITY)  # after it, on the same line
        assert (comm, error) == (COMM_SUCCESS, 0)
        return got == value

    server = start_bus("--tcp", "0")
    # the read-backs wait long for their reply: the server has just been resumed
    pty_port = UrlPortHandler(server.device, latency_ms=250.0)
    tcp_port = UrlPortHandler(f"socket://127.0.0.1:{server.tcp_port()}", latency_ms=250.0)
    assert pty_port.openPort() and pty_port.setBaudRate(BAUD) and tcp_port.openPort()
    pty = serial.Serial(server.device, BAUD, timeout=0, write_timeout=5)
    try:
        assert [arrives(pty, pty_port, value) for value in (11, 12, 13)] == [False, False, False]
        assert [arrives(tcp_port.ser, tcp_port, value) for value in (21, 22, 23)] == [True, True, True]
        pty.write(sync_write(31))
        pty.flush()  # tcdrain, the harmless flush: nothing is discarded
        assert ph.read4ByteTxRx(pty_port, 1, PROFILE_VELOCITY) == (31, COMM_SUCCESS, 0)
    finally:
        pty_port.closePort()
        tcp_port.closePort()
        pty.close()
