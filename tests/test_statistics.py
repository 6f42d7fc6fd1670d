"""Campaign statistics against hand-computed values."""

import numpy as np
import pytest

from activeeye_drake.analysis.statistics import cell_statistics, error_statistics


def test_error_statistics_by_hand():
    e = np.array([[0.3, -0.1, 0.2], [-0.5, -0.3, 0.4], [0.2, -0.2, 0.0]])
    s = error_statistics(e)
    np.testing.assert_allclose(s["max_positive_mm"], [0.3, 0.0, 0.4])
    np.testing.assert_allclose(s["max_negative_mm"], [-0.5, -0.3, 0.0])
    np.testing.assert_allclose(s["mean_mm"], [0.0, -0.2, 0.2])
    # Sample standard deviation: X deviations 0.3, -0.5, 0.2 -> sqrt(0.38 / 2).
    np.testing.assert_allclose(s["std_mm"], [np.sqrt(0.19), 0.1, 0.2])
    np.testing.assert_allclose(s["rms_mm"], [np.sqrt(0.38 / 3), np.sqrt(0.14 / 3),
                                             np.sqrt(0.2 / 3)])


def test_cell_statistics_count_and_filter():
    records = [
        dict(head="static", focal_mm=25.0, converged=True, iterations=8,
             error_mm=[0.5, 0.1, -0.9]),
        dict(head="static", focal_mm=25.0, converged=True, iterations=10,
             error_mm=[-0.1, 0.3, 0.1]),
        dict(head="static", focal_mm=25.0, converged=False, reason="lost_track", iterations=2),
        dict(head="fixating", focal_mm=25.0, converged=True, iterations=99,
             error_mm=[9.0, 9.0, 9.0]),
        dict(head="static", focal_mm=35.0, converged=True, iterations=99,
             error_mm=[9.0, 9.0, 9.0]),
    ]
    s = cell_statistics(records, "static", 25.0, bound_mm=np.array([1.0, 0.2, 0.8]))
    assert (s.trials, s.converged) == (3, 2)
    assert s.convergence_rate == pytest.approx(2 / 3)
    assert s.mean_iterations == pytest.approx(9.0)
    np.testing.assert_allclose(s.mean_mm, [0.2, 0.2, -0.4])
    np.testing.assert_allclose(s.inside_bound, [1.0, 0.5, 0.5])


def test_empty_cell_is_nan_not_an_error():
    s = error_statistics(np.zeros((0, 3)))
    assert np.all(np.isnan(s["mean_mm"]))
    assert np.all(np.isnan(error_statistics([[0.1, 0.2, 0.3]])["std_mm"]))
