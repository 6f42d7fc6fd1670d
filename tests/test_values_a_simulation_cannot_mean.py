"""Values a simulation cannot mean are refused before any work, in words a
user reads; a trial's exit status says how it ended; an install without
git still names the code its records came from."""

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from activeeye_drake.scenario import ScenarioError, load_scenario

CLI = [sys.executable, "-m", "activeeye_drake.cli"]
PACKAGE = Path(__file__).resolve().parent.parent / "activeeye_drake"


@pytest.mark.parametrize("text, named", [
    ("{trial: {max_sim_time_s: -5}}", "trial.max_sim_time_s = -5.0 must be a positive number"),
    ("{trial: {max_sim_time_s: .nan}}", "trial.max_sim_time_s = nan"),
    ("{trial: {max_sim_time_s: .inf}}", "trial.max_sim_time_s = inf"),
    ("{servo: {stage_timeout_s: 1e308}}", "servo.stage_timeout_s = 1e+308 is beyond 3600 s"),
    ("{lens: {max_focal_length_mm: 1e308}}", "lens.max_focal_length_mm = 1e+308 is beyond"),
    ("{head: {baseline_m: 1e9}}", "head.baseline_m = 1000000000.0 is beyond 100 m"),
    ("{perception: {tracker_delay_s: .nan}}", "perception.tracker_delay_s = nan"),
    ("{trial: {randomization: {target_position_range_m: -0.05}}}",
     "target_position_range_m = -0.05 must be >= 0"),
    ("{trial: {randomization: {cyclotorsion_deg: .inf}}}", "cyclotorsion_deg = inf"),
    ("{campaign: {focal_lengths_mm: [25, .nan]}}", "campaign.focal_lengths_mm = [25.0, nan]"),
    ("{servo: {gain: 0.5, gain: 0.6}}",
     "key 'gain' appears twice, at line 1, columns 10 and 21"),
])
def test_a_value_no_simulation_means_is_refused_naming_it(text, named):
    with pytest.raises(ScenarioError, match="^.*" + _escaped(named)):
        load_scenario(scenario_text=text)


def _escaped(text: str) -> str:
    import re
    return re.escape(text)


