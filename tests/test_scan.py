"""`animajaw scan`: servos found at their baud and protocol only, with model, firmware and
profile; unknown model numbers; the USB latency timer warning (fake sysfs tree).

In-process tests drive the real SDK over a VirtualPortHandler in virtual time; the pty tests run
`animajaw virtual-bus` and `animajaw scan` as separate processes (the scan's bauds are kept few:
each Protocol 2.0 broadcast ping waits the SDK's fixed ~0.8 s)."""

from __future__ import annotations

import os
import re
import select
import subprocess
import sys

import pytest

from animajaw.cli import main
from animajaw.clock import VirtualClock
from animajaw.emulator import build_bus
from animajaw.errors import CommError
from animajaw.hw.scan import (ALL_BAUD_RATES, COMMON_BAUD_RATES, LatencyTimer, latency_warning,
                              parse_ids, planned_steps, scan, usb_serial_latency)
from animajaw.hw.sdk import VirtualPortHandler

START_TIMEOUT_S = 20.0


def _factory(bus, clock=None):
    clock = clock or VirtualClock()
    return lambda: VirtualPortHandler(bus, clock)


# ---- in process ---------------------------------------------------------------------------------
def test_finds_servos_at_their_baud_only_with_model_firmware_profile():
    bus = build_bus([(1, "xm430-w350"), (7, "xl330-m288")], baud_bps=1_000_000)
    steps = []
    result = scan(_factory(bus), bauds=(57600, 1_000_000, 115200), protocols=(2,),
                  progress=lambda n, what: steps.append(what))
    got = [(s.servo_id, s.baud_bps, s.protocol, s.model_number, s.firmware_version, s.profile_key)
           for s in result.servos]
    # model numbers and firmware from the e-manual / the profiles (XM430-W350 1020, XL330-M288 1200)
    assert got == [(1, 1_000_000, 2, 1020, 46, "xm430-w350"), (7, 1_000_000, 2, 1200, 46, "xl330-m288")]
    assert len(steps) == planned_steps((57600, 1_000_000, 115200), (2,), range(253), False) == 3


def test_protocol1_bus_found_by_unicast_pings_and_not_by_protocol2():
    bus = build_bus([(3, "ax-12a"), (9, "ax-12a")], baud_bps=1_000_000)
    clock = VirtualClock()
    bus.servo_any(9).table.set("firmware_version", 30)
    result = scan(_factory(bus, clock), bauds=(1_000_000,), protocols=(2, 1), ids=range(0, 20),
                  thorough=True)
    assert [(s.servo_id, s.protocol, s.model_number, s.firmware_version, s.profile_key)
            for s in result.servos] == [(3, 1, 12, 24, "ax-12a"), (9, 1, 12, 30, "ax-12a")]
    assert "firmware 24" in result.servos[1].note and result.servos[0].note == ""
    # IDs outside the range asked are not pinged
    assert scan(_factory(bus, clock), bauds=(1_000_000,), protocols=(1,), ids=range(4, 9)).servos == ()


def test_broadcast_miss_recovered_by_thorough(monkeypatch):
    from animajaw.hw import scan as scanning

    bus = build_bus([(1, "xm430-w350"), (4, "xm430-w350")], baud_bps=57600)
    monkeypatch.setattr(scanning, "_broadcast", lambda port, ph, ids: {})  # a broadcast lost entirely
    assert scan(_factory(bus), bauds=(57600,), protocols=(2,), ids=range(6)).servos == ()
    steps = []
    found = scan(_factory(bus), bauds=(57600,), protocols=(2,), ids=range(6), thorough=True,
                 progress=lambda n, what: steps.append(n))
    assert len(steps) == 1 + 6 == planned_steps((57600,), (2,), range(6), True)
    assert [(s.servo_id, s.model_number, s.firmware_version) for s in found.servos] == [(1, 1020, 46), (4, 1020, 46)]


def test_corrupt_replies_reported_not_listed():
    from animajaw.emulator import FaultInjector
    from animajaw.hw.scan import CorruptReply

    faults = FaultInjector()
    faults.configure(5, corrupt=1.0)  # every reply of ID 5 garbled
    bus = build_bus([(2, "ax-12a"), (5, "ax-12a")], baud_bps=1_000_000, faults=faults)
    result = scan(_factory(bus), bauds=(1_000_000,), protocols=(1,), ids=range(8))
    assert [s.servo_id for s in result.servos] == [2]
    assert result.corrupt == (CorruptReply(1_000_000, 1, 5),)


def test_unknown_model_number():
    bus = build_bus([(1, "xm430-w350")], baud_bps=57600)
    bus.servo_any(1).table.set("model_number", 1030)  # XM430-W210: no shipped profile
    (servo,) = scan(_factory(bus), bauds=(57600,), protocols=(2,)).servos
    assert (servo.model_number, servo.profile_key, servo.profile_label) == (1030, None, "unknown model")


