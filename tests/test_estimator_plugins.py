"""A Jacobian estimator from the user's own file, registered as the built-in
ones are: the example memory-based estimator (examples/memory_jacobian.py)
against an analytic Jacobian, through a trial, a campaign beside Broyden and
the estimator page; learning steps stamped with their time and the arm's
joints; a plugin installed as a package's entry point; a bad one refused in
one line."""

import dataclasses as dc
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from activeeye_drake.plugins import (JacobianEstimate, JacobianEstimatorConfig, load_plugin,
                                     register_jacobian_estimator)
from activeeye_drake.registry import default_jacobian_estimator, jacobian_estimators
from activeeye_drake.scenario import ServoConfig, load_scenario
from activeeye_drake.servo.estimators import Broyden, Kalman, ReprobeOnly, Rls, Robust
from activeeye_drake.trial import build_trial, run_trial

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "memory_jacobian.py"
CLI = [sys.executable, "-m", "activeeye_drake.cli"]
KINEMATIC = "{sensor: {fidelity: kinematic}}"


def run(*args, cwd, env=None):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=600, cwd=cwd,
                          env=env)


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("activeeye:")]


def example():
    return sys.modules[load_plugin(str(EXAMPLE)).module]


def test_the_built_in_estimators_are_registered_as_a_plugins_are():
    assert set(jacobian_estimators()) >= {Broyden, Rls, Kalman, ReprobeOnly, Robust}
    # The default is the registry's declaration, the first it lists.
    assert type(default_jacobian_estimator()) is Broyden is jacobian_estimators()[0]
    assert isinstance(ServoConfig().estimator, Broyden)
    # One name: the YAML tag is the class is what records call it.
    scenario = load_scenario(scenario_text="{servo: {estimator: !Rls {forgetting: 0.8}}}")
    assert type(scenario.servo.estimator) is Rls
    assert scenario.servo.estimator.name() == "Rls(forgetting=0.8)"


# ---- the memory-based estimator's maths, against an analytic J ------------

def two_region_jacobians():
    """J in two regions of joint space: the head's view of the arm rotated
    by 25 degrees between them (px per m)."""
    J_a = np.array([[30.0, -1250.0, 10.0], [15.0, 20.0, -1250.0], [-420.0, -60.0, 5.0]])
    c, s = np.cos(np.radians(25.0)), np.sin(np.radians(25.0))
    return J_a, J_a @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_local_fit_recovers_each_regions_jacobian_where_one_global_fit_cannot():
    m = example()
    rng = np.random.default_rng(0)
    J_a, J_b = two_region_jacobians()
    q_a, q_b = np.zeros(7), np.full(7, 0.5)
    samples = []
    for i in range(40):
        J, q = (J_a, q_a) if i % 2 == 0 else (J_b, q_b)
        dF = rng.normal(size=3) * 0.005
        samples.append(m.Sample(q + 0.01 * rng.normal(size=7), dF,
                                -J @ dF + 0.02 * rng.normal(size=3)))
    samples = tuple(samples)
    for J, q in ((J_a, q_a), (J_b, q_b)):
        local = m.local_jacobian(m.nearest(samples, q, 8), None, 0.0)
        assert np.linalg.norm(local - J) / np.linalg.norm(J) < 0.01
    everything = m.local_jacobian(list(samples), None, 0.0)
    assert min(np.linalg.norm(everything - J) / np.linalg.norm(J) for J in (J_a, J_b)) > 0.1


def test_the_memory_is_carried_in_the_estimate_bounded_and_rescaled_with_a_zoom():
    m = example()
    estimator = m.MemoryJacobian(neighbours=4, memory_size=5).make_estimator()
    J_a, _ = two_region_jacobians()
    probes = 0.01 * np.eye(3)
    estimate = estimator.initialise(-J_a @ probes, probes)
    np.testing.assert_allclose(estimate.J, J_a, rtol=1e-9)
    rng = np.random.default_rng(1)
    for _ in range(6):
        dF = rng.normal(size=3) * 0.005
        before = estimate
        estimate = estimator.update(estimate, dF, -J_a @ dF)
        assert len(before.extra) <= 5     # the estimate before is not changed
    assert len(estimate.extra) == 5
    np.testing.assert_allclose(estimate.J, J_a, rtol=1e-6)
    zoomed = estimator.rescale(estimate, 1.8)
    np.testing.assert_allclose(zoomed.J, 1.8 * J_a, rtol=1e-6)
    dF = np.array([0.004, -0.002, 0.003])
    # Its memory zoomed with it: a step at the new scale leaves J where it is.
    again = estimator.update(zoomed, dF, -1.8 * J_a @ dF)
    np.testing.assert_allclose(again.J, 1.8 * J_a, rtol=1e-6)


