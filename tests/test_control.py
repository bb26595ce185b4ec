"""The hardware-in-the-loop controller on virtual servos: long faulty runs, servo loss, hardware
errors, deadlines, telemetry and the envelope's guarantee on every command sent."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from animajaw.motions.source import load_motion as build
from animajaw.control.runner import prepare, run_setup
from animajaw.control.session import EXIT_FAULT, EXIT_OK, EXIT_STARTUP, RunOptions
from animajaw.control.records import (VERSION, End, Event, FaultKind, Header, ServoEntry, TickFault,
                                      TickRecord)
from animajaw.control.telemetry import read_telemetry
from animajaw.errors import DataFileError
from animajaw.emulator import FaultInjector, parse_fault_spec
from animajaw.kinematics.rigfile import load_rig
from animajaw.kinematics.pose import JawPose


def _run(tmp_path, rig_name="hinge-xm430", motion=("chew", ["cycles=2"]), faults=None, rate_hz=100.0,
         options=None, name="run.jsonl"):
    rig = load_rig(rig_name)
    trajectory = build(motion[0], motion[1], None)
    setup = prepare(rig, virtual=True, virtual_time=True, faults=faults, telemetry_path=tmp_path / name,
                    sync_telemetry=False, options=options or RunOptions(rate_hz=rate_hz))
    result = run_setup(setup, trajectory)
    return rig, setup, result, read_telemetry(tmp_path / name), trajectory


def _assert_commands_inside_envelope(rig, telemetry):
    """Every command sent lies inside the joint limits, the servo limits and the pose envelope,
    and moves no joint faster than its velocity limit (checked from the ticks alone)."""
    period = 1.0 / telemetry.header.rate_hz
    for joint in rig.joints:
        sid = joint.servo.servo_id
        ticks = telemetry.ticks_of("cmd_ticks", sid)
        lo, hi = joint.limit_ticks()
        slo, shi = joint.servo.position_limit_ticks()
        assert np.all(ticks >= max(lo, slo)) and np.all(ticks <= min(hi, shi)), joint.name
        k = np.array([t.k for t in telemetry.ticks])
        steps = np.diff(k)
        rate_rad_s = np.abs(np.diff(ticks)) * joint.rad_per_tick / (steps * period)
        # one tick of rounding per period on top of the limit
        assert np.all(rate_rad_s <= joint.velocity_limit_rad_s + 1.5 * joint.rad_per_tick / period), joint.name
    poses = telemetry.poses("cmd_pose")
    for row in poses:
        assert rig.envelope.contains(JawPose.from_array(row), tol=1e-6)


@pytest.mark.slow
def test_ten_minute_chewing_run_with_drops_and_corruption(tmp_path):
    faults = parse_fault_spec("drop=0.02,corrupt=0.01,seed=11")
    # ten minutes of chewing at the habitual 1.4 Hz: 840 cycles
    # at 25 Hz (15,000 ticks) to keep the suite's time in bounds; the loop is the same at any rate
    rig, setup, result, tel, traj = _run(tmp_path, motion=("chew", ["cycles=840"]), faults=faults,
                                         rate_hz=25.0)
    assert traj.duration_s >= 600.0
    assert result.exit_code == EXIT_OK, result.message
    assert len(tel.ticks) == result.stats["ticks"] >= 15_000
    # every injected fault is in the telemetry exactly once
    logged = [(e.t_s, e.servo_id, e.kind) for t in tel.ticks for e in t.injected or ()]
    logged += [(e.t_s, e.servo_id, e.kind) for e in tel.end.injected or ()]
    injected = [(e.t_s, e.servo_id, e.kind) for e in faults.events]
    assert logged == injected
    kinds = {k for _, _, k in injected}
    assert kinds == {"drop", "corrupt"}
    n_replies = len(tel.ticks) + 10  # about one reply per tick, plus start-up traffic
    assert 0.01 * n_replies < sum(k == "drop" for _, _, k in injected) < 0.03 * n_replies
    # faults were absorbed: retried within the tick or marked stale, never fatal
    assert result.stats["retries"] + result.stats["stale_reads"] > 0
    _assert_commands_inside_envelope(rig, tel)


def test_deadlines_are_absolute_in_virtual_time(tmp_path):
    rig, setup, result, tel, traj = _run(tmp_path, motion=("chew", ["cycles=1"]), rate_hz=200.0)
    assert result.exit_code == EXIT_OK
    deadlines = np.array([t.deadline_s for t in tel.ticks])
    ks = np.array([t.k for t in tel.ticks])
    period = 1.0 / 200.0
    # deadline k is t0 + k * period exactly: no drift accumulates
    np.testing.assert_allclose(deadlines - deadlines[0], ks * period, atol=1e-9)
    starts = np.array([t.start_s for t in tel.ticks])
    assert np.all(starts >= deadlines - 1e-12)
    # the motion is sampled at the tick's own time, not at "whenever the tick ran"
    t_s = np.array([t.t_s for t in tel.ticks])
    np.testing.assert_allclose(t_s - t_s[0], ks * period, atol=1e-9)


def test_overrun_is_counted_and_the_motion_keeps_real_time(tmp_path, monkeypatch):
    from animajaw.hw.servobus import ServoBus

    original = ServoBus.collect_state
    calls = {"n": 0}

    def slow_read(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 20:  # one read takes 3.5 periods
            self.port.clock.advance(0.035)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(ServoBus, "collect_state", slow_read)
    rig, setup, result, tel, traj = _run(tmp_path, motion=("chew", ["cycles=1"]))
    assert result.stats["overruns"] == 1
    assert result.stats["skipped"] == 3
    ks = [t.k for t in tel.ticks]
    gap = [b - a for a, b in zip(ks, ks[1:]) if b - a > 1]
    assert gap == [4]  # ticks 20..22 were skipped, not stretched


def test_servo_power_cut_mid_run_stops_safely(tmp_path):
    faults = FaultInjector(seed=1)
    faults.cut_power_at(0.5, 3)
    rig, setup, result, tel, traj = _run(tmp_path, rig_name="full-6dof", faults=faults)
    assert result.exit_code == EXIT_FAULT
    assert result.reason == "servo_lost"
    assert "servo 3 lost" in result.message
    assert tel.end.reason == "servo_lost" and tel.end.exit_code == EXIT_FAULT
    stale = [t for t in tel.ticks if 3 in t.stale]
    assert len(stale) == 5  # lost_after_ticks
    # the other servos were told to stop: watchdog disarmed, torque held (policy hold)
    vbus = setup.virtual_bus
    for servo in vbus.servos:
        if servo.id != 3:
            assert servo.table.get("torque_enable") == 1
            assert servo.table.get("bus_watchdog") == 0
    _assert_commands_inside_envelope(rig, tel)


def test_overload_ends_the_run_with_the_bit_names(tmp_path):
    faults = parse_fault_spec("error=1:0x20@0.8s")
    options = RunOptions(rate_hz=100.0, stop_policy="torque_off")
    rig, setup, result, tel, traj = _run(tmp_path, faults=faults, options=options)
    assert result.exit_code == EXIT_FAULT
    assert result.reason == "hardware_error"
    assert "servo 1" in result.message and "overload" in result.message
    last = tel.ticks[-1]
    assert last.deadline_s >= 0.8 - 0.01  # the virtual clock: faults count from the first traffic
    assert any(f.kind == FaultKind.HARDWARE_ERROR for f in last.faults)
    assert setup.virtual_bus.servo_any(1).table.get("torque_enable") == 0


def test_model_mismatch_refuses_to_start(tmp_path):
    rig = load_rig("hinge-xm430")
    trajectory = build("chew", ["cycles=1"], None)
    setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=tmp_path / "t.jsonl",
                    sync_telemetry=False)
    setup.virtual_bus.servo_any(1).table.set("model_number", 1200)
    result = run_setup(setup, trajectory)
    assert result.exit_code == EXIT_STARTUP
    assert "model number 1200" in result.message and "1020" in result.message
    # refused at start: no telemetry left behind (a retry is not refused for it), nothing hidden
    assert not result.telemetry_kept and list(tmp_path.iterdir()) == []


def test_a_run_refused_at_start_keeps_the_file_it_was_to_overwrite(tmp_path):
    rig = load_rig("hinge-xm430")
    earlier = tmp_path / "t.jsonl"
    earlier.write_text("an earlier run\n")
    setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=earlier, sync_telemetry=False,
                    overwrite=True)
    setup.virtual_bus.servo_any(1).table.set("model_number", 1200)
    assert run_setup(setup, build("chew", ["cycles=1"], None)).exit_code == EXIT_STARTUP
    assert earlier.read_text() == "an earlier run\n" and list(tmp_path.iterdir()) == [earlier]
    setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=earlier, sync_telemetry=False,
                    overwrite=True)
    assert run_setup(setup, build("chew", ["cycles=1"], None)).exit_code == 0
    tel = read_telemetry(earlier)  # replaced once the run started
    assert tel.ticks and tel.end.reason == "completed" and list(tmp_path.iterdir()) == [earlier]


def test_eeprom_mismatch_is_refused_without_configure(tmp_path):
    rig = load_rig("hinge-xm430")
    trajectory = build("chew", ["cycles=1"], None)
    setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=tmp_path / "t.jsonl",
                    sync_telemetry=False)
    setup.session.options.configure = False
    result = run_setup(setup, trajectory)
    assert result.exit_code == EXIT_STARTUP
    assert "--configure" in result.message and "servo 1" in result.message


def test_start_blends_from_where_the_jaw_is(tmp_path):
    rig = load_rig("hinge-xm430")
    trajectory = build("chew", ["cycles=1"], None)
    setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=tmp_path / "t.jsonl",
                    sync_telemetry=False)
    servo = setup.virtual_bus.servo_any(1)
    joint = rig.joints[0]
    open_ticks = joint.goal_ticks(math.radians(-30.0))  # jaw left half open
    servo.physics.reset(open_ticks, 0.0)
    result = run_setup(setup, trajectory)
    assert result.exit_code == EXIT_OK
    tel = read_telemetry(tmp_path / "t.jsonl")
    cmd = tel.ticks_of("cmd_ticks", 1)
    # the first command is next to where the jaw was, not where the motion starts
    assert abs(cmd[0] - open_ticks) <= 3
    assert np.max(np.abs(np.diff(cmd))) * joint.rad_per_tick * 100 <= joint.velocity_limit_rad_s + 0.2


def test_telemetry_survives_a_crash_mid_line_and_refuses_overwrite(tmp_path):
    rig, setup, result, tel, traj = _run(tmp_path, motion=("chew", ["cycles=1"]))
    path = tmp_path / "run.jsonl"
    text = path.read_text()
    lines = text.splitlines()
    cut = "\n".join(lines[:40]) + "\n" + lines[40][: len(lines[40]) // 2]
    crashed = tmp_path / "crashed.jsonl"
    crashed.write_text(cut)
    again = read_telemetry(crashed)
    assert again.truncated
    assert len(again.ticks) == sum(1 for line in lines[:40] if '"type":"tick"' in line)
    # a second run onto the same file is refused: the recorded run is not lost
    with pytest.raises(Exception) as info:
        _run(tmp_path, motion=("chew", ["cycles=1"]))
    assert "run.jsonl" in str(info.value) and "--overwrite" in str(info.value)
    assert path.read_text() == text


def test_telemetry_records_reach_the_file_at_once_and_never_wait_for_a_sync(tmp_path, monkeypatch):
    """Each record is in the file (the kernel's page cache) as soon as write() returns, so a
    killed process loses nothing already written; while the writer thread is inside fdatasync
    (which can hold an append up for tens of ms), records are handed to the thread, which writes
    them in order when the sync returns."""
    import threading
    from animajaw.control import telemetry as telemetry_mod

    in_sync, release, syncs = threading.Event(), threading.Event(), []
    real_sync = telemetry_mod.os.fdatasync

    def slow_sync(fd):
        syncs.append(fd)
        in_sync.set()
        assert release.wait(10.0)
        real_sync(fd)

    monkeypatch.setattr(telemetry_mod.os, "fdatasync", slow_sync)
    path = tmp_path / "t.jsonl"
    writer = telemetry_mod.TelemetryWriter(path, sync=True)
    writer.commit()  # a run that has started (before, the records go to a hidden starting file)
    writer.write(TickRecord(k=0, t_s=0.0, cmd_ticks={1: 2048}))
    # no sync was in progress: the record is already readable by another process
    assert json.loads(path.read_text().splitlines()[0])["k"] == 0
    assert in_sync.wait(10.0)  # the thread is now stuck in its sync
    for k in range(1, 5):
        writer.write(TickRecord(k=k, t_s=0.01 * k, cmd_ticks={1: 2048}))  # returns at once, the sync notwithstanding
    assert writer.handed_over == 4
    assert len(path.read_text().splitlines()) == 1  # held by the thread until the sync returns
    release.set()
    writer.close()
    assert [json.loads(line)["k"] for line in path.read_text().splitlines()] == [0, 1, 2, 3, 4]
    assert len(syncs) >= 2  # the held records were synced too
    with pytest.raises(ValueError, match="closed"):
        writer.write(TickRecord(k=5, t_s=0.05, cmd_ticks={1: 2048}))


def test_broken_telemetry_lines_are_named(tmp_path):
    bad = tmp_path / "bad.jsonl"
    header = Header(rig="hinge-xm430", rate_hz=100.0).to_json()
    bad.write_text(json.dumps(header) + "\nnot json\n{}\n")
    with pytest.raises(DataFileError) as info:
        read_telemetry(bad)
    assert "bad.jsonl" in str(info.value) and "line 2" in str(info.value)
    other = tmp_path / "other.jsonl"
    other.write_text('{"hello": 1}\n')
    with pytest.raises(DataFileError) as info:
        read_telemetry(other)
    assert "other.jsonl" in str(info.value) and "header" in str(info.value)
    tick = tmp_path / "tick.jsonl"  # a tick without its commanded ticks
    tick.write_text(json.dumps(header) + "\n" + json.dumps({"type": "tick", "k": 0, "t_s": 0.0}) + "\n")
    with pytest.raises(DataFileError, match=r"tick.jsonl: line 2.cmd_ticks"):
        read_telemetry(tick)


def test_telemetry_of_a_newer_format_version_is_refused_in_one_line(tmp_path):
    newer = tmp_path / "newer.jsonl"
    newer.write_text(json.dumps({**Header(rig="hinge-xm430", rate_hz=100.0).to_json(), "version": VERSION + 1})
                     + "\n")
    with pytest.raises(DataFileError) as info:
        read_telemetry(newer)
    message = str(info.value)
    assert "\n" not in message and "newer.jsonl: line 1.version" in message
    assert f"= {VERSION + 1}:" in message and f"from 1 to {VERSION}" in message


def test_records_read_back_as_written(tmp_path):
    """Every record kind round-trips through a file: the types the loop writes are the types
    readers get, including the injected fault events and a stale servo's missing read-back."""
    from animajaw.control.telemetry import TelemetryWriter
    from animajaw.emulator import FaultEvent

    header = Header(rig="hinge-xm430", rate_hz=50.0, motion="chew", parts=(("chew", 0.0, 1.5, "chew"),),
                    servos=(ServoEntry(1, "xm430-w350", "jaw_hinge", "hinge"),), port="virtual:x",
                    baud=1_000_000, virtual=True)
    tick = TickRecord(k=3, t_s=0.06, cmd_ticks={1: 2100}, deadline_s=1.06, start_s=1.0601, end_s=1.0612,
                      want_pose=JawPose(0.2), cmd_pose=JawPose(0.19, (0.001, 0.0, 0.002)),
                      rb_pose=JawPose(0.18), rb_ticks={1: None}, current_raw={1: None}, stale=[1],
                      faults=[TickFault(1, FaultKind.STALE, "no status packet")],
                      interventions=["rate:hinge:rate 0.2 -> 0.19"], read="fast_sync",
                      injected=[FaultEvent(1.0605, 1, "drop")])
    fresh = TickRecord(k=4, t_s=0.08, cmd_ticks={1: 2101}, rb_ticks={1: 2096}, read="fast_sync")
    end = End(2.0, "completed", "motion completed", 0, "hold", {"ticks": 2}, [FaultEvent(1.9, 1, "corrupt")])
    path = tmp_path / "t.jsonl"
    with TelemetryWriter(path, sync=False) as w:
        for record in (header, Event(0.5, "armed", {"watchdog_ms": 100}), tick, fresh, end):
            w.write(record)
    tel = read_telemetry(path)
    assert tel.header == header and tel.ticks == [tick, fresh] and tel.end == end
    assert tel.events == [Event(0.5, "armed", {"watchdog_ms": 100})]
    assert tick.err_ticks == {1: None} and fresh.err_ticks == {1: -5}
    assert json.loads(path.read_text().splitlines()[3])["err_ticks"] == {"1": -5}
    assert tel.ticks_of("rb_ticks", 1).tolist()[1] == 2096 and math.isnan(tel.ticks_of("rb_ticks", 1)[0])


def _cli(*argv):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "animajaw", *argv], capture_output=True, text=True,
                          timeout=120)


