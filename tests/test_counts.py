"""Counts that agree: one definition of an overrun, skipped ticks, stale reads, retries and
injected faults (``records.TickCounts``), and the same numbers in the run summary, the end
record, the plot and the render overlay, for a faulty run whose every count is non-zero."""

from __future__ import annotations

import pytest

from animajaw.cli import main
from animajaw.control.plot import plot_telemetry
from animajaw.control.counts import TickCounts, is_overrun
from animajaw.control.records import TickRecord
from animajaw.control.telemetry import read_telemetry
from animajaw.render.tracks import load_track

FAULTS = "drop=0.03,corrupt=0.02,delay=2ms,seed=5"


@pytest.fixture(scope="module")
def faulty_run(tmp_path_factory):
    """A run in virtual time with dropped, corrupted and late replies (deterministic)."""
    import io
    from contextlib import redirect_stdout

    tel = tmp_path_factory.mktemp("counts") / "t.jsonl"
    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["run", "--virtual", "--virtual-time", "--rig", "full-6dof", "--motion", "chew",
                     "--param", "cycles=2", "--faults", FAULTS, "--telemetry", str(tel)])
    return code, out.getvalue(), tel


def test_every_count_is_exercised(faulty_run):
    code, _, tel = faulty_run
    assert code == 0
    t = read_telemetry(tel)
    c = TickCounts.of(t.ticks, 1.0 / t.header.rate_hz, t.end)
    assert c.overruns > 0 and c.skipped > 0 and c.stale_reads > 0 and c.retries > 0
    assert c.injected["drop"] > 0 and c.injected["corrupt"] > 0 and c.injected["delay"] > 0


def test_summary_end_record_plot_and_overlay_agree(faulty_run, tmp_path):
    code, out, tel = faulty_run
    t = read_telemetry(tel)
    counts = TickCounts.of(t.ticks, 1.0 / t.header.rate_hz, t.end)
    assert TickCounts.from_dict(t.end.stats) == counts  # the end record (the loop's own counters)
    assert counts.words() in out  # the run summary says them all, skipped ticks included
    assert "skipped ticks" in out and "stale reads" in out and "retries" in out and "injected faults" in out
    assert plot_telemetry(tel, tmp_path / "p.png").counts == counts  # the plot
    track = load_track(tel)  # the render overlay's last frame
    assert track.faults[-1] == counts.overlay(t.ticks[-1].stale)
    assert f"injected faults {counts.injected_total}" in track.faults[-1]
    assert f"stale reads {counts.stale_reads}" in track.faults[-1]
    assert f"overruns {counts.overruns} ({counts.skipped} skipped)" in track.faults[-1]


def test_counts_by_hand():
    """Independent of the loop: overruns by the deadline rule, skipped ticks from the jumps in k."""
    period = 0.01
    ticks = [TickRecord(k=0, t_s=0.0, cmd_ticks={}, deadline_s=0.00, end_s=0.005),
             TickRecord(k=1, t_s=0.01, cmd_ticks={}, deadline_s=0.01, end_s=0.035, retries=2),  # late
             TickRecord(k=4, t_s=0.04, cmd_ticks={}, deadline_s=0.04, end_s=0.0500001, stale=[3]),  # late
             TickRecord(k=6, t_s=0.06, cmd_ticks={}, deadline_s=0.06, end_s=0.069)]
    c = TickCounts.of(ticks, period)
    assert (c.ticks, c.overruns, c.skipped, c.stale_reads, c.retries) == (4, 2, 3, 1, 2)
    assert not is_overrun(0.0, 0.01, period) and is_overrun(0.0, 0.0100001, period)
    assert c.words() == ("4 ticks, 2 overruns, 3 skipped ticks, 1 stale reads, 2 retries, "
                         "0 injected faults")