@pytest.mark.parametrize("content, named", [
    ("servo:\n  gain: 0.5\n  gain: 0.6\n", "key 'gain' appears twice, at lines 2 and 3"),
    ("", "is empty"),
    ("# only a comment\n", "is empty"),
])
def test_a_bad_scenario_file_is_one_line(tmp_path, content, named):
    path = tmp_path / "scenario.yaml"
    path.write_text(content)
    result = subprocess.run([*CLI, "trial", "--scenario", str(path)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines() == [
        line for line in result.stderr.strip().splitlines() if named in line], result.stderr


def test_a_directory_is_not_a_scenario_file(tmp_path):
    result = subprocess.run([*CLI, "campaign", "--scenario", str(tmp_path), "--out",
                             str(tmp_path / "c")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip() == f"activeeye: error: {tmp_path} is a directory, not a " \
                                    "scenario file"
    assert not (tmp_path / "c").exists()


def test_an_empty_scenario_text_changes_nothing():
    assert load_scenario(scenario_text="").servo.gain == load_scenario().servo.gain


KINEMATIC = "{sensor: {fidelity: kinematic}}"


@pytest.mark.parametrize("extra, code, said", [
    ([], 0, "converged after"),
    # Too little simulated time for the probe moves: the trial fails by name.
    (["--scenario_text", "{sensor: {fidelity: kinematic}, trial: {max_sim_time_s: 1.0}}"], 1,
     "FAILED: timeout"),
])
def test_a_trial_exits_0_when_it_converged_and_1_when_it_failed(tmp_path, extra, code, said):
    json_path = tmp_path / "trial.json"
    args = ["--scenario_text", KINEMATIC] if not extra else extra
    result = subprocess.run([*CLI, "trial", "--seed", "0", "--json", str(json_path), *args],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == code, result.stdout + result.stderr
    assert said in result.stdout
    assert json.loads(json_path.read_text())["converged"] is (code == 0)


def _revision_of(package_root: Path) -> str:
    """source_revision() as an import of the package under ``package_root``
    (not a git checkout) gives it."""
    return subprocess.run(
        [sys.executable, "-c", "from activeeye_drake.campaigns.provenance import source_revision; "
                               "print(source_revision())"],
        cwd=package_root, capture_output=True, text=True, timeout=120, check=True,
        env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(package_root)}).stdout.strip()


def test_an_install_without_git_names_its_source_by_a_hash(tmp_path):
    copies = []
    for name in ("one", "two"):
        root = tmp_path / name
        shutil.copytree(PACKAGE, root / "activeeye_drake",
                        ignore=shutil.ignore_patterns("__pycache__"))
        copies.append(root)
    first, second = (_revision_of(root) for root in copies)
    assert first.startswith("sha256:") and len(first) == len("sha256:") + 64
    int(first.removeprefix("sha256:"), 16)
    assert first == second                          # the same source, the same name
    # One changed byte of its code, or of a scenario it ships, names another.
    for changed in ("trial.py", "scenario/loader.py"):
        source = copies[1] / "activeeye_drake" / changed
        source.write_text(source.read_text() + "\n")
        assert _revision_of(copies[1]) not in (first, second)
        second = _revision_of(copies[1])
    # And pages print it whole.
    from activeeye_drake.analysis.pages import _short
    assert _short(first) == first
    assert _short("0123456789abcdef0123456789abcdef01234567") == "0123456789ab"
    # Not the hash of nothing: the files were read.
    assert first != "sha256:" + hashlib.sha256().hexdigest()


def test_dirty_concerns_the_package_s_code_alone_and_names_the_code_that_ran(tmp_path):
    root = tmp_path / "checkout"
    shutil.copytree(PACKAGE, root / "activeeye_drake",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (root / "docs").mkdir()
    (root / "docs" / "page.md").write_text("a page\n")

    def git(*args):
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              check=True).stdout.strip()
    git("init", "-q")
    git("-c", "user.name=t", "-c", "user.email=t@t", "add", "-A")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "code")
    commit = git("rev-parse", "HEAD")
    revision = _revision_of(root)
    assert revision == commit
    # A page changed, or a campaign written into the checkout: still the commit.
    (root / "docs" / "page.md").write_text("a page, rewritten\n")
    (root / "docs" / "new_campaign").mkdir()
    (root / "docs" / "new_campaign" / "trials.jsonl").write_text("{}\n")
    assert _revision_of(root) == commit
    # The code changed (or a module added): dirty, with the hash of what ran.
    source = root / "activeeye_drake" / "trial.py"
    source.write_text(source.read_text() + "\n")
    first = _revision_of(root)
    assert first.startswith(commit + "+dirty:sha256:") and len(first) == len(commit) + 30
    (root / "activeeye_drake" / "new_module.py").write_text("x = 1\n")
    second = _revision_of(root)
    assert second.startswith(commit + "+dirty:sha256:") and second != first
    from activeeye_drake.analysis.pages import _short
    assert _short(second) == f"{commit[:12]}+dirty (code sha256:{second[-16:]})"


def test_a_page_marks_trials_made_from_code_with_changes_not_committed(tmp_path):
    from activeeye_drake.analysis.pages import records_provenance
    from activeeye_drake.campaigns.provenance import new_manifest, write_manifest
    manifest = new_manifest("random_seed: 0\n", ["activeeye", "campaign"])
    manifest["source_revision"] = "0123456789abcdef0123456789abcdef01234567"
    write_manifest(tmp_path, manifest)
    clean = dict(source_revision=manifest["source_revision"])
    dirty = dict(source_revision=manifest["source_revision"] + "+dirty:sha256:00ff00ff00ff00ff")
    assert "not committed" not in records_provenance(tmp_path, [clean, clean])
    text = records_provenance(tmp_path, [clean, dirty, dirty])
    assert "**2 of its 3 trials were made from code with changes not committed**" in text
    assert "+dirty (code sha256:00ff00ff00ff00ff)" in text