def test_run_with_a_broken_rig_file_says_which_key(tmp_path):
    from animajaw.resources import data_dir

    text = (data_dir("sim") / "rigs" / "hinge-xm430.toml").read_text()
    broken = tmp_path / "broken-rig.toml"
    broken.write_text(text.replace('model = "xm430-w350"', 'model = "xm999"'))
    proc = _cli("run", "--rig", str(broken), "--motion", "chew", "--virtual", "--virtual-time",
                "--telemetry", str(tmp_path / "t.jsonl"))
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "broken-rig.toml" in lines[0] and "model" in lines[0] and "xm999" in lines[0]
    assert not (tmp_path / "t.jsonl").exists()


def test_run_with_a_broken_motion_file_says_which_key(tmp_path):
    broken = tmp_path / "bad-motion.csv"
    broken.write_text("t_s,hinge_rad,tx_m,ty_m,tz_m,throat_up_m,throat_forward_m\n0,0,0,0,0,0,0\n"
                      "0.1,nan,0,0,0,0,0\n")
    proc = _cli("run", "--rig", "hinge-xm430", "--motion", str(broken), "--virtual", "--virtual-time",
                "--telemetry", str(tmp_path / "t.jsonl"))
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "bad-motion.csv" in lines[0]


def test_run_cli_reports_the_fault_and_the_telemetry_path(tmp_path):
    telemetry = tmp_path / "t.jsonl"
    proc = _cli("run", "--rig", "full-6dof", "--motion", "chew", "--param", "cycles=2", "--virtual",
                "--virtual-time", "--faults", "lose=2@1s", "--telemetry", str(telemetry))
    assert proc.returncode == EXIT_FAULT
    last = proc.stderr.strip().splitlines()[-1]
    assert "servo 2 lost" in last and str(telemetry) in last
    assert read_telemetry(telemetry).end.reason == "servo_lost"