# ---- learning steps carry their time and the arm's joints ----------------

# Every learning step a StepRecorder was given, in order.
SEEN_STEPS: list = []


@register_jacobian_estimator
@dc.dataclass
class StepRecorder(JacobianEstimatorConfig):
    """Broyden's estimates, keeping every learning step it is given."""

    def make_estimator(self):
        return self

    def initialise(self, du, dF, step=None):
        SEEN_STEPS.append(step)
        return Broyden().initialise(du, dF)

    def update(self, estimate, dF, du, step=None):
        SEEN_STEPS.append(step)
        return Broyden().update(estimate, dF, du)

    def rescale(self, estimate, k, step=None):
        SEEN_STEPS.append(step)
        return Broyden().rescale(estimate, k)

    def reprobes(self):
        return 1


def test_each_learning_step_carries_its_time_and_the_arms_joints():
    trial = build_trial(load_scenario(None, KINEMATIC, "{servo: {estimator: !StepRecorder {}, "
                                                        "final_focal_length_mm: 35}}"))
    SEEN_STEPS.clear()
    record = run_trial(trial, seed=2)
    assert record["converged"] and record["estimator_tag"] == "StepRecorder"
    steps = list(SEEN_STEPS)
    assert len(steps) >= 3 and type(steps[0]).__name__ == "LearnFromProbes"
    times = [s.time_s for s in steps]
    assert all(0.0 < t <= record["sim_time_s"] for t in times)
    assert times == sorted(times) and len(set(times)) == len(times)
    plant = trial.control_plant
    context = plant.CreateDefaultContext()
    flange = plant.GetFrameByName("iiwa_link_ee")
    for step in steps:
        assert step.q_rad.shape == (plant.num_positions(),)
        # The arm stands at its command when it learns: the joints' flange
        # is the commanded flange (ideal motion ends each move exactly).
        plant.SetPositions(context, step.q_rad)
        np.testing.assert_allclose(flange.CalcPoseInWorld(context).translation(),
                                   step.flange_m, atol=1e-6)


def test_an_estimate_of_any_size_passes_the_estimator_block():
    from pydrake.common.value import AbstractValue
    from pydrake.systems.analysis import Simulator

    from activeeye_drake.servo.protocol import LearnFromProbes, LearningRequest
    from activeeye_drake.systems.jacobian_estimator import JacobianEstimatorSystem

    class TwelveStates:
        def initialise(self, du, dF):
            return JacobianEstimate(J=-du @ np.linalg.pinv(dF), P=np.eye(12))

    system = JacobianEstimatorSystem(TwelveStates(), 0.02)
    context = system.CreateDefaultContext()
    probes = 0.01 * np.eye(3)
    system.GetInputPort("learning").FixValue(context, AbstractValue.Make(
        LearningRequest(1, LearnFromProbes(-np.eye(3) @ probes, probes))))
    Simulator(system, context).AdvanceTo(0.02)
    np.testing.assert_array_equal(system.GetOutputPort("covariance").Eval(context), np.eye(12))


# ---- from the command line ---------------------------------------------------

