"""docs/parameters.md is generated from the option lists (scripts/offline --print-parameters markdown):
a default, unit, check or meaning changed in the code without regenerating it fails here. The YAML
form is a config that loads as it is, with every key at its default."""
import os
import subprocess

from conftest import ROOT, run_tool


def test_parameter_reference_is_the_generated_one():
    generated = run_tool("offline", "--print-parameters", "markdown").stdout
    with open(os.path.join(ROOT, "docs", "parameters.md")) as f:
        committed = f.read()
    assert generated == committed, (
        "docs/parameters.md is out of date: regenerate it with\n"
        "  scripts/offline --print-parameters markdown > docs/parameters.md")
    assert generated.count("| `estimator/") > 90 and generated.count("| `frontend/") > 30
    assert generated.count("| `ros/") >= 16


def test_generated_yaml_reference_loads_as_a_config(tmp_path):
    reference = run_tool("offline", "--print-parameters", "yaml").stdout
    with open(os.path.join(ROOT, "config", "euroc.yaml")) as f:
        calibration = f.read()
    cfg = tmp_path / "full.yaml"
    cfg.write_text(calibration + "\n" + reference)
    # An input that does not exist: the config is read and validated first, then the input fails.
    r = run_tool("offline", "--config", cfg, "--input", tmp_path / "none", "--out", tmp_path / "o", check=False)
    assert "invalid configuration" not in r.stderr, r.stderr
    assert "config: " in r.stdout, r.stdout + r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text(calibration + "\n" + reference.replace("max_clones: 20", "max_clone: 20"))
    r = run_tool("offline", "--config", bad, "--input", tmp_path / "none", "--out", tmp_path / "o", check=False)
    assert r.returncode == 1
    assert "'estimator/max_clone' is not a known parameter (did you mean 'estimator/max_clones'?)" in r.stderr
