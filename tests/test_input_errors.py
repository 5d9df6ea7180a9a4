"""Every kind of bad input gets a one-line ConfigError naming the file and the field, for
every command; mutated shipped files (hypothesis) end in such an error or a normal load."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from input_fuzz import cases, check_case  # tests/ is on sys.path

from drake_dcm import cli
from drake_dcm.json_output import json_text, write_json
from drake_dcm.mpc import config as mpc_config
from drake_dcm.output_dir import output_guard
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.validation import ConfigError

DIAGRAMS = REPO_ROOT / "diagrams"
FIG9 = (DIAGRAMS / "fig9_lateral_push.yaml").read_text()
COMMANDS = ("reference", "plan", "simulate", "diagram", "push-sweep")


def _fig9(**sections: object) -> str:
    """fig9 with sections (dotted keys) replaced; a value of `...` deletes the key."""
    doc = yaml.safe_load(FIG9)
    for dotted, value in sections.items():
        *parents, key = dotted.split("__")
        node = doc
        for p in parents:
            node = node.setdefault(p, {})
        if value is ...:
            node.pop(key, None)
        else:
            node[key] = value
    return yaml.safe_dump(doc)


def _error(tmp_path: Path, data: str | bytes, command: str = "reference") -> str:
    path = tmp_path / "s.yaml"
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    with pytest.raises(ConfigError) as err:
        load_simulation_scenario(path, command)
    message = str(err.value)
    assert message.startswith(str(path)) and "\n" not in message and len(message) < 1000
    return message[len(str(path)):]


CASES = {
    # YAML syntax: line and column
    "tab": ("plan:\n\twalk: {}\n", r"^:2:1: YAML syntax error: found character '\\t'"),
    "unclosed bracket": ("push: {force: [1, 2\n", r"^:\d+:\d+: YAML syntax error"),
    "unknown tag": ("name: !foo x\n", r"^:1:7: YAML syntax error: .*tag '!foo'"),
    "NUL byte": (b"name: a\x00b\n", r"holds NUL bytes"),
    "complex key": ("? [a, b]\n: 1\n", r"^:1:3: YAML syntax error: found unhashable key"),
    "duplicate key": ("name: a\nname: b\n", r"^:2:1: YAML syntax error: duplicate key 'name'"),
    "deep nesting": ("push: " + "[" * 5000 + "]" * 5000 + "\n", r"nested too deeply"),
    # encodings
    "UTF-16": (FIG9.encode("utf-16"), r"is UTF-16 text, must be UTF-8"),
    "latin-1": ("# caf\xe9\n".encode("latin-1"), r"^:1: byte 5 is not UTF-8"),
    "PNG as robot": ("robot: diagrams/figures/fig9_dcm.png\n", r"fig9_dcm\.png: holds NUL"),
    "empty": ("", r"the file is empty"),
    "only a comment": ("# nothing\n", r"the file is empty"),
    # shapes of sections and mappings
    "mpc scalar": (_fig9(mpc=5), r"mpc = 5: must be a mapping with keys among \['enabled'"),
    "mpc list": (_fig9(mpc=[1]), r"mpc = \[1\]: must be a mapping"),
    "plan null": (_fig9(plan=None), r"plan = null: must be a mapping"),
    "push list": (_fig9(push=[1, 2]), r"push = \[1, 2\]: must be a mapping .* or null"),
    "reachability scalar": (_fig9(mpc__reachability=3), r"mpc\.reachability = 3: must be a"),
    "robot list": (_fig9(robot=[1]), r"robot = \[1\]: must be a mapping .* or a string"),
    "terrain item": (_fig9(plant__terrain=[5]), r"plant\.terrain\[0\] = 5: must be a mapping"),
    "weights null": (_fig9(mpc__weights=None), r"mpc\.weights = null: must be a mapping from"),
    "weights string": (_fig9(mpc__weights="F"), r"mpc\.weights = 'F': must be a mapping from"),
    "joints list": (_fig9(robot__nominal_joints=[1]), r"robot\.nominal_joints = \[1\]: must"),
    "non-string key": ("1: x\n", r"key 1 is not a field name: must be one of \['name'"),
    "null key": (_fig9(mpc__weights={None: 1}), r"mpc\.weights: key null: must be a string"),
    # numbers
    "huge integer": ("run: {duration: 1" + "0" * 400 + "}\n",
                     r"run\.duration = an integer of 401 digits: is too large"),
    "huge float": ("run: {duration: 1.0e+400}\n", r"run\.duration = inf: must be a finite"),
    "not a number": (_fig9(plan__walk__step_length="abc"),
                     r"plan\.walk\.step_length = 'abc': must be a number"),
    "float not a list": (_fig9(push__force=1.5), r"push\.force = 1\.5: must be a list of numbers"),
    "digit string": (_fig9(push__force="123"), r"push\.force = '123': must be a list of numbers"),
    "list index": (_fig9(push__force=[0, "x", 0]), r"push\.force\[1\] = 'x': must be a number"),
    "long value": (_fig9(name="x" * 100_000), r"name = 'xxx.*\.\.\.' \(100000 characters\): is"),
    # robot paths
    "robot number": (_fig9(robot=5), r"robot = 5: must be a mapping"),
    "robot bool": (_fig9(robot=True), r"robot = true: must be a mapping"),
    "robot null": (_fig9(robot=None), r"robot = null: must be a mapping"),
    "robot long path": (_fig9(robot="x" * 5000), r"robot = 'xx.*: is 5000 characters long"),
    "robot not a robot": (_fig9(robot="diagrams/fig9_lateral_push.yaml"),
                          r"fig9_lateral_push\.yaml: name: unknown key: must be one of "
                          r"\['model_path'"),
    "robot directory": (_fig9(robot="models"),
                        r"robot = 'models': is a directory, must be a robot YAML file"),
    # open upper bounds: every grid is bounded before it is allocated
    "reference.dt": (_fig9(reference__dt=1e-9), r"reference\.dt = 1e-09 s: must be in \[0\.0001"),
    "omega_dt": (_fig9(reference__omega_dt=1e-9), r"reference\.omega_dt = 1e-09 s: must be in"),
    "mpc.dt": (_fig9(mpc__dt=1e-9), r"mpc\.dt = 1e-09 s: must be in \[0\.001, 0\.5\] s"),
    "long step": (_fig9(plan__walk__step_duration=1e6),
                  r"step_duration = 1000000\.0 s: must be in \(0, 10\]"),
    "run duration": (_fig9(run={"duration": 1e6}),
                     r"run\.duration = 1000000\.0 s: must be in \[0, 600\] s"),
    "grid samples": (_fig9(plan__walk__num_steps=200, plan__walk__step_duration=10.0,
                           plan__walk__double_support_duration=1.0, push=None,
                           reference__dt=1e-4),
                     r"reference\.dt = 0\.0001 s: the plan's 2001 s would take 2e\+07 "
                     r"samples: must be >= 0\.01 s \(at most 200000 samples\)"),
    # silently accepted before
    "underscore key": (_fig9(_x=1), r"^: _x: unknown key: must be one of \['name'"),
    "push step beyond the plan": (_fig9(push__step=9), r"push\.step = 9: must be an integer in "
                                                       r"\[1, 6\] \(the plan's steps\)"),
    "pelvis names another body": (_fig9(robot={"pelvis_body": "torso"}),
                                  r"robot\.pelvis_body = 'torso': must be the model's floating "
                                  r"base body \(pelvis"),
    "force": (_fig9(push__force=[0, 1e300, 0]), r"push\.force\[1\] = 1e\+300 N: must be in "
                                                r"\[-5000, 5000\] N"),
    "force magnitude": (_fig9(push__force=[4000, 4000, 0]), r"its magnitude 5656\.85 N must"),
    "push point": (_fig9(push__point=[1e6, 0, 0]), r"push\.point\[0\] = 1000000\.0 m: must be in "
                                                   r"\[-2, 2\] m"),
    "ground_z": (_fig9(plan__walk__ground_z=1e6),
                 r"ground_z = 1000000\.0 m: must be in \[-10, 10\]"),
    "feet in the air": (_fig9(plan__walk__ground_z=5), r"plan\.walk\.ground_z: the initial left "
                                                       r"sole is at z = 5 m, the terrain"),
    "start_x": (_fig9(plan__walk__start_x=1e300), r"start_x = 1e\+300 m: must be in \[-100, 100"),
    "push after the end": (_fig9(push__step=..., push__start_time=100.0),
                           r"push\.start_time: the push starts at 100 s: must start before the "
                           r"run ends \(11 s, run\.duration or the plan's end plus "
                           r"run\.settle_time\)"),
    "terrain around the feet": (_fig9(plant__terrain=[{"center": [0, 0, 0.5],
                                                        "size": [1, 1, 1]}]),
                                r"initial left sole is at z = 0 m, the terrain under it .* at 1 m"),
    "foot 0.9 m up": (_fig9(plan__walk__step_heights=[0, 0, 0.9, 0.9, 0.9, 0.9]),
                      r"plan step 3 \(left\) lands 0\.9 m above the foot it steps from: must be "
                      r"within \+-0\.5 m"),
    "com height": (_fig9(reference__com_height=1e6),
                   r"reference\.com_height = 1000000\.0 m: must be in \(0, 3\] m"),
    "name with NUL": (_fig9(name="a\x00b"), r"name = 'a\\x00b': must not contain NUL"),
    "name of 300 characters": (_fig9(name="n" * 300), r"name = 'nnn.*: must be a file name of "
                                                      r"1 to 100"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_one_line_naming_the_field(tmp_path, case):
    data, pattern = CASES[case]
    command = "simulate" if case == "feet in the air" else "reference"
    assert re.search(pattern, _error(tmp_path, data, command))


def test_utf8_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + FIG9.encode())
    assert load_simulation_scenario(path, "simulate").name == "fig9_lateral_push"


def test_numbers_in_exponent_form_load(tmp_path):
    # YAML 1.1 reads 1e7 as a string; it is a number here as in Drake's loader
    path = tmp_path / "s.yaml"
    path.write_text(_fig9(mpc__weights={"F": "1e7"}))
    assert load_simulation_scenario(path, "plan").mpc.resolved_weights().F == 1e7


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_checks_the_push_step(tmp_path, command):
    assert "push.step = 9" in _error(tmp_path, _fig9(push__step=9), command)


def test_mpc_reach_is_checked_where_the_mpc_runs(tmp_path):
    small = yaml.safe_load((DIAGRAMS / "small_walk.yaml").read_text())
    small["mpc"] = {"enabled": False}  # the default box reaches beyond the small robot's
    text = yaml.safe_dump(small)
    for command in ("plan", "push-sweep"):
        assert "mpc.reachability.x_min = -0.2: must be >= robot" in _error(tmp_path, text, command)
    path = tmp_path / "s.yaml"
    for command in ("reference", "simulate", "diagram"):
        assert not load_simulation_scenario(path, command).mpc.enabled


def test_a_plan_without_steps_is_rejected_where_steps_are_planned(tmp_path):
    stand = (DIAGRAMS / "stand.yaml").read_text()
    for command in ("reference", "plan"):
        assert "plan: has no steps" in _error(tmp_path, stand, command)
    assert load_simulation_scenario(DIAGRAMS / "stand.yaml", "simulate").name == "stand"


def test_a_missing_solver_package_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setattr(mpc_config, "solver_installed", lambda solver: False)
    for solver, package in (("scip", "pyscipopt"), ("gurobi", "gurobipy")):
        message = _error(tmp_path, _fig9(mpc__solver=solver), "plan")
        assert f"mpc.solver = '{solver}': needs the package {package}, which is not " \
               "installed: pip install drake_dcm[reference]" in message


def test_json_output_is_strict(tmp_path):
    value = {"a": math.nan, "b": [math.inf, np.float64(-math.inf)], "c": np.array([1.0, np.nan]),
             "d": (np.int64(3), 2.5), 4: "key"}
    expected = {"a": None, "b": [None, None], "c": [1.0, None], "d": [3, 2.5], "4": "key"}

    def reject(constant):
        raise ValueError(constant)

    assert json.loads(json_text(value), parse_constant=reject) == expected
    write_json(tmp_path / "x.json", value)
    assert json.loads((tmp_path / "x.json").read_text(), parse_constant=reject) == expected


def test_a_failed_run_leaves_nothing_of_its_own_in_out(tmp_path):
    new = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError), output_guard(new):
        new.mkdir(parents=True)
        (new / "summary.json").write_text("{}")
        raise RuntimeError("failed")
    assert not (tmp_path / "a").exists()
    old = tmp_path / "old"
    (old / "keep").mkdir(parents=True)
    (old / "summary.json").write_text('{"old": 1}')
    (old / "log.npz").write_text("old log")
    with pytest.raises(ConfigError), output_guard(old):
        (old / "log.npz").write_text("half a new log")
        (old / "keep" / "new.png").write_text("new")
        (old / "fresh").mkdir()
        raise ConfigError("failed")
    assert sorted(p.name for p in old.rglob("*")) == ["keep", "summary.json"]
    assert (old / "summary.json").read_text() == '{"old": 1}'


@pytest.mark.parametrize("argv, message", [
    (["plan", "{dir}", "--out", "{out}"], r"is a directory, must be a YAML file"),
    (["simulate", "{bad}", "--out", "{out}"], r"mpc = 5: must be a mapping"),
    (["reference", "{fig9}", "--out", "{file}"], r"--out = .*: is a file, must be a directory"),
    (["reference", "{fig9}", "--out", "{file}/sub"], r"cannot be created: .* is a file"),
    (["reference", "{fig9}", "--out", "o\x00ut"], r"--out = 'o\\x00ut': must not contain NUL"),
    (["push-sweep", "{fig9}", "--forces", "1e9", "--out", "{out}"],
     r"--forces\[0\] = 1000000000\.0 N: must be in \(0, 5000\] N"),
])
def test_cli_errors_are_one_line_with_exit_code_2(tmp_path, capsys, argv, message):
    (tmp_path / "bad.yaml").write_text("mpc: 5\n")
    (tmp_path / "file").write_text("not a directory")
    paths = {"dir": tmp_path, "bad": tmp_path / "bad.yaml", "out": tmp_path / "out",
             "fig9": DIAGRAMS / "fig9_lateral_push.yaml", "file": tmp_path / "file"}
    argv = [a.format(**{k: str(v) for k, v in paths.items()}) for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.search(message, err), err
    assert not (tmp_path / "out").exists()


def test_cli_argument_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["push-sweep", "x.yaml", "--forces", "abc", "--out", "o"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1
    assert err.startswith("drake-dcm push-sweep: error: argument --forces: invalid float value")


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(cases())
def test_mutated_shipped_files_load_or_fail_cleanly(case):
    assert check_case(case) in ("ok", "error")


@pytest.mark.slow
@settings(max_examples=1500, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(cases())
def test_many_mutated_shipped_files_load_or_fail_cleanly(case):
    assert check_case(case, deep=True) in ("ok", "error")


def test_a_shorter_run_from_the_command_line_may_stop_before_the_push():
    fig9 = DIAGRAMS / "fig9_lateral_push.yaml"
    assert load_simulation_scenario(fig9, "simulate",
                                    scenario_text="{run: {duration: 2.0}}").run.duration == 2.0


@pytest.mark.parametrize("text, error", [
    ("{run: {duration: 1000}}", r"fig9_lateral_push\.yaml with --scenario-text: run\.duration = "
     r"1000\.0 s: must be in \[0, 600\] s"),
    ("{run: {durtion: 2}}", r"^--scenario-text: run\.durtion: unknown key"),
    ("{run: {duration: [2]}}", r"^--scenario-text: run\.duration = \[2\]: must be a number"),
    ("{run: {duration: 2}", r"^--scenario-text:1:\d+: YAML syntax error"),
    ("2", r"^--scenario-text = '2': must be a YAML mapping"),
    ("{mpc: {reachability: {y_max: 0.9}}}", r"with --scenario-text: mpc\.reachability\.y_max"),
])
def test_scenario_text_goes_through_the_file_checks(text, error):
    with pytest.raises(ConfigError, match=error):
        load_simulation_scenario(DIAGRAMS / "fig9_lateral_push.yaml", "simulate",
                                 scenario_text=text)


def test_scenario_text_keeps_the_file_values_it_leaves_out():
    fig9 = DIAGRAMS / "fig9_lateral_push.yaml"
    base = load_simulation_scenario(fig9)
    over = load_simulation_scenario(fig9, scenario_text="{mpc: {num_steps: 1}, plant: "
                                    "{multibody: {stiction_tolerance: 0.001}}}")
    assert over.mpc.num_steps == 1 and over.plant.multibody.stiction_tolerance == 0.001
    assert over.mpc.update_period == base.mpc.update_period and over.push == base.push
    assert over.plant.multibody.time_step == base.plant.multibody.time_step
    assert over.plant.multibody.discrete_contact_approximation == "sap"