@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The example estimator beside Broyden: a kinematic campaign from a
    directory of its own, two workers (each imports the plugin), and its page."""
    here = tmp_path_factory.mktemp("estimator_study")
    shutil.copy(EXAMPLE, here / "memory_jacobian.py")
    grid = ("{sensor: {fidelity: kinematic}, campaign: {estimators: [!Broyden {}, "
            "!MemoryJacobian {neighbours: 8}], heads: [static], focal_lengths_mm: [45.0], "
            "trials_per_cell: 4}}")
    ran = run("campaign", "--plugin", "memory_jacobian.py", "--out", "c", "--workers", "2",
              "--scenario_text", grid, cwd=here)
    assert ran.returncode == 0, ran.stderr
    reported = run("report", "--plugin", "memory_jacobian.py", "c", "--out", "page", cwd=here)
    assert reported.returncode == 0, reported.stderr
    return here


def test_the_example_estimator_runs_beside_broyden_in_a_campaign_and_its_page(study):
    records = [json.loads(line) for line in (study / "c" / "trials.jsonl").read_text()
               .splitlines()]
    assert len(records) == 8 and all(r["status"] == "finished" for r in records)
    assert {r["estimator_tag"] for r in records} == {"Broyden", "MemoryJacobian"}
    memory = [r for r in records if r["estimator_tag"] == "MemoryJacobian"]
    assert {r["estimator_name"] for r in memory} == {"MemoryJacobian(neighbours=8)"}
    assert {r["estimator"] for r in memory} == {"MemoryJacobian"}
    # Each of its trials ends inside the one-pixel bound at 45 mm, as the
    # paper's method must whatever its estimator (0.99, 0.46, 0.46 mm).
    assert all(r["converged"] for r in memory)
    assert all(np.all(np.abs(r["error_mm"]) < [0.993, 0.456, 0.456]) for r in memory)
    page = (study / "page" / "report.md").read_text()
    assert "MemoryJacobian(neighbours=8)" in page and "Broyden" in page
    # What each estimator is, as it says itself.
    assert "- `MemoryJacobian`: A memory of (joints, move, image change) samples" in page
    assert "- `Broyden`: Broyden's rank-one update of J after each step, guarded." in page
    manifest = json.loads((study / "c" / "campaign.json").read_text())
    assert [Path(p["path"]).name for p in manifest["plugins"]] == ["memory_jacobian.py"]


def test_a_trial_runs_with_the_example_estimator_and_says_so_in_its_json(tmp_path):
    shutil.copy(EXAMPLE, tmp_path / "memory_jacobian.py")
    ran = run("trial", "--plugin", "memory_jacobian.py", "--seed", "4", "--json", "t.json",
              "--scenario_text", "{sensor: {fidelity: kinematic}, servo: {estimator: "
              "!MemoryJacobian {memory_size: 30}}}", cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    record = json.loads((tmp_path / "t.json").read_text())
    assert record["estimator_name"] == "MemoryJacobian(memory_size=30)" and record["converged"]


def installed_plugin(tmp_path: Path) -> dict:
    """A package ``my_lab`` installed as pip installs one (its code and a
    ``.dist-info`` with an entry point in the group), on a PYTHONPATH."""
    site = tmp_path / "site"
    (site / "my_lab").mkdir(parents=True)
    (site / "my_lab" / "__init__.py").write_text("")
    shutil.copy(EXAMPLE, site / "my_lab" / "estimators.py")
    info = site / "my_lab-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-lab\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[activeeye_drake.plugins]\nmy_lab = my_lab.estimators\n")
    import os
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(site), *filter(None, [os.environ.get("PYTHONPATH")])]))


def test_an_installed_packages_entry_point_is_a_plugin_by_its_name(tmp_path):
    env = installed_plugin(tmp_path)
    ran = run("trial", "--plugin", "my_lab", "--seed", "1", "--json", "t.json",
              "--scenario_text", "{sensor: {fidelity: kinematic}, servo: {estimator: "
              "!MemoryJacobian {}}}", cwd=tmp_path, env=env)
    assert ran.returncode == 0, ran.stderr
    assert json.loads((tmp_path / "t.json").read_text())["estimator_tag"] == "MemoryJacobian"
    unknown = run("trial", "--plugin", "no_such_lab", cwd=tmp_path, env=env)
    assert unknown.returncode == 2
    [line] = error_lines(unknown.stderr)
    assert "no_such_lab" in line and "entry points in activeeye_drake.plugins: my_lab" in line


@pytest.mark.parametrize("content, named", [
    ("import dataclasses as dc\n"
     "from activeeye_drake.plugins import JacobianEstimatorConfig, register_jacobian_estimator\n"
     "@register_jacobian_estimator\n@dc.dataclass\nclass Rls(JacobianEstimatorConfig):\n"
     "    pass\n",
     "the tag !Rls is registered twice, by activeeye_drake.servo.estimators and by"),
    ("from activeeye_drake.plugins import JacobianEstimatorConfig, register_jacobian_estimator\n"
     "@register_jacobian_estimator\nclass Loose(JacobianEstimatorConfig):\n    pass\n",
     "is not a JacobianEstimatorConfig dataclass"),
])
def test_a_bad_estimator_plugin_is_one_line_before_any_work(tmp_path, content, named):
    path = tmp_path / "mine.py"
    path.write_text(content)
    result = run("campaign", "--plugin", str(path), "--out", str(tmp_path / "c"), cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    [line] = error_lines(result.stderr)
    assert named in line and str(path) in line, line
    assert not (tmp_path / "c").exists()
