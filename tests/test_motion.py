"""Motion model of the emulated servo, checked against the e-manual's formulas and physics.

Expected values are computed here from the e-manual statements (t1 = 64 PV / PA,
t2 = 64 ΔPos / PV, t3 = t1 + t2; time-based t3 = PV ms, t1 = min(PA, PV / 2) ms; the
Moving Status bit layout) and from kinematics (positions are the integral of velocity,
triangle time 2 sqrt(d / a)), not read back from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import cumulative_trapezoid

from animajaw.emulator.motion import (
    LoadModel, ServoDynamics, ThermalModel, load_raw_from_ma, moving_status_bits,
    plan_time_based, plan_velocity_based)

A_PER_RAW = 1 / 4096  # tick/ms^2 per raw acceleration, from 214.577 rev/min^2
V_PER_RAW = 1 / 64    # tick/ms per raw velocity, the scale of t1 = 64 PV / PA


def dense(plan, step_ms=0.05):
    t = np.arange(0.0, plan.duration_ms + 50.0, step_ms)
    return t, plan.sample(t)


def assert_integrates(plan, start_ticks):
    """Position must equal start + integral of the sampled velocity (trapezoid rule)."""
    t, s = dense(plan)
    integral = start_ticks + cumulative_trapezoid(s.velocity_tpms, t, initial=0.0)
    assert np.max(np.abs(integral - s.position_ticks)) < 0.05


# --------------------------------------------------------------- units
def test_raw_units_match_the_emanual_labels():
    assert 0.229 * 4096 / 60000 == pytest.approx(V_PER_RAW, rel=1e-3)
    assert 214.577 * 4096 / 60000 ** 2 == pytest.approx(A_PER_RAW, rel=1e-5)


# ----------------------------------------------------------- trapezoid
def test_trapezoid_duration_peak_and_acceleration_follow_the_emanual():
    pv, pa, start, goal = 100, 20, 1000, 4000
    t1 = 64 * pv / pa                       # 320 ms
    t2 = 64 * (goal - start) / pv           # 1920 ms
    plan = plan_velocity_based(start, goal, 0.0, pv, pa)
    assert plan.kind == "trapezoid"
    assert abs(plan.duration_ms - (t1 + t2)) < 1.0
    t, s = dense(plan)
    assert np.max(s.velocity_tpms) == pytest.approx(pv / 64, rel=1e-9)
    accel = (t > 1) & (t < t1 - 1)
    assert np.allclose(s.acceleration_tpms2[accel], pa / 4096)
    assert np.allclose(np.gradient(s.velocity_tpms, t)[accel], pa / 4096, rtol=1e-6)
    cruise = (t > t1 + 1) & (t < t2 - 1)
    assert np.allclose(s.velocity_tpms[cruise], pv / 64)
    decel = (t > t2 + 1) & (t < t1 + t2 - 1)
    assert np.allclose(s.acceleration_tpms2[decel], -pa / 4096)
    assert s.position_ticks[-1] == goal and s.done[-1] and not s.done[len(t) // 2]
    assert_integrates(plan, start)


def test_triangle_when_move_is_too_short_to_reach_profile_velocity():
    pv, pa, d = 200, 50, 400
    assert math.sqrt(pa * d) < pv           # the e-manual's condition V_PRFL_TRI <= V_PRFL
    plan = plan_velocity_based(0, d, 0.0, pv, pa)
    assert plan.kind == "triangle"
    a = pa / 4096
    assert plan.duration_ms == pytest.approx(2 * math.sqrt(d / a), abs=1e-6)
    peak = plan.sample(plan.duration_ms / 2).velocity_tpms
    assert peak == pytest.approx(math.sqrt(a * d), rel=1e-9)
    assert np.max(dense(plan)[1].velocity_tpms) <= peak < pv / 64
    assert_integrates(plan, 0)


def test_boundary_between_triangle_and_trapezoid():
    pv, pa = 100, 25
    d_edge = pv * pv / pa                   # sqrt(pa * d) == pv
    assert plan_velocity_based(0, d_edge - 1, 0, pv, pa).kind == "triangle"
    assert plan_velocity_based(0, d_edge + 1, 0, pv, pa).kind == "trapezoid"


def test_rectangular_and_step():
    rect = plan_velocity_based(500, 1500, 0.0, 64, 0)
    assert rect.kind == "rectangular"
    assert rect.duration_ms == pytest.approx(64 * 1000 / 64)
    t, s = dense(rect)
    moving = t < rect.duration_ms - 0.1
    assert np.allclose(s.velocity_tpms[moving], 1.0)
    assert_integrates(rect, 500)
    step = plan_velocity_based(500, 1500, 0.0, 0, 30)
    assert step.kind == "step" and step.duration_ms == 0
    assert step.sample(0.0).position_ticks == 1500 and step.sample(0.0).done


def test_velocity_limit_caps_profile_velocity():
    plan = plan_velocity_based(0, 20000, 0.0, 500, 40, velocity_limit_raw=200)
    _, s = dense(plan)
    assert np.max(s.velocity_tpms) == pytest.approx(200 / 64)
    assert plan.duration_ms == pytest.approx(64 * 200 / 40 + 64 * 20000 / 200)


def test_negative_move_mirrors_positive_move():
    up = plan_velocity_based(-1000, 2000, 0.0, 120, 30)
    down = plan_velocity_based(1000, -2000, 0.0, 120, 30)
    assert down.kind == up.kind and down.duration_ms == pytest.approx(up.duration_ms)
    t = np.linspace(0, up.duration_ms, 500)
    assert np.allclose(down.sample(t).position_ticks, -up.sample(t).position_ticks)
    assert np.allclose(down.sample(t).velocity_tpms, -up.sample(t).velocity_tpms)


@pytest.mark.parametrize("bad", [dict(profile_velocity_raw=-1), dict(profile_acceleration_raw=-2),
                                 dict(profile_velocity_raw=float("nan"))])
def test_bad_profile_values_are_rejected(bad):
    kwargs = dict(profile_velocity_raw=100, profile_acceleration_raw=10) | bad
    with pytest.raises(ValueError, match="expected"):
        plan_velocity_based(0, 100, 0, **kwargs)


# ------------------------------------------------------------- time-based
def test_time_based_total_and_acceleration_times():
    plan = plan_time_based(0, 1000, 0.0, 1500, 300)
    assert plan.kind == "trapezoid" and plan.duration_ms == pytest.approx(1500)
    t, s = dense(plan)
    accelerating = np.abs(s.acceleration_tpms2) > 0
    assert t[accelerating & (t < 750)].max() == pytest.approx(300, abs=0.1)
    assert t[accelerating & (t > 750)].min() == pytest.approx(1200, abs=0.1)
    assert np.max(s.velocity_tpms) == pytest.approx(1000 / (1500 - 300))
    assert_integrates(plan, 0)


def test_time_based_clamps_acceleration_time_to_half():
    plan = plan_time_based(0, -900, 0.0, 1000, 800)
    assert plan.kind == "triangle" and plan.accel_ms == 500 and plan.duration_ms == 1000
    assert plan.sample(1000).position_ticks == -900
    assert plan.sample(500).velocity_tpms == pytest.approx(-900 / 500)


def test_time_based_zero_acceleration_is_rectangular_and_zero_time_is_step():
    rect = plan_time_based(0, 600, 0.0, 1200, 0)
    assert rect.kind == "rectangular"
    assert rect.sample(100).velocity_tpms == pytest.approx(0.5)
    assert plan_time_based(0, 600, 0.0, 0, 100).kind == "step"


# --------------------------------------------------------------- re-planning
def replan_continuity(first, t_switch_ms, second_builder):
    p, v, _, _ = first.sample_scalar(t_switch_ms)
    second = second_builder(p, v)
    s0 = second.sample(0.0)
    assert s0.position_ticks == pytest.approx(p) and s0.velocity_tpms == pytest.approx(v)
    # stitched trajectory: no jump in position or velocity anywhere
    t = np.arange(0, t_switch_ms + second.duration_ms + 10, 0.05)
    a = first.sample(np.minimum(t, t_switch_ms))
    b = second.sample(t - t_switch_ms)
    pos = np.where(t < t_switch_ms, a.position_ticks, b.position_ticks)
    vel = np.where(t < t_switch_ms, a.velocity_tpms, b.velocity_tpms)
    a_max = max(np.abs(a.acceleration_tpms2).max(), np.abs(b.acceleration_tpms2).max())
    assert np.max(np.abs(np.diff(pos))) <= 0.05 * np.abs(vel).max() * 1.001 + 1e-9
    assert np.max(np.abs(np.diff(vel))) <= 0.05 * a_max * 1.001 + 1e-12
    return second, t, pos, vel


def test_replan_mid_move_keeps_position_and_velocity_continuous():
    first = plan_velocity_based(0, 5000, 0.0, 150, 30)
    second, *_ = replan_continuity(
        first, 900.0, lambda p, v: plan_velocity_based(p, 7000, v, 150, 30))
    assert second.sample(second.duration_ms).position_ticks == 7000


def test_reversing_decelerates_through_zero_then_returns():
    pa = 30
    first = plan_velocity_based(0, 5000, 0.0, 150, pa)
    second, t, pos, vel = replan_continuity(
        first, 1000.0, lambda p, v: plan_velocity_based(p, 1000, v, 150, pa))
    p, v, _, _ = first.sample_scalar(1000.0)
    a = pa / 4096
    assert second.brake_ms == pytest.approx(v / a)
    stop = p + v * v / (2 * a)
    assert np.max(pos) == pytest.approx(stop, abs=0.01)       # turns round where braking ends
    rest = plan_velocity_based(stop, 1000, 0.0, 150, pa)
    assert second.duration_ms == pytest.approx(v / a + rest.duration_ms)
    assert vel.min() < 0 and pos[-1] == 1000
    accel = np.gradient(vel, t)
    assert np.max(np.abs(accel)) < a * 1.01


def test_overshoot_brakes_past_goal_and_comes_back():
    first = plan_velocity_based(0, 5000, 0.0, 150, 30)
    p, v, _, _ = first.sample_scalar(1500.0)
    goal = p + 0.5 * v * v / (2 * 30 / 4096)    # closer than the braking distance
    second, t, pos, vel = replan_continuity(
        first, 1500.0, lambda p, v: plan_velocity_based(p, goal, v, 150, 30))
    assert np.max(pos) > goal + 1 and pos[-1] == pytest.approx(goal)


def test_lowering_profile_velocity_mid_move_brakes_to_the_new_cruise():
    first = plan_velocity_based(0, 8000, 0.0, 200, 40)
    second, t, pos, vel = replan_continuity(
        first, 1000.0, lambda p, v: plan_velocity_based(p, 8000, v, 80, 40))
    cruise = vel[(t > 1000 + second.accel_ms + 5) & (t < 1000 + second.accel_ms + second.cruise_ms)]
    assert np.allclose(cruise, 80 / 64)
    assert second.accel_ms == pytest.approx(64 * (200 - 80) / 40)


def test_time_based_replan_from_moving_start():
    first = plan_time_based(0, 2000, 0.0, 2000, 400)
    second, *_ = replan_continuity(first, 700.0, lambda p, v: plan_time_based(p, 0, v, 1000, 300))
    assert second.duration_ms == pytest.approx(1000)


# ------------------------------------------------------------- Moving Status
def test_moving_status_bits_during_and_after_a_move():
    plan = plan_velocity_based(0, 3000, 0.0, 100, 20)
    mid = plan.duration_ms / 2
    traj = plan.sample_scalar(mid)[0]
    assert moving_status_bits(plan, mid, traj - 10) == 0x32          # trapezoid, ongoing
    assert moving_status_bits(plan, mid, traj - 500) == 0x3A         # + following error
    assert moving_status_bits(plan, plan.duration_ms + 5, 3000) == 0x31  # in position
    assert moving_status_bits(plan, plan.duration_ms + 5, 2990) == 0x30
    tri = plan_velocity_based(0, 100, 0.0, 100, 20)
    assert moving_status_bits(tri, 1.0, 0.0) == 0x22
    rect = plan_velocity_based(0, 100, 0.0, 100, 0)
    assert moving_status_bits(rect, 1.0, 0.0) == 0x12
    step = plan_velocity_based(0, 100, 0.0, 0, 0)
    assert moving_status_bits(step, 0.0, 100) == 0x01


# -------------------------------------------------------------- ServoDynamics
def run_move(dyn, goal, t0, pv=100, pa=20, **kw):
    plan = dyn.set_goal(goal, t0, profile_velocity_raw=pv, profile_acceleration_raw=pa, **kw)
    return plan


def test_dynamics_follow_the_trajectory_with_bounded_lag_and_settle_on_goal():
    tau = 5.0
    dyn = ServoDynamics(1000, 0.0, tracking_time_constant_ms=tau)
    plan = run_move(dyn, 4000, 0.0)
    lags = []
    for t in np.arange(1.0, plan.duration_ms, 10.0):
        dyn.advance(t)
        assert dyn.moving and dyn.moving_status & 0x02
        lags.append(dyn.position_trajectory_ticks - dyn.present_position_exact_ticks)
    cruise_lag = lags[len(lags) // 2]
    # a PD follower without feedforward lags a ramp of slope v by 2 v tau
    assert cruise_lag == pytest.approx(2 * (100 / 64) * tau, rel=0.05)
    assert min(lags) > -0.5 and max(lags) < 2 * (100 / 64) * tau * 1.2
    dyn.advance(plan.duration_ms + 300)
    assert abs(dyn.present_position_ticks - 4000) <= 1
    assert not dyn.moving and dyn.in_position and dyn.moving_status == 0x31
    assert dyn.velocity_trajectory_raw == 0 and dyn.present_velocity_raw == 0


def test_dynamics_trajectory_registers_match_the_plan():
    dyn = ServoDynamics(0, 10.0)
    plan = run_move(dyn, 2000, 10.0, pv=80, pa=16)
    dyn.advance(10.0 + 64 * 80 / 16 + 100)     # in the cruise
    assert dyn.velocity_trajectory_raw == 80
    assert dyn.position_trajectory_ticks == round(plan.sample_scalar(64 * 80 / 16 + 100)[0])


def test_one_big_advance_equals_many_small_ones():
    def make():
        d = ServoDynamics(0, 3.3)
        run_move(d, -3000, 3.3, pv=120, pa=25)
        return d
    big, small = make(), make()
    big.advance(1700.0)
    for t in np.arange(3.3, 1700.0, 0.37):
        small.advance(float(t))
    small.advance(1700.0)
    assert big.present_position_exact_ticks == pytest.approx(small.present_position_exact_ticks,
                                                             abs=1e-6)
    assert big.present_velocity_tpms == pytest.approx(small.present_velocity_tpms, abs=1e-9)
    assert big.present_temperature_c == pytest.approx(small.present_temperature_c, abs=1e-9)


def test_time_cannot_run_backwards():
    dyn = ServoDynamics(0, 100.0)
    with pytest.raises(ValueError, match="expected >="):
        dyn.advance(50.0)


def test_new_goal_while_moving_keeps_present_trajectory_continuous():
    dyn = ServoDynamics(0, 0.0)
    run_move(dyn, 5000, 0.0, pv=150, pa=30)
    dyn.advance(1200.0)
    before = (dyn.position_trajectory_ticks, dyn.velocity_trajectory_raw)
    run_move(dyn, 0, 1200.0, pv=150, pa=30)          # reverse
    assert (dyn.position_trajectory_ticks, dyn.velocity_trajectory_raw) == before
    dyn.advance(1200.0 + dyn.plan.duration_ms + 300)
    assert abs(dyn.present_position_ticks) <= 1 and not dyn.moving


def test_step_move_runs_at_the_motor_speed_limit():
    dyn = ServoDynamics(0, 0.0, max_velocity_raw=200)
    run_move(dyn, 2048, 0.0, pv=0, pa=0)
    dyn.advance(300.0)
    assert dyn.position_trajectory_ticks == 2048 and dyn.present_velocity_raw == 200
    assert dyn.moving_status & 0x08 and not dyn.moving_status & 0x02   # lags; no profile
    dyn.advance(2048 / (200 / 64) + 200)
    assert abs(dyn.present_position_ticks - 2048) <= 1


def test_moving_flag_follows_velocity_threshold_when_no_profile_runs():
    dyn = ServoDynamics(0, 0.0, moving_threshold_raw=10)
    run_move(dyn, 4000, 0.0, pv=200, pa=50)
    dyn.advance(600.0)
    dyn.stop()                                 # torque off: coast
    assert not dyn.profile_ongoing and dyn.moving
    t = 600.0
    while abs(dyn.present_velocity_raw) > 10:
        assert dyn.moving
        t += 1.0
        dyn.advance(t)
    assert not dyn.moving
    dyn.moving_threshold_raw = 0
    assert dyn.moving == (dyn.present_velocity_raw != 0)
    coasted = dyn.present_position_exact_ticks
    dyn.advance(t + 2000.0)
    assert dyn.present_velocity_raw == 0
    # coasting from |v| < 10.5 raw with a 20 ms time constant covers less than v * tau
    assert 0 < dyn.present_position_exact_ticks - coasted < 10.5 / 64 * 20


def test_profile_below_threshold_still_reports_moving():
    dyn = ServoDynamics(0, 0.0, moving_threshold_raw=10)
    run_move(dyn, 100, 0.0, pv=5, pa=0)       # 5 raw < threshold, but the profile is running
    dyn.advance(200.0)
    assert abs(dyn.present_velocity_raw) <= 10 and dyn.moving


def test_hold_stops_the_profile_where_the_shaft_is():
    dyn = ServoDynamics(0, 0.0)
    run_move(dyn, 4000, 0.0)
    dyn.advance(1000.0)
    dyn.hold()
    here = dyn.present_position_exact_ticks
    dyn.advance(1500.0)
    assert abs(dyn.present_position_ticks - here) <= 1 + 2 * (100 / 64) * 5
    assert not dyn.profile_ongoing and not dyn.moving


# ------------------------------------------------------------- load and heat
def test_current_is_larger_while_accelerating_than_cruising():
    dyn = ServoDynamics(0, 0.0)
    plan = run_move(dyn, 6000, 0.0, pv=150, pa=40)
    dyn.advance(plan.accel_ms * 0.6)
    accelerating_ma, v_tpms = dyn.present_current_ma, dyn.present_velocity_tpms
    dyn.advance(plan.accel_ms + plan.cruise_ms / 2)
    cruising_ma = dyn.present_current_ma
    assert accelerating_ma > cruising_ma > 0
    m = LoadModel()
    # once the follower's transient has died out it accelerates at PA / 4096 tick/ms^2
    expected_ma = (m.inertia_ma_per_tpms2 * 40 / 4096 + m.viscous_ma_per_tpms * v_tpms
                   + m.coulomb_ma * math.tanh(v_tpms / m.stiction_tpms) + m.holding_ma)
    assert accelerating_ma == pytest.approx(expected_ma, rel=0.02)
    assert cruising_ma == pytest.approx(m.viscous_ma_per_tpms * 150 / 64 + m.coulomb_ma
                                        + m.holding_ma, rel=0.01)
    dyn.advance(plan.duration_ms + 500)
    assert dyn.present_current_ma == pytest.approx(m.holding_ma)
    dyn.stop()
    assert dyn.present_current_ma == 0


def test_thermal_model_rises_to_steady_state_and_decays_with_its_time_constant():
    m = ThermalModel(ambient_c=25.0, time_constant_s=200.0, rise_c_per_a2=10.0)
    temp = 25.0
    for _ in range(200):                       # 200 s at 2 A in 1 s steps
        temp = m.next_temperature_c(temp, 2000.0, 1000.0)
    assert temp == pytest.approx(25 + 40 * (1 - math.exp(-1)), rel=1e-9)
    hot = temp
    temp = m.next_temperature_c(temp, 0.0, 200_000.0)
    assert temp - 25 == pytest.approx((hot - 25) * math.exp(-1))
    assert m.next_temperature_c(temp, 0.0, 1e9) == pytest.approx(25.0)


def test_servo_heats_under_sustained_load_and_cools_at_rest():
    thermal = ThermalModel(time_constant_s=5.0, rise_c_per_a2=50.0)
    dyn = ServoDynamics(0, 0.0, thermal_model=thermal)
    t = 0.0
    for i in range(8):                         # back-and-forth step moves: high current
        plan = run_move(dyn, 3000 if i % 2 == 0 else 0, t, pv=0, pa=0)
        t += 900.0
        dyn.advance(t)
    assert dyn.present_temperature_c > 25.5
    dyn.advance(t + 60_000.0)                  # a minute at rest: 12 time constants
    assert dyn.present_temperature_c == pytest.approx(thermal.steady_state_c(10.0), abs=0.01)


def test_load_raw_is_permille_of_rated_current():
    assert load_raw_from_ma(-460.0, 2300.0) == -200
    assert load_raw_from_ma(9999.0, 2300.0) == 1000


def test_closed_form_skips_match_step_by_step_integration():
    def run(fast):
        d = ServoDynamics(0, 0.0)
        d._fast_paths = fast
        plan = run_move(d, 15000, 0.0, pv=90, pa=15)
        out = []
        for t in (500.0, 6000.0, plan.duration_ms - 50, plan.duration_ms + 400,
                  plan.duration_ms + 3000):
            d.advance(t)
            out.append((d.present_position_exact_ticks, d.present_velocity_tpms,
                        d.present_current_ma, d.present_temperature_c))
        return np.array(out)
    fast, slow = run(True), run(False)
    assert np.allclose(fast, slow, rtol=0, atol=1e-4)


def test_moving_status_with_torque_off_has_no_following_error_and_keeps_the_goal():
    dyn = ServoDynamics(0, 0.0)
    run_move(dyn, 4000, 0.0)
    dyn.advance(500.0)
    dyn.stop()
    dyn.advance(2000.0)
    status = dyn.moving_status
    assert status & 0x08 == 0 and status & 0x02 == 0      # no trajectory to follow
    assert status & 0x01 == 0                              # far from Goal Position 4000
    assert status & 0x30 == 0x30                           # last profile type is kept


def test_shift_position_moves_shaft_goal_and_trajectory_together():
    dyn = ServoDynamics(0, 0.0)
    run_move(dyn, 5000, 0.0, pv=200, pa=50)
    dyn.advance(3000.0)
    assert abs(dyn.present_position_ticks - 5000) <= 1
    dyn.shift_position(-4096)                              # Clear multi-turn: 5000 -> 904
    dyn.advance(3500.0)
    assert abs(dyn.present_position_ticks - 904) <= 1
    assert dyn.position_trajectory_ticks == 904 and not dyn.moving and dyn.in_position


def test_time_based_move_through_dynamics_ends_at_the_set_time():
    dyn = ServoDynamics(2000, 0.0)
    plan = dyn.set_goal(500, 0.0, profile_velocity_raw=800, profile_acceleration_raw=200,
                        time_based=True)
    assert plan.duration_ms == 800 and plan.accel_ms == 200
    dyn.advance(799.0)
    assert dyn.profile_ongoing and dyn.moving_status & 0x30 == 0x30
    dyn.advance(800.0)
    assert not dyn.profile_ongoing and dyn.position_trajectory_ticks == 500
    dyn.advance(1100.0)
    assert abs(dyn.present_position_ticks - 500) <= 1


@settings(max_examples=150, deadline=None)
@given(start=st.floats(-1e5, 1e5), distance=st.floats(-2e4, 2e4),
       v0_raw=st.floats(-400, 400), pv=st.integers(1, 400), pa=st.integers(1, 200))
@example(start=0.0, distance=0.0, v0_raw=1e-09, pv=1, pa=64)  # a brake shorter than 1e-9 ms
def test_any_ramped_plan_is_continuous_bounded_and_ends_at_goal(start, distance, v0_raw, pv, pa):
    v0, a, vmax = v0_raw / 64, pa / 4096, pv / 64
    plan = plan_velocity_based(start, start + distance, v0, pv, pa)
    t = np.linspace(0.0, plan.duration_ms, 20001)
    dt = t[1] - t[0]
    s = plan.sample(t)
    # the plan drops pieces shorter than 1e-9 ms, so a start velocity that one such piece of
    # braking removes (below a x 1e-9 ms) is not kept
    assert s.position_ticks[0] == pytest.approx(start)
    assert s.velocity_tpms[0] == pytest.approx(v0, abs=a * 1e-9)
    assert s.position_ticks[-1] == start + distance and s.velocity_tpms[-1] == 0
    assert np.all(np.abs(s.acceleration_tpms2) <= a * (1 + 1e-9))
    assert np.all(np.abs(s.velocity_tpms) <= max(abs(v0), vmax) * (1 + 1e-9))
    assert np.max(np.abs(np.diff(s.velocity_tpms))) <= a * dt * (1 + 1e-6) + 1e-12
    integral = start + cumulative_trapezoid(s.velocity_tpms, t, initial=0.0)
    # velocity is piecewise linear: the trapezoid rule is exact but for the <= 4 kinks
    assert np.max(np.abs(integral - s.position_ticks)) <= 4 * a * dt * dt + 1e-6
    # the e-manual's profile-type rule, for rest-to-rest moves
    if v0 == 0 and distance != 0:
        expected = "triangle" if math.sqrt(pa * abs(distance)) <= pv else "trapezoid"
        assert plan.kind == expected