def test_unreadable_telemetry_files_are_named(tmp_path):
    binary = tmp_path / "noise.jsonl"
    binary.write_bytes(bytes(range(256)) * 4)
    for path in (binary, tmp_path):
        with pytest.raises(Exception) as info:
            read_telemetry(path)
        assert type(info.value).__name__ == "DataFileError" and str(path) in str(info.value)


def test_a_stall_longer_than_the_watchdog_stops_the_run(tmp_path, monkeypatch):
    from animajaw.hw.servobus import ServoBus

    original = ServoBus.write_goals
    calls = {"n": 0}

    def stalled_write(self, goals):
        original(self, goals)
        calls["n"] += 1
        if calls["n"] == 30:  # the controller hangs for 150 ms after a tick
            self.port.clock.advance(0.150)

    monkeypatch.setattr(ServoBus, "write_goals", stalled_write)
    rig, setup, result, tel, traj = _run(tmp_path, motion=("chew", ["cycles=2"]))
    assert result.exit_code == EXIT_FAULT and result.reason == "watchdog"
    assert "bus watchdog (100 ms)" in result.message
    # the emulated servo did stop itself: its watchdog expired
    assert setup.virtual_bus.servo_any(1).table.get("bus_watchdog") in (-1, 0)


def test_channels_a_rig_cannot_move_are_counted_apart_from_envelope_clamps(tmp_path):
    """A hinge-only rig drops the chewing motion's translation every tick: those are counted as
    unrealised (with their channels), not as envelope interventions, which count exactly the
    clamps and rate limits recorded in the telemetry."""
    rig, setup, result, tel, traj = _run(tmp_path, "hinge-xm430", motion=("chew", ["cycles=2"]))
    recorded = [i for t in tel.ticks for i in t.interventions]
    dropped = [i for i in recorded if i.split(" ")[0].endswith(":unrealised")]
    assert result.stats["unrealised"] == len(dropped) > len(tel.ticks) // 2
    assert result.stats["interventions"] == len(recorded) - len(dropped)
    by_stage = {}
    for i in recorded:
        if i not in dropped:
            by_stage[i.split(":")[0]] = by_stage.get(i.split(":")[0], 0) + 1
    assert result.stats["interventions_by_stage"] == by_stage
    from animajaw.cli.run import intervention_words

    words = intervention_words(result.stats)
    assert words.startswith(f"{result.stats['interventions']} envelope interventions")
    if by_stage:  # each stage's count and what it did
        assert all(f"{n} " in words for n in by_stage.values()), words
    assert intervention_words({"interventions": 3}) == "3 envelope interventions"
    assert intervention_words({"interventions": 5, "interventions_by_stage": {"rate": 4, "pose": 1}}) == (
        "5 envelope interventions (4 held to the rig's speed and acceleration limits; "
        "1 clamped into the envelope)")
    assert set(result.stats["unrealised_channels"]) == {i.split(":")[1] for i in dropped}
    assert {"tx", "path"} <= set(result.stats["unrealised_channels"])