def test_bad_baud_is_one_line_error():
    bus = build_bus([(1, "xm430-w350")])
    with pytest.raises(CommError, match="12345 bps"):
        scan(_factory(bus), bauds=(12345,), protocols=(2,))


def test_parse_ids():
    assert parse_ids("0-3,7,2") == (0, 1, 2, 3, 7)
    for bad in ("a", "5-2", "0-253", "-1"):
        with pytest.raises(ValueError):
            parse_ids(bad)


def test_default_and_all_bauds():
    assert COMMON_BAUD_RATES[:2] == (57600, 1_000_000) and set(COMMON_BAUD_RATES) <= set(ALL_BAUD_RATES)
    assert len(ALL_BAUD_RATES) == 17


# ---- latency timer --------------------------------------------------------------------------
def _fake_sysfs(tmp_path, device="ttyUSB0", value="16\n"):
    folder = tmp_path / "sys" / "bus" / "usb-serial" / "devices" / device
    folder.mkdir(parents=True)
    (folder / "latency_timer").write_text(value)
    by_id = tmp_path / "dev" / "serial" / "by-id"
    by_id.mkdir(parents=True)
    (tmp_path / "dev" / device).write_text("")
    link = by_id / "usb-FTDI_USB__-__Serial_Converter_FT0-if00-port0"
    link.symlink_to(tmp_path / "dev" / device)
    return tmp_path / "sys", link


def test_latency_timer_through_symlink_and_warning(tmp_path):
    sysfs, link = _fake_sysfs(tmp_path)
    timer = usb_serial_latency(str(link), sysfs)
    assert timer == LatencyTimer("ttyUSB0", str(sysfs / "bus/usb-serial/devices/ttyUSB0/latency_timer"), 16)
    text = latency_warning(timer)
    assert "16 ms" in text and f"echo 1 | sudo tee {timer.path}" in text and "udev" in text
    assert latency_warning(LatencyTimer("ttyUSB0", "x", 1)) is None
    assert usb_serial_latency("socket://127.0.0.1:7000", sysfs) is None
    assert usb_serial_latency(str(tmp_path / "dev" / "ttyACM0"), sysfs) is None


def test_cli_warns_about_latency_before_scanning(tmp_path, capsys):
    sysfs, link = _fake_sysfs(tmp_path)
    # the fake device is not a serial port: the warning comes first, then one error line
    rc = main(["scan", "--port", str(link), "--sysfs-root", str(sysfs), "--baud", "57600", "--no-progress"])
    out, err = capsys.readouterr()
    assert rc == 1
    assert "USB serial latency timer: 16 ms" in out
    assert "warning: USB serial latency timer of ttyUSB0 is 16 ms" in err and "sudo tee" in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("animajaw scan: error: ") and "--port" in last and "this is a file" in last


# ---- over a pty -----------------------------------------------------------------------------
@pytest.fixture
def start_bus():
    procs = []

    def start(*servos, baud):
        cmd = [sys.executable, "-m", "animajaw", "virtual-bus", "--baud", str(baud)]
        for servo in servos:
            cmd += ["--servo", servo]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(proc)
        ready, _, _ = select.select([proc.stdout], [], [], START_TIMEOUT_S)
        assert ready, "virtual bus did not start"
        return proc.stdout.readline().strip()

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        proc.stdout.close()
        proc.stderr.close()


@pytest.fixture
def scan_cli(capsys):
    """`animajaw scan` in this process (the bus is the separate process)."""

    def run(*args):
        rc = main(["scan", "--no-progress", *args])
        out, err = capsys.readouterr()
        return rc, out, err

    return run


def _rows(out):
    return re.findall(r"^\s+(\d+)\s+(\d+)\s+([12])\.0\s+(\d+)\s+(\d+)\s+(\S+)", out, re.M)


@pytest.mark.pty
def test_pty_protocol2_found_at_the_bus_baud_only(start_bus, scan_cli):
    device = start_bus("1:xm430-w350", "5:xl330-m288", baud=1_000_000)
    rc, out, err = scan_cli("--port", device, "--baud", "2000000", "--baud", "1000000",
                             "--protocol", "2")
    assert rc == 0, err
    assert _rows(out) == [("1", "1000000", "2", "1020", "46", "xm430-w350"),
                          ("5", "1000000", "2", "1200", "46", "xl330-m288")]
    assert "latency timer: n/a" in out and "warning" not in err


@pytest.mark.pty
def test_pty_protocol1_ax12a_and_nothing_elsewhere(start_bus, scan_cli):
    device = start_bus("4:ax-12a", baud=57600)
    rc, out, err = scan_cli("--port", device, "--baud", "1000000", "--baud", "57600",
                             "--protocol", "1", "--ids", "0-8")
    assert rc == 0, err
    # 1 Mbps finds nothing on a 57600 bus (Protocol 2.0 finding nothing on an AX bus: in process)
    assert _rows(out) == [("4", "57600", "1", "12", "24", "ax-12a")]
    rc, out, err = scan_cli("--port", device, "--baud", "115200", "--protocol", "1", "--ids", "0-8")
    assert rc == 1 and _rows(out) == [] and "no servo answered" in err


