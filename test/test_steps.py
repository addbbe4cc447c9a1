"""The step-length rules: two periods for max_step, the late limit of a
dynamic model, sub-steps of a late step, and the simulation's time."""

from __future__ import annotations

import pytest
from chain_model_py.steps import (
    LATE_STEP_PERIODS,
    OWN_TIMER_LATE_PERIODS,
    SimulationTime,
    Step,
    check_step_lengths,
    late_limit_s,
    max_step_error,
    substeps,
)
from hypothesis import given
from hypothesis import strategies as st

from chain_model_py import ParameterError

RATES = st.floats(1.0, 10000.0)


def test_max_step_must_be_two_periods_or_more() -> None:
    assert max_step_error(0.002, 1000.0) is None
    assert max_step_error(1.0, 2.0) is None
    error = max_step_error(0.0019, 1000.0)
    assert error is not None and "two tick periods" in error and "0.002 s" in error
    check_step_lengths({"max_step": 0.02, "rate_hz": 100})
    with pytest.raises(ParameterError) as raised:
        check_step_lengths({"max_step": 0.01, "rate_hz": 1000.0 / 6.0})
    assert raised.value.key == "max_step"


@given(RATES)
def test_a_dynamic_model_on_its_own_clock_integrates_at_most_the_late_periods(rate_hz: float) -> None:
    limit = late_limit_s(dynamic=True, lockstep=False, rate_hz=rate_hz)
    assert limit == pytest.approx(LATE_STEP_PERIODS / rate_hz, rel=1e-15)
    assert late_limit_s(dynamic=False, lockstep=False, rate_hz=rate_hz) is None
    assert late_limit_s(dynamic=True, lockstep=True, rate_hz=rate_hz) is None
    assert late_limit_s(dynamic=False, lockstep=True, rate_hz=rate_hz) is None


def test_the_late_limit_at_1_khz_is_one_and_a_half_milliseconds() -> None:
    assert late_limit_s(True, False, 1000.0) == pytest.approx(1.5e-3)
    assert OWN_TIMER_LATE_PERIODS == 1.0


@given(
    st.integers(0, 1_000_000_000),
    RATES,
    st.sampled_from([None, OWN_TIMER_LATE_PERIODS, LATE_STEP_PERIODS]),
)
def test_sub_steps_cover_a_late_step_in_the_fewest_periods(dt_ns: int, rate_hz: float, late: float | None) -> None:
    dt_s = dt_ns / 1e9
    n = substeps(dt_s, rate_hz, late)
    if dt_ns == 0:
        assert n == 0
        return
    periods = dt_s * rate_hz
    if late is None or periods <= late * (1.0 - 1e-12):
        assert n == 1
        return
    if periods <= late * (1.0 + 1e-12):
        assert n in (1, max(1, round(periods + 0.5)))  # at the limit: either side of it
        return
    # Each sub-step is one period at most (a millionth of one over, a clock's rounding) ...
    assert periods / n <= 1.0 + 1e-6
    # ... and one sub-step fewer would need a longer one.
    assert n == 1 or periods / (n - 1) > 1.0


def test_a_whole_number_of_periods_takes_no_sliver_of_a_sub_step() -> None:
    assert substeps(7e-3, 1000.0, OWN_TIMER_LATE_PERIODS) == 7
    assert substeps(0.0030001, 1000.0, OWN_TIMER_LATE_PERIODS) == 4
    assert substeps(1.4e-3, 1000.0, LATE_STEP_PERIODS) == 1
    assert substeps(1.6e-3, 1000.0, LATE_STEP_PERIODS) == 2
    assert substeps(5.0, 1000.0, None) == 1


@given(st.lists(st.integers(0, 4_000_000), min_size=1, max_size=40))
def test_what_a_late_tick_does_not_integrate_is_lost(gaps_ns: list[int]) -> None:
    limit_ns = 1_500_000
    kept = SimulationTime(max_step_s=1.0, late_limit_s=limit_ns / 1e9)
    now = 10_000_000_000
    kept.advance(now)
    integrated = lost = 0.0
    late = 0
    for gap in gaps_ns:
        now += gap
        step = kept.advance(now)
        assert step.jump == ""
        assert step.dt_s == min(gap, limit_ns) / 1e9
        assert step.lost_s == pytest.approx(max(gap - limit_ns, 0) / 1e9, abs=1e-18)
        integrated += step.dt_s
        lost += step.lost_s
        late += gap > limit_ns
    assert kept.late_ticks == late
    assert kept.lost_s == pytest.approx(lost, abs=1e-15)
    assert kept.time_ns - 10_000_000_000 == pytest.approx(integrated * 1e9, abs=1e-3)
    assert kept.behind_s(now) == pytest.approx(lost, abs=1e-12)


def test_nothing_is_stepped_across_a_jump_and_the_clock_is_rejoined() -> None:
    kept = SimulationTime(max_step_s=0.5, late_limit_s=1.5e-3)
    assert kept.advance(1_000_000_000) == Step(0.0, 0.0, "")
    assert kept.advance(1_000_000_000 - 250_000_000) == Step(0.0, 0.0, "back by 0.25 s")
    assert kept.advance(1_750_000_000 + 1) == Step(0.0, 0.0, "forward by 1 s")
    assert kept.time_ns == 1_750_000_001
    assert (kept.jumps_back, kept.jumps_forward, kept.lost_s) == (1, 1, 0.0)
    assert kept.jumps_since_report == ["back by 0.25 s", "forward by 1 s"]
    # A jump forward is anything over max_step; max_step itself is a step.
    kept.configure(max_step_s=0.5, late_limit_s=None)
    assert kept.advance(2_250_000_001) == Step(0.5, 0.0, "")


def test_a_restart_is_a_first_tick_not_a_jump() -> None:
    kept = SimulationTime(max_step_s=1.0)
    kept.advance(5_000_000_000)
    kept.restart()
    assert kept.follow(1_000) == Step(0.0, 0.0, "")
    assert (kept.jumps_back, kept.ticks, kept.time_ns) == (0, 2, 1_000)


@given(st.lists(st.integers(1, 900_000_000), min_size=1, max_size=30))
def test_nodes_that_follow_the_same_stamps_step_by_the_same_doubles(gaps_ns: list[int]) -> None:
    a = SimulationTime(max_step_s=1.0)
    b = SimulationTime(max_step_s=1.0, late_limit_s=1e-3)  # a late limit does not apply to a followed time
    t = 123_456_789
    a.follow(t)
    b.follow(t)
    for gap in gaps_ns:
        t += gap
        step = a.follow(t)
        assert step == b.follow(t)
        assert step.dt_s * 1e9 == pytest.approx(gap, rel=1e-15)
        assert step.lost_s == 0.0
    assert a.time_ns == b.time_ns == t


def test_diagnostic_values_name_time_loss_and_jumps() -> None:
    kept = SimulationTime(max_step_s=1.0, late_limit_s=1e-3)
    kept.advance(0)
    kept.advance(3_000_000)
    assert dict(kept.diagnostic_values(3_000_000)) == {
        "sim_time_s": "0.001",
        "lost_s": "0.002",
        "late_ticks": "1",
        "behind_clock_s": "0.002",
        "clock_jumps_back": "0",
        "clock_jumps_forward": "0",
    }
