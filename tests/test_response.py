"""On time: each joint's response lead fitted (tune, calibrate --response), written into the rig
file, the loop commanding ahead by it through the safety envelope, tracking reported."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from animajaw.cli import main
from animajaw.control.loop import feed_forward_leads
from animajaw.control.records import Header, TickRecord
from animajaw.control.response import MIN_MOTION_TICKS, fit_delay, fit_telemetry, response_motion
from animajaw.control.runner import prepare, run_setup
from animajaw.control.session import RunOptions
from animajaw.control.telemetry import read_telemetry
from animajaw.control.tracking import TRANSLATION, Tracking, tracking_of
from animajaw.kinematics.rigfile import load_rig
from animajaw.kinematics.safety import SafetyEnvelope
from animajaw.motions.source import load_motion
from animajaw.resources import data_dir


def _run(tmp_path, rig, motion="scene", params=(), feed_forward=True, rate_hz=100.0, name=None):
    path = tmp_path / (name or f"{rig.name}-{motion}-{feed_forward}.jsonl")
    setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=path, sync_telemetry=False,
                    options=RunOptions(rate_hz=rate_hz, feed_forward=feed_forward))
    result = run_setup(setup, load_motion(motion, list(params)))
    assert result.exit_code == 0, result.message
    return result, read_telemetry(path)


def test_fit_delay_finds_a_known_delay_between_ticks():
    rng = np.random.default_rng(3)
    t = np.arange(800) * 0.01
    cmd = 300 * np.sin(2 * np.pi * 0.9 * t) + 120 * np.sin(2 * np.pi * 2.3 * t + 1.0)
    # the read-back: the command 13.7 ms earlier (between two ticks), rounded to ticks, noisy
    rb = np.round(np.interp(t - 0.0137, t, cmd) + rng.normal(0, 0.3, t.size))
    rb[::37] = np.nan  # stale reads
    delay, before, after, n = fit_delay(t, cmd, rb)
    assert delay == pytest.approx(0.0137, abs=2e-4)
    assert after < 0.6 < 5 < before
    assert n == np.count_nonzero(np.isfinite(rb[t >= 0.25]))


@pytest.mark.parametrize("rig_name", ["hinge-xm430", "full-6dof"])
def test_feed_forward_tracks_at_least_three_times_closer_on_the_default_scene(tmp_path, rig_name):
    """The issue's target, in virtual time with the shipped rigs: RMS and p99 of read-back
    against wanted at the same tick at least 3x lower with feed-forward than without."""
    rig = load_rig(rig_name)
    assert all(j.lead_s is not None for j in rig.joints)  # the shipped rigs are tuned
    without = _run(tmp_path, rig, feed_forward=False)[0]
    before = {t.name: t for t in map(Tracking.from_json, without.stats["tracking"])}
    result, tel = _run(tmp_path, rig)
    after = {t.name: t for t in map(Tracking.from_json, result.stats["tracking"])}
    names = set(rig.joint_names) | ({TRANSLATION} if rig_name == "full-6dof" else set())
    assert set(after) == names == set(before)
    for name in names:
        assert after[name].rms * 3 <= before[name].rms, name
        assert after[name].p99 * 3 <= before[name].p99, name
    # the figures for today, measured again (full-6dof, hinge and translation)
    if rig_name == "full-6dof":
        assert before["jaw_hinge"].rms == pytest.approx(0.51, abs=0.02)
        assert before[TRANSLATION].rms == pytest.approx(0.27, abs=0.02)
    # the plot computes the same figures from the file (one definition)
    from_file = {t.name: t for t in tracking_of(tel.header, tel.ticks)}
    for name in names:
        assert from_file[name].rms == pytest.approx(after[name].rms, rel=1e-9)
        assert from_file[name].p99 == pytest.approx(after[name].p99, rel=1e-9)


def test_tracking_is_read_back_minus_wanted_at_the_same_tick(tmp_path):
    rig = load_rig("full-6dof")
    _, tel = _run(tmp_path, rig, motion="chew", params=["cycles=2"], feed_forward=False)
    want, rb = tel.poses("want_pose"), tel.poses("rb_pose")
    hinge = np.degrees(np.abs(rb[:, 0] - want[:, 0]))
    trans = 1e3 * np.linalg.norm(rb[:, 1:4] - want[:, 1:4], axis=1)
    figures = {t.name: t for t in tracking_of(tel.header, tel.ticks)}
    assert figures["jaw_hinge"].unit == "deg" and figures["carriage_forward"].unit == "mm"
    assert figures["jaw_hinge"].rms == pytest.approx(math.sqrt(np.mean(hinge ** 2)))
    assert figures["jaw_hinge"].p99 == pytest.approx(np.percentile(hinge, 99))
    assert figures[TRANSLATION].rms == pytest.approx(math.sqrt(np.mean(trans ** 2)))


def test_feed_forward_asks_the_envelope_for_the_pose_ahead_and_sends_only_what_it_lets_through(tmp_path):
    """Every command is the safety envelope's step toward the ahead pose (replayed here from
    the records), and the ahead pose is the trajectory sampled each joint's lead ahead."""
    rig = load_rig("full-6dof")
    result, tel = _run(tmp_path, rig, motion="chew", params=["cycles=2", "rate=2.5"])
    period = 1.0 / tel.header.rate_hz
    leads = feed_forward_leads(rig, period)
    assert tel.header.lead_ms == {name: pytest.approx(lead * 1e3) for name, lead in leads.items()}
    first = tel.ticks[0]
    envelope = SafetyEnvelope(rig, period, initial_pose=rig.pose_from_ticks(
        {s: v for s, v in first.rb_ticks.items()}))
    blend = next(e for e in tel.events if e.kind == "start").detail["blend_s"]
    motion = load_motion("chew", ["cycles=2", "rate=2.5"]).blend_from(rig.pose_from_ticks(first.rb_ticks))
    assert motion.meta["blend_in_s"] == pytest.approx(blend)
    last_k = -1
    for tick in tel.ticks:
        t_traj = tick.t_s + blend + float(motion.t_s[0])
        for joint in rig.joints:
            c = joint.channel_index
            expected = motion.pose_at(t_traj + leads[joint.name]).values[c]
            assert tick.ahead_pose.values[c] == pytest.approx(expected, abs=1e-12)
            assert tick.want_pose.values[c] == pytest.approx(motion.pose_at(t_traj).values[c], abs=1e-12)
        cmd = envelope.step(tick.ahead_pose, dt_s=(tick.k - last_k) * period)
        last_k = tick.k
        assert cmd.goal_ticks == tick.cmd_ticks
    # a chew at 2.5 Hz is faster than the rig allows: the envelope limits it, lead or not
    assert result.stats["interventions"] > 0