def test_latency_choice():
    from animajaw.hw.scan import choose_latency_ms

    timer = LatencyTimer("ttyUSB0", "x", 16)
    assert choose_latency_ms("/dev/ttyUSB0", timer) == 16.0
    assert choose_latency_ms("/dev/ttyUSB0", timer, 2.5) == 2.5
    assert choose_latency_ms("/dev/pts/4", None) == 2.0  # ports.PTY_LATENCY_MS, as run uses
    assert choose_latency_ms("socket://127.0.0.1:7000", None) == 16.0


@pytest.mark.parametrize("latency_ms", [1.0, 16.0])
def test_missed_pings_cost_the_ports_timeout(latency_ms):
    # ten absent IDs, Protocol 1.0 at 1 Mbps: each ping waits the SDK's timeout for a 6-byte
    # status, 6 x 0.01 ms + 2 x latency + 2 ms (animajaw.hw.sdk._PacketTimeout), plus the
    # 6-byte instruction on the wire
    bus = build_bus([(1, "ax-12a")], baud_bps=1_000_000)
    clock = VirtualClock()
    factory = lambda: VirtualPortHandler(bus, clock, latency_ms=latency_ms)  # noqa: E731
    t0 = clock.now_s()
    assert scan(factory, bauds=(1_000_000,), protocols=(1,), ids=range(100, 110)).servos == ()
    per_ping_ms = (clock.now_s() - t0) * 1e3 / 10
    expected_ms = 6 * 0.01 + 2 * latency_ms + 2.0
    assert expected_ms - 0.01 <= per_ping_ms <= expected_ms + 0.3


def test_run_and_calibrate_choose_the_latency_scan_chooses(tmp_path):
    """One choice for every command: a USB adapter's latency timer, a pty's 2 ms (also through
    a link to it), else the SDK's 16 ms; run's default follows it (it was 16 on a pty)."""
    import os

    from animajaw.hw.ports import PTY_LATENCY_MS, adapter_latency_ms
    from animajaw.hw.sdk import DEFAULT_LATENCY_MS

    sysfs, link = _fake_sysfs(tmp_path, value="4\n")
    assert adapter_latency_ms(str(link), sysfs_root=sysfs)[0] == 4.0
    master, slave = os.openpty()
    try:
        pty = os.ttyname(slave)
        alias = tmp_path / "dxl"
        alias.symlink_to(pty)
        assert adapter_latency_ms(pty)[0] == adapter_latency_ms(str(alias))[0] == PTY_LATENCY_MS
    finally:
        os.close(master)
        os.close(slave)
    assert adapter_latency_ms("socket://127.0.0.1:9")[0] == DEFAULT_LATENCY_MS
    assert adapter_latency_ms("/dev/ttyS0", sysfs_root=sysfs)[0] == DEFAULT_LATENCY_MS


def test_run_on_a_pty_defaults_to_the_ptys_latency(tmp_path):
    import os

    from animajaw.cli import build_parser
    from animajaw.cli import run as run_cmd
    from animajaw.hw.ports import PTY_LATENCY_MS

    master, slave = os.openpty()
    try:
        args = build_parser().parse_args(["run", "--rig", "hinge-xm430", "--motion", "surprise",
                                          "--port", os.ttyname(slave),
                                          "--telemetry", str(tmp_path / "t.jsonl")])
        assert args.latency_ms is None
        run_cmd.check(args)
        assert args.latency_ms == PTY_LATENCY_MS
        given = build_parser().parse_args(["run", "--rig", "hinge-xm430", "--port", os.ttyname(slave),
                                           "--latency-ms", "7", "--telemetry", str(tmp_path / "u.jsonl")])
        run_cmd.check(given)
        assert given.latency_ms == 7.0
    finally:
        os.close(master)
        os.close(slave)
    assert list(tmp_path.iterdir()) == []  # checking writes nothing


@pytest.mark.parametrize("command", ["run", "calibrate", "scan"])
def test_latency_help_states_the_choice_the_command_makes(command):
    """--latency-ms's help gives the figures adapter_latency_ms uses (scan's said 4 ms for a
    pty after the pty's figure became 2 ms)."""
    from animajaw.cli import build_parser
    from animajaw.hw.ports import PTY_LATENCY_MS
    from animajaw.hw.sdk import DEFAULT_LATENCY_MS

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    (action,) = [a for a in sub._actions if "--latency-ms" in a.option_strings]
    assert f"{PTY_LATENCY_MS:g} ms for a pseudo-terminal" in action.help
    assert f"else {DEFAULT_LATENCY_MS:g})" in action.help
    assert not re.search(r"\b(\d+) ms for a pty", action.help), action.help
