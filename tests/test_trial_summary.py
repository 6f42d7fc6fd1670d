"""The trial's summary says first what a person asks: converged or why not,
inside the one-pixel bound or not on each axis, the error, the time."""

from activeeye_drake.cli import trial_summary


def record(**changes):
    base = dict(seed=3, focal_mm=25.0, fixate=False, active_head=True, wide_search=False,
                converged=True, reason="", iterations=9, looks=20, sim_time_s=6.5,
                wall_time_s=3.1, error_mm=[0.2, -0.1, 0.05], k_measured=[], k_true=[],
                stage_time_s={"search": 0.5, "probe": 1.0, "refine": 2.0, "done": 0.5})
    base.update(changes)
    return base


def test_a_converged_trial_inside_the_bound_says_so():
    text = trial_summary(record())
    lines = text.splitlines()
    assert lines[1].startswith("  converged after 9 servo steps and 20 looks")
    assert "X +0.200   Y -0.100   Z +0.050" in text
    # At 25 mm one pixel is 2050 * 0.01 / 25 = 0.82 mm across and
    # 2050^2 * 0.01 / (25 * 940) = 1.788 mm in depth (the paper's geometry).
    assert "X ±1.788  Y ±0.820  Z ±0.820   inside on every axis" in text


def test_an_error_beyond_the_bound_names_the_axis():
    text = trial_summary(record(error_mm=[0.1, 0.9, -0.5]))
    assert "OUTSIDE on Y (+0.900 beyond ±0.820)" in text
    assert "Z" not in text.split("OUTSIDE on ")[1]


def test_a_failed_trial_says_why_and_where():
    text = trial_summary(record(converged=False, reason="lost_track (right_camera: occluded)",
                                stage_time_s={"search": 0.5, "probe": 1.0, "failed": 0.5}))
    assert "FAILED: lost_track (right_camera: occluded) (in stage probe)" in text


def test_zoom_factors_are_explained_once():
    text = trial_summary(record(focal_mm=45.0, k_measured=[1.4, 1.286], k_true=[1.4001, 1.2857]))
    assert "k = f'/f, measured from the target's apparent size (true): 1.4000 (1.4001)" in text


def test_a_held_pursuit_outside_the_bound_at_its_end_says_what_judged_it():
    # The target moves on after the final move, so the error at the trial's
    # end can lie outside the bound of a trial that held it.
    text = trial_summary(record(
        error_mm=[0.2, -1.1, 0.05], pursuit_s=10.0,
        target_motion={"described": "line 2 mm/s along [0.0, 2.0, 0.0]"},
        pursuit=dict(acquire_s=5.1, held_s=10.0, rms_mm=[0.3, 0.2, 0.06],
                     max_mm=[0.8, 0.4, 0.2], lag_s=0.0)))
    lines = text.splitlines()
    assert lines[1].startswith("  converged")
    assert "the trial is judged by its hold, under pursuit" in lines[2]
    assert "OUTSIDE on Y (-1.100 beyond ±0.820)" in text
    assert "pursuit: acquired at 5.10 s, held 10.00 s" in text
