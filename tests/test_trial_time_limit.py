"""A trial that never ends in wall-clock time (a plugin's step that never
returns) is stopped at ``trial.wall_time_limit_s`` and recorded as a
``wall_time_limit`` failure; a campaign goes on with its other trials, and
a trial stuck where its own timer cannot reach it (signals blocked, as in C
code) has its worker killed and replaced by the driver."""

import json
import subprocess
import sys
import time

import pytest

from activeeye_drake.wall_clock import WallTimeLimit, wall_time_limit

CLI = [sys.executable, "-m", "activeeye_drake.cli"]

# A law that hangs at its first look: in Python (`python`), or in a C call
# that never returns to Python (`blocked`: the timer's signal blocked in
# this thread, libc's sleep).
HANG_PLUGIN = '''
import ctypes, dataclasses as dc, signal, time
from activeeye_drake.plugins import ControlLaw, ControllerSummary, Done, register_control_law


@dc.dataclass
class State:
    stage: str = "search"


class Hanging:
    def __init__(self, how):
        self.how = how

    def initial_state(self):
        return State()

    def act(self, state, look, situation):
        if self.how == "none":
            return Done()
        if self.how == "blocked":
            signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM])
            ctypes.CDLL(None).sleep(1000)
        if self.how == "raise":
            raise ValueError("a bug in the plugin")
        while True:
            time.sleep(0.05)

    def summary(self, state):
        return ControllerSummary(iterations=0, jacobian_condition=float("nan"), final_u=None,
                                 J=None, estimator="")

    def prediction(self, state):
        return None


@register_control_law
@dc.dataclass
class Hang(ControlLaw):
    how: str = "python"

    def method_name(self):
        return f"hang_{self.how}"

    def make_controller(self, servo, head):
        return Hanging(self.how)
'''


def test_a_block_past_its_limit_is_stopped_and_the_timer_put_back():
    start = time.monotonic()
    with pytest.raises(WallTimeLimit, match="trial.wall_time_limit_s = 0.3 s"):
        with wall_time_limit(0.3):
            while True:
                time.sleep(0.01)
    assert 0.25 < time.monotonic() - start < 2.0
    with wall_time_limit(5.0):
        pass
    import signal
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


@pytest.fixture
def plugin(tmp_path):
    path = tmp_path / "hang.py"
    path.write_text(HANG_PLUGIN)
    return path


def test_a_trial_that_hangs_is_one_line_and_exit_1(plugin):
    result = subprocess.run(
        [*CLI, "trial", "--plugin", str(plugin), "--scenario_text",
         "{sensor: {fidelity: kinematic}, servo: {controller: !Hang {}}, "
         "trial: {wall_time_limit_s: 2}}"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "activeeye: error: the trial ran past trial.wall_time_limit_s = 2 s of wall time: "
        "stopped"]


def test_a_plugin_that_raises_in_its_step_is_one_line_naming_where(plugin):
    result = subprocess.run(
        [*CLI, "trial", "--plugin", str(plugin), "--scenario_text",
         "{sensor: {fidelity: kinematic}, servo: {controller: !Hang {how: raise}}}"],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("activeeye: error: the plugin raised ValueError: a bug in the "
                               f"plugin (at {plugin}:")
    assert lines[0].endswith(" in act)")


@pytest.mark.parametrize("workers", [1, 2])
def test_a_campaign_records_a_hung_trial_and_goes_on(plugin, tmp_path, workers):
    out = tmp_path / "c"
    result = subprocess.run(
        [*CLI, "campaign", "--plugin", str(plugin), "--out", str(out), "--workers",
         str(workers), "--scenario_text",
         "{sensor: {fidelity: kinematic}, trial: {wall_time_limit_s: 1.5}, campaign: "
         "{methods: [!Hang {}, !Hang {how: none}], heads: [static], focal_lengths_mm: [25.0], "
         "trials_per_cell: 2}}"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    by_method = {}
    for r in records:
        by_method.setdefault(r["method"], []).append(r)
    assert [r["failure"]["code"] for r in by_method["hang_python"]] == ["wall_time_limit"] * 2
    assert all(r["failure"]["detail"] == "stopped after 1.5 s of wall time"
               for r in by_method["hang_python"])
    assert all(r["status"] == "finished" for r in records)
    # The trials after them ran: none of them hangs.
    assert len(by_method["hang_none"]) == 2
    assert all((r.get("failure") or {}).get("code") != "wall_time_limit"
               for r in by_method["hang_none"])


def test_a_trial_its_timer_cannot_reach_has_its_worker_killed_and_replaced(plugin, tmp_path):
    out = tmp_path / "c"
    start = time.monotonic()
    result = subprocess.run(
        [*CLI, "campaign", "--plugin", str(plugin), "--out", str(out), "--workers", "2",
         "--scenario_text",
         "{sensor: {fidelity: kinematic}, trial: {wall_time_limit_s: 1}, campaign: "
         "{methods: [!Hang {how: blocked}, !Hang {how: none}], heads: [static], "
         "focal_lengths_mm: [25.0], trials_per_cell: 2}}"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    blocked = [r for r in records if r["method"] == "hang_blocked"]
    assert [r["failure"]["code"] for r in blocked] == ["wall_time_limit"] * 2
    # Killed at 1.25 x the limit + 5 s.
    assert all(r["failure"]["detail"] == "killed by the campaign after 6.25 s of wall time"
               for r in blocked)
    assert len([r for r in records if r["method"] == "hang_none"]) == 2
    assert time.monotonic() - start < 120
