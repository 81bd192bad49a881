import math

import numpy as np
import pytest
from scipy import stats

from raddqn.study.defaults import INTERVAL_METHODS
from raddqn.study.stats import (
    combination_interval,
    combination_intervals,
    convergence_episode,
    iqm,
    kendall_tau,
    mean_interval,
    moving_average,
)


def test_iqm_cuts_a_quarter_each_side():
    assert iqm([1, 2, 3, 4, 100]) == pytest.approx(3.0)  # cuts 1 and 100
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # cuts 1, 2, 7, 100
    assert iqm([2.0, 4.0]) == pytest.approx(3.0)
    assert math.isnan(iqm([]))


def test_t_interval_is_students_and_welchs():
    x = [0.1, 0.4, 0.35, 0.2, 0.5]
    ref = stats.ttest_1samp(x, 0).confidence_interval(0.95)
    assert mean_interval(x, 0.95, "t") == pytest.approx((ref.low, ref.high), rel=1e-12)
    a, b = [1.0, 2.0, 3.0, 3.5], [2.0, 3.0, 5.0]
    ref = stats.ttest_ind(b, a, equal_var=False).confidence_interval(0.9)
    e, lo, hi = combination_interval([a, b], [-1, 1], 0.9, "t")
    assert e == pytest.approx(np.mean(b) - np.mean(a))
    assert (lo, hi) == pytest.approx((ref.low, ref.high), rel=1e-12)
    # the early-rise effect's shape: six cells, weights +-1/3; a larger confidence is wider
    cells = [np.arange(5) * 0.01 + k for k in range(6)]
    _, lo9, hi9 = combination_interval(cells, [-1 / 3, 1 / 3] * 3, 0.9, "t")
    _, lo5, hi5 = combination_interval(cells, [-1 / 3, 1 / 3] * 3, 0.5, "t")
    assert lo9 < lo5 < 1 < hi5 < hi9


@pytest.mark.parametrize("method", INTERVAL_METHODS)
def test_every_method_brackets_the_mean_is_deterministic_and_handles_no_spread(method):
    x = [0.1, 0.4, 0.35, 0.2, 0.5]
    lo, hi = mean_interval(x, 0.95, method, 4000, seed=1)
    assert lo < np.mean(x) < hi
    assert mean_interval(x, 0.95, method, 4000, seed=1) == (lo, hi)
    lo2, hi2 = mean_interval(x, 0.5, method, 4000, seed=1)
    assert lo <= lo2 and hi2 <= hi  # a lower confidence gives a narrower interval
    assert mean_interval([3.0], 0.95, method) == (3.0, 3.0)
    assert mean_interval([2.0, 2.0, 2.0], 0.95, method) == (2.0, 2.0)
    assert all(math.isnan(v) for v in mean_interval([], 0.95, method))
    # many data sets at once give what each gives alone
    rows = np.array([x, [1.0, 1.0, 1.0, 1.0, 1.0], [0.0, 1.0, 0.0, 2.0, 5.0]])
    _, lo3, hi3 = combination_intervals([rows], [1.0], 0.95, method, 2000, seed=3)
    if method == "t":
        for r, a, b in zip(rows, lo3, hi3, strict=True):
            assert mean_interval(r, 0.95, method) == pytest.approx((a, b))
    assert (lo3[1], hi3[1]) == (1.0, 1.0) and np.all(lo3 <= rows.mean(1))


def test_percentile_bootstrap_is_narrower_than_t_with_five_seeds():
    """Why the study left it: with 5 seeds the percentile bootstrap's interval is about 60 % of
    Student's (it uses the plug-in sd and a normal quantile), hence its low coverage."""
    x = [0.1, 0.4, 0.35, 0.2, 0.5]
    lo_t, hi_t = mean_interval(x, 0.95, "t")
    lo_p, hi_p = mean_interval(x, 0.95, "percentile", 10000)
    assert 0.5 < (hi_p - lo_p) / (hi_t - lo_t) < 0.7


def test_unknown_method_and_mismatched_weights_are_errors():
    with pytest.raises(ValueError, match="unknown interval method"):
        mean_interval([1.0, 2.0], 0.95, "wald")
    with pytest.raises(ValueError, match="one weight per sample"):
        combination_interval([[1.0, 2.0]], [1.0, 2.0])


def test_kendall_tau_hand_worked():
    assert kendall_tau([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert kendall_tau([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    # pairs (1,2)+ (1,3)+ (2,3)-: (2 - 1) / 3
    assert kendall_tau([1, 2, 3], [1, 3, 2]) == pytest.approx(1 / 3)
    # tau-b with one tie in x: concordant 2, discordant 0, n0 = 3, tx = 1
    assert kendall_tau([1, 1, 2], [1, 2, 3]) == pytest.approx(2 / math.sqrt(2 * 3))
    assert math.isnan(kendall_tau([1, 1, 1], [1, 2, 3]))
    with pytest.raises(ValueError):
        kendall_tau([1, 2], [1])


def test_moving_average_and_convergence_episode():
    np.testing.assert_allclose(moving_average([1, 2, 3, 4], 2), [1, 1.5, 2.5, 3.5])
    x = [0.0] * 50 + [1.0] * 50  # a step at episode 51
    # the window-10 average reaches 0.9 on the ninth episode of the plateau: episode 59
    assert convergence_episode(x, 10) == 59
    assert convergence_episode([1.0] * 20, 5) == 21  # flat: never rises above its minimum
    assert convergence_episode([0, 1, 1, 1], 1) == 2


def test_bootstrap_t_needs_four_values_and_is_infinite_where_resamples_lack_spread():
    # three values: a resample repeats one value 11 % of the time, so Student t instead
    assert mean_interval([1.0, 2.0, 4.0], 0.95, "bootstrap-t") == mean_interval(
        [1.0, 2.0, 4.0], 0.95, "t")
    # four equal values and one other: a third of the resamples have no spread
    lo, hi = mean_interval([1.0, 1.0, 1.0, 1.0, 2.0], 0.95, "bootstrap-t", 4000)
    assert lo < 1.2 and hi == math.inf