def test_the_stop_retries_a_write_whose_reply_was_lost(tmp_path):
    """At the end of a run the watchdog is disarmed and (torque_off) torque turned off on every
    servo; a reply lost twice is retried, so no servo is left armed and the stop reports no
    problem; a write that never gets an answer is named in the end record."""
    from animajaw.errors import CommError

    def flaky(bus, fail_times):
        """Writes of 0 to the watchdog or torque fail ``fail_times`` times once the loop runs."""
        real, state = bus.write, {"on": False, "failed": 0}

        def write(sid, item, value):
            if state["on"] and item in ("bus_watchdog", "torque_enable") and value == 0:
                state["failed"] += 1
                if state["failed"] <= fail_times:
                    raise CommError(f"servo {sid}: write of {item} failed: no status packet (timeout)")
            return real(sid, item, value)

        bus.write = write
        return state

    for fail_times, clean in ((2, True), (3, False)):
        rig = load_rig("hinge-xm430")
        path = tmp_path / f"stop{fail_times}.jsonl"
        setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=path, sync_telemetry=False,
                        options=RunOptions(rate_hz=100.0, stop_policy="torque_off"))
        state = flaky(setup.bus, fail_times)
        result = run_setup(setup, build("chew", ["cycles=1"], None),
                           on_tick=lambda *a: state.update(on=True))
        assert state["failed"] >= fail_times  # the failures hit the stop's writes
        end = read_telemetry(path).end
        servo = setup.virtual_bus.servo_any(1)
        if clean:
            assert result.exit_code == EXIT_OK and end.stop_policy == "torque_off"
            assert servo.table.get("bus_watchdog") == 0 and servo.table.get("torque_enable") == 0
        else:
            assert "not applied to all" in end.stop_policy and "bus_watchdog" in end.stop_policy


def test_a_servo_that_never_answers_is_the_wrong_bus_not_a_fault(tmp_path):
    """A rig servo silent at start (wrong ID, baud or wiring) is a rig/bus mismatch: exit 5
    (EXIT_STARTUP, as the README says), naming the servo, its joint and how to find what the
    bus holds; it was exit 3 (a fault) with the SDK's words alone."""
    rig = load_rig("full-6dof")
    setup = prepare(rig, virtual=True, virtual_time=True, faults=parse_fault_spec("mute=2"),
                    telemetry_path=tmp_path / "t.jsonl", sync_telemetry=False)
    result = run_setup(setup, build("chew", ["cycles=1"], None))
    joint = next(j.name for j in rig.joints if j.servo.servo_id == 2)
    assert result.exit_code == EXIT_STARTUP, result.message
    assert "servo 2" in result.message and f"joint {joint}" in result.message
    assert "animajaw scan" in result.message
    assert not result.telemetry_kept and list(tmp_path.iterdir()) == []
