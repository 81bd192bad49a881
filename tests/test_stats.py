import math

import numpy as np
import pytest

from raddqn.study.stats import bootstrap_ci, convergence_episode, iqm, kendall_tau, moving_average


def test_iqm_cuts_a_quarter_each_side():
    assert iqm([1, 2, 3, 4, 100]) == pytest.approx(3.0)  # cuts 1 and 100
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # cuts 1, 2, 7, 100
    assert iqm([2.0, 4.0]) == pytest.approx(3.0)
    assert math.isnan(iqm([]))


def test_bootstrap_ci_brackets_the_mean_and_is_deterministic():
    x = [0.1, 0.4, 0.35, 0.2, 0.5]
    lo, hi = bootstrap_ci(x, 0.95, 5000, seed=1)
    assert lo < np.mean(x) < hi
    assert min(x) <= lo and hi <= max(x)
    assert bootstrap_ci(x, 0.95, 5000, seed=1) == (lo, hi)
    lo2, hi2 = bootstrap_ci(x, 0.5, 5000, seed=1)
    assert lo <= lo2 and hi2 <= hi  # a lower confidence gives a narrower interval
    assert bootstrap_ci([3.0], 0.95) == (3.0, 3.0)
    assert all(math.isnan(v) for v in bootstrap_ci([], 0.95))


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
