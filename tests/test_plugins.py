"""A law from the user's own file: ``--plugin`` imports it before the
scenario is read, campaign workers import it too, the manifest pins its
bytes, and a bad plugin is one line before any work. The example law,
examples/ibvs_mean.py, runs through a campaign and its report."""

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from activeeye_drake.plugins import load_plugin
from activeeye_drake.servo.ibvs import stereo_interaction_matrix

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "ibvs_mean.py"
CLI = [sys.executable, "-m", "activeeye_drake.cli"]
GRID = ("{sensor: {fidelity: kinematic}, campaign: {methods: [!IbvsMean {}, "
        "!IbvsMean {condition: after_zoom}], heads: [static], focal_lengths_mm: [25.0, 45.0], "
        "trials_per_cell: 2}}")


def run(*args, cwd):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=600, cwd=cwd)


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("activeeye:")]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """The example law's campaign, run from a directory of its own with two
    workers (each imports the plugin), and its report."""
    here = tmp_path_factory.mktemp("study")
    plugin = here / "ibvs_mean.py"
    shutil.copy(EXAMPLE, plugin)
    ran = run("campaign", "--plugin", "ibvs_mean.py", "--out", "c", "--workers", "2",
              "--scenario_text", GRID, cwd=here)
    assert ran.returncode == 0, ran.stderr
    reported = run("report", "--plugin", "ibvs_mean.py", "c", "--out", "page", cwd=here)
    assert reported.returncode == 0, reported.stderr
    return here


def test_the_example_law_runs_through_a_campaign_and_its_report(campaign):
    records = [json.loads(line) for line in (campaign / "c" / "trials.jsonl").read_text()
               .splitlines()]
    assert len(records) == 8 and all(r["status"] == "finished" for r in records)
    assert {r["method"] for r in records} == {"ibvs_mean:as_calibrated", "ibvs_mean:after_zoom"}
    # A law that learns no J has no estimator in its record.
    assert all(r["learns_jacobian"] is False and r["estimator"] is None
               and r["estimator_name"] is None for r in records)
    as_calibrated = [r for r in records if r["method"] == "ibvs_mean:as_calibrated"]
    assert all(r["converged"] for r in as_calibrated)
    page = (campaign / "page" / "report.md").read_text()
    assert "# Control laws compared" in page
    assert "`ibvs_mean`, IBVS with the interaction matrix averaged" in page
    assert "| ibvs_mean:after_zoom | 45 mm |" in page


def test_the_manifest_pins_the_plugin_file_and_its_bytes(campaign):
    manifest = json.loads((campaign / "c" / "campaign.json").read_text())
    plugin = campaign / "ibvs_mean.py"
    assert manifest["plugins"] == [dict(spec="ibvs_mean.py", path=str(plugin.resolve()),
                                        sha256=hashlib.sha256(plugin.read_bytes()).hexdigest())]


def test_a_rerun_with_the_plugin_changed_or_missing_is_refused(campaign, tmp_path):
    study = tmp_path / "study"
    shutil.copytree(campaign, study)
    # The manifest names the plugin by its path: the copy's.
    manifest_path = study / "c" / "campaign.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["plugins"][0]["path"] = str((study / "ibvs_mean.py").resolve())
    manifest_path.write_text(json.dumps(manifest))
    before = (study / "c" / "trials.jsonl").read_text()
    more = GRID.replace("trials_per_cell: 2", "trials_per_cell: 3")
    with (study / "ibvs_mean.py").open("a") as f:
        f.write("\n# changed\n")
    changed = run("campaign", "--plugin", "ibvs_mean.py", "--out", "c", "--scenario_text", more,
                  cwd=study)
    assert changed.returncode == 2
    [line] = error_lines(changed.stderr)
    assert "another version of the plugin" in line and "ibvs_mean.py" in line
    missing = run("campaign", "--out", "c", "--scenario_text", more, cwd=study)
    assert missing.returncode == 2 and "!IbvsMean is not a known tag" in missing.stderr
    assert (study / "c" / "trials.jsonl").read_text() == before


@pytest.mark.parametrize("content, named", [
    (None, "--plugin {path}: no such file"),
    ("def broken(:\n", "--plugin {path}: syntax error at line 1"),
    ("raise RuntimeError('no licence')\n",
     "--plugin {path}: importing it raised RuntimeError: no licence"),
    ("import sys\nsys.exit(3)\n", "--plugin {path}: importing it called sys.exit(3)"),
    ("import dataclasses as dc\n"
     "from activeeye_drake.scenario import ControlLaw, register_control_law\n"
     "@register_control_law\n@dc.dataclass\nclass Ibvs(ControlLaw):\n    pass\n",
     "the tag !Ibvs is registered twice, by activeeye_drake.servo.ibvs and by"),
])
def test_a_bad_plugin_is_one_line_before_any_work(tmp_path, content, named):
    path = tmp_path / "mine.py"
    if content is not None:
        path.write_text(content)
    result = run("campaign", "--plugin", str(path), "--out", str(tmp_path / "c"), cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    [line] = error_lines(result.stderr)
    assert named.format(path=path) in line, line
    assert not (tmp_path / "c").exists()


def test_the_mean_interaction_matrix_is_the_mean_of_the_two_ends():
    mean_interaction_matrix = sys.modules[load_plugin(str(EXAMPLE)).module].mean_interaction_matrix
    rng = np.random.default_rng(0)
    projections = {c: np.hstack([np.eye(3) * 1000.0, rng.normal(size=(3, 1))])
                   for c in ("left_camera", "right_camera")}
    for P in projections.values():
        P[2, 3] = 2.0                               # every point 2 m in front
    a, b = np.array([0.01, 0.02, 0.0]), np.array([0.03, -0.01, 0.05])
    L_a, L_b = (stereo_interaction_matrix(projections, p) for p in (a, b))
    assert np.allclose(mean_interaction_matrix(projections, a, b), (L_a + L_b) / 2)
    assert np.allclose(mean_interaction_matrix(projections, a, a), L_a)


def test_dask_workers_import_the_plugin_too(tmp_path):
    distributed = pytest.importorskip("distributed")
    from activeeye_drake.campaigns.campaign import run_campaign
    from activeeye_drake.plugins import load_plugins
    from activeeye_drake.scenario import load_scenario
    plugins = load_plugins([str(EXAMPLE)])
    scenario = load_scenario(scenario_text=GRID.replace("trials_per_cell: 2", "trials_per_cell: 1")
                             .replace(", !IbvsMean {condition: after_zoom}", "")
                             .replace("[25.0, 45.0]", "[25.0]"))
    # Worker processes of their own: the plugin is not imported there until a task does.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        records = run_campaign(scenario, tmp_path, scheduler=cluster.scheduler_address,
                               progress=False, plugins=plugins)
    assert [r["status"] for r in records] == ["finished"]
    assert records[0]["method"] == "ibvs_mean:as_calibrated" and records[0]["converged"]