def test_a_file_written_before_feed_forward_still_reads():
    header = Header.from_json({"type": "header", "format": "animajaw-telemetry", "version": 1,
                               "rig": "hinge-xm430", "rate_hz": 100.0})
    assert header.lead_ms == {}
    tick = TickRecord.from_json({"type": "tick", "k": 0, "t_s": 0.0, "cmd_ticks": {"1": 2048},
                                 "want_pose": [0.1, 0, 0, 0, 0, 0], "cmd_pose": [0.1, 0, 0, 0, 0, 0]})
    assert tick.ahead_pose is None and tick.want_pose.hinge_rad == 0.1
    assert "ahead_pose" not in tick.to_json()


def _copy_rig(tmp_path, name="hinge-xm430", lead=True):
    text = (data_dir("sim") / "rigs" / f"{name}.toml").read_text()
    if not lead:
        text = text.split("\n[joints.response]")[0] + "\n"
    path = tmp_path / f"my-{name}.toml"
    path.write_text(text)
    return path


def test_tune_fits_each_joint_and_writes_it_into_the_rig_file_with_a_backup(tmp_path, capsys):
    rig_path = _copy_rig(tmp_path, lead=False)
    rig = load_rig(rig_path)
    assert rig.joints[0].lead_s is None
    _, tel = _run(tmp_path, rig, motion="chew", params=["cycles=3"])
    before = rig_path.read_text()
    assert main(["tune", str(tel.path), "--rig", str(rig_path)]) == 0
    out = capsys.readouterr().out
    assert "jaw_hinge (servo 1): read-back trails its command by 15." in out and "lead none -> 10." in out
    tuned = load_rig(rig_path)
    assert 0.009 < tuned.joints[0].lead_s < 0.0115
    backups = list(tmp_path.glob("my-hinge-xm430.toml.*.bak"))
    assert len(backups) == 1 and backups[0].read_text() == before
    assert "# horn mounted a quarter turn off centre" in rig_path.read_text()  # comments kept
    # tuning again replaces the lead, keeping one response table
    assert main(["tune", str(tel.path), "--rig", str(rig_path)]) == 0
    assert rig_path.read_text().count("[joints.response]") == 1


