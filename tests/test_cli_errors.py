"""The command line in a subprocess: bad input exits 2 with one line on stderr, no
traceback, and leaves no output directory (or nothing new in an old one)."""

import subprocess
import sys

import pytest

from drake_dcm.robot.config import REPO_ROOT


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "drake_dcm", *args], capture_output=True,
                          text=True, cwd=REPO_ROOT, timeout=300)


def assert_one_line_error(proc: subprocess.CompletedProcess, text: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(f"drake-dcm {proc.args[3]}: error: ") and text in proc.stderr
    assert proc.stdout == ""


@pytest.mark.parametrize("command", ["simulate", "plan"])
def test_bad_scenario_leaves_no_output_dir(tmp_path, command):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\npush:\n  force: \"123\"\n  step: 3\n")
    out = tmp_path / "new" / "out"
    assert_one_line_error(run_cli(command, str(bad), "--out", str(out)),
                          f"{bad}: push.force = '123': must be a list of numbers")
    assert not (tmp_path / "new").exists()


def test_an_old_run_stays_as_it_was(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"old": true}\n')
    bad = tmp_path / "bad.yaml"
    bad.write_bytes((REPO_ROOT / "diagrams" / "fig9_lateral_push.yaml").read_bytes()
                    + b"_anchor: 1\n")
    assert_one_line_error(run_cli("reference", str(bad), "--out", str(out)),
                          "_anchor: unknown key")
    assert [p.name for p in out.iterdir()] == ["summary.json"]
    assert (out / "summary.json").read_text() == '{"old": true}\n'


def test_out_is_a_file(tmp_path):
    (tmp_path / "file").write_text("x")
    assert_one_line_error(
        run_cli("diagram", "diagrams/fig9_lateral_push.yaml", "--out", str(tmp_path / "file")),
        "is a file, must be a directory")


def test_bad_scenario_text_names_the_flag(tmp_path):
    out = tmp_path / "out"
    assert_one_line_error(
        run_cli("simulate", "diagrams/stand.yaml", "--out", str(out), "--scenario-text",
                "{run: {duration: -1}}"),
        "diagrams/stand.yaml with --scenario-text: run.duration = -1.0 s: must be in [0, 600]")
    assert not out.exists()