def test_tune_refuses_what_it_cannot_fit(tmp_path, capsys):
    rig_path = _copy_rig(tmp_path)
    _, tel = _run(tmp_path, load_rig(rig_path), motion="swallow")  # the hinge stays braced
    before = rig_path.read_text()
    assert main(["tune", str(tel.path), "--rig", str(rig_path)]) == 1
    err = capsys.readouterr()
    assert "jaw_hinge: not fitted: its commands hardly move" in err.out
    assert f"under {MIN_MOTION_TICKS:g}" in err.out and "nothing written" in err.err
    assert rig_path.read_text() == before and not list(tmp_path.glob("*.bak"))
    # the telemetry of another rig's run
    assert main(["tune", str(tel.path), "--rig", "full-6dof", "--out", str(tmp_path / "x.toml")]) == 1
    assert "rig full-6dof has [1, 2, 3, 4, 5, 6]" in capsys.readouterr().err
    assert not (tmp_path / "x.toml").exists()


def test_calibrate_response_steps_and_chirps_each_axis_and_writes_the_leads(tmp_path, capsys):
    rig = load_rig("full-6dof")
    motion = response_motion(rig)
    assert [p[0] for p in motion.meta["parts"]] == [
        "response hinge", "response tx", "response path", "response normal", "response throat_up",
        "response throat_forward"]
    for row in motion.values:  # the excitation stays inside the envelope
        from animajaw.kinematics.pose import JawPose

        assert rig.envelope.contains(JawPose.from_values(row), tol=1e-9)
    out = tmp_path / "tuned.toml"
    tel = tmp_path / "response.jsonl"
    assert main(["calibrate", "--response", "--rig", "hinge-ax12a", "--virtual", "--out", str(out),
                 "--telemetry", str(tel)]) == 0
    printed = capsys.readouterr().out
    assert "a step and a chirp on each axis it moves" in printed and f"wrote {out}" in printed
    tuned = load_rig(out)
    fits, _ = fit_telemetry(read_telemetry(tel), tuned)
    assert tuned.joints[0].lead_s == pytest.approx(round(fits[0].lead_s, 5), abs=1e-5)
    # the AX-12A's emulated response is slower than an X series servo's
    assert 0.011 < tuned.joints[0].lead_s < 0.015
    shipped = load_rig("hinge-ax12a")
    assert tuned.joints[0].lead_s == pytest.approx(shipped.joints[0].lead_s, abs=1e-3)


def test_a_shipped_rig_is_tuned_into_a_copy_only(tmp_path, capsys):
    _, tel = _run(tmp_path, load_rig("hinge-xm430"), motion="chew", params=["cycles=2"])
    shipped = data_dir("sim") / "rigs" / "hinge-xm430.toml"
    before = shipped.read_text()
    assert main(["tune", str(tel.path), "--rig", "hinge-xm430"]) == 1
    assert "shipped example rig: give --out FILE" in capsys.readouterr().err
    assert shipped.read_text() == before


def test_run_summary_prints_tracking_and_the_plot_shows_it(tmp_path, capsys):
    tel = tmp_path / "run.jsonl"
    assert main(["run", "--virtual", "--virtual-time", "--rig", "hinge-xm430", "--motion", "chew",
                 "--param", "cycles=2", "--telemetry", str(tel)]) == 0
    out = capsys.readouterr().out
    line = next(l for l in out.splitlines() if l.startswith("tracking"))
    assert line.startswith("tracking (read-back vs wanted, same tick): jaw_hinge ")
    rms = float(line.split("jaw_hinge ")[1].split(" deg RMS")[0])
    end = read_telemetry(tel).end
    assert rms == pytest.approx(round(end.stats["tracking"][0]["rms"], 3), abs=1e-9)
    from animajaw.control.plot import plot_telemetry

    summary = plot_telemetry(tel, tmp_path / "p.png")
    assert summary.tracking[0].rms == pytest.approx(end.stats["tracking"][0]["rms"])


def test_rig_response_table_is_checked(tmp_path):
    from animajaw.errors import DataFileError

    text = _copy_rig(tmp_path).read_text()
    for old, new, words in [("lead_ms = 10.2", "lead_ms = 1e6", "lead_ms = 1000000.0"),
                            ("lead_ms = 10.2", "lag_ms = 10.2", "did you mean 'lead_ms'?"),
                            ("lead_ms = 10.2", "lead_ms = -1", ">= 0 and <= 500 ms")]:
        bad = tmp_path / "bad.toml"
        bad.write_text(text.replace(old, new, 1))
        with pytest.raises(DataFileError) as err:
            load_rig(bad)
        assert words in str(err.value) and "joints[0].response" in str(err.value)
