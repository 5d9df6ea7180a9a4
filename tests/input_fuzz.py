"""Mutated copies of the shipped scenarios and robot files, and what loading them must give.

A case is a scenario (and maybe a robot file) mutated the way a user gets
input wrong: values of the wrong type or shape, deleted and unknown keys,
huge, NaN and negative numbers, strings for lists, broken YAML syntax, other
encodings, bad robot paths. `check_case` loads it for a command in process
(`load_simulation_scenario(path, command)`, the check every command runs
first) and returns "error" for a clean one-line `ConfigError` that names the
file, or "ok" for a normal load; anything else fails.

Run at scale: `python tests/input_fuzz.py 3000 [--deep] [--seed=N]` (prints the counts;
without a seed the cases are those of a derandomized run).
"""

from __future__ import annotations

import copy
import math
import re
import sys
import tempfile
from pathlib import Path

import yaml
from hypothesis import strategies as st

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((REPO / "diagrams").glob("*.yaml"))
ROBOTS = sorted((REPO / "models").glob("*.yaml"))
#: the scenario that uses each robot file (it must fit the robot)
ROBOT_SCENARIO = {"humanoid.yaml": "fig9_lateral_push.yaml",
                  "small_humanoid.yaml": "small_walk.yaml"}
COMMANDS = ("reference", "plan", "simulate", "diagram", "push-sweep")
WORK = Path(tempfile.mkdtemp(prefix="drake_dcm_fuzz_"))

HUGE_TEXT = "x" * 100_000
REPLACEMENTS = [
    None, True, False, "abc", "123", "", "1.5", 0, -1, 7, 0.5, -0.5, 1e300, -1e300, 10**400,
    math.nan, math.inf, -math.inf, 1e-9, 1e6, [], [1, 2, 3], ["a"], [[1]], {}, {"a": 1},
    {"x_min": 1}, HUGE_TEXT, "models/humanoid.yaml", "2024-01-01",
]
UNKNOWN_KEYS = ["_x", "bogus", "Name", 1, 2.5, True, None, "x" * 300]


def _paths(node: object, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys and indices) in a parsed document."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _get(node: object, path: tuple) -> object:
    for k in path:
        node = node[k]
    return node


def _scale(value: object, factor: float) -> object:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value
    return value * factor


def _full_scenario(path: Path) -> dict:
    """The scenario with every default spelled out (so every field can be mutated)."""
    from pydrake.common.yaml import yaml_dump_typed

    from drake_dcm.scenario import load_simulation_scenario

    data = yaml.safe_load(yaml_dump_typed(load_simulation_scenario(path)))
    return data


_FULL: dict[str, dict] = {}


@st.composite
def documents(draw) -> tuple[str, dict | list | None, str | None]:
    """(scenario file name, parsed document, name of a robot file it uses or None)."""
    if draw(st.integers(0, 4)) == 0:
        robot = draw(st.sampled_from(ROBOTS))
        doc = yaml.safe_load(robot.read_text())
        return ROBOT_SCENARIO[robot.name], doc, robot.name
    path = draw(st.sampled_from(SCENARIOS))
    if draw(st.booleans()):
        if path.name not in _FULL:
            _FULL[path.name] = _full_scenario(path)
        doc = yaml.safe_load(yaml.safe_dump(_FULL[path.name]))
    else:
        doc = yaml.safe_load(path.read_text())
    return path.name, doc, None


def _replacement(draw) -> object:
    """A value from REPLACEMENTS, copied (a later mutation may change it in place)."""
    return copy.deepcopy(draw(st.sampled_from(REPLACEMENTS)))


def mutate_data(draw, doc: object) -> tuple[object, str]:
    """One data-level mutation of `doc` (in place where possible); returns (doc, what)."""
    paths = _paths(doc)
    path = draw(st.sampled_from(paths))
    kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "insert", "wrap",
                                 "scale", "nest", "stringify"]))
    if not path:
        return (_replacement(draw) if kind == "replace" else doc), f"root {kind}"
    parent, key = _get(doc, path[:-1]), path[-1]
    old = parent[key]
    if kind == "replace":
        parent[key] = _replacement(draw)
    elif kind == "delete":
        del parent[key]
    elif kind == "insert":
        target = old if isinstance(old, dict) else parent if isinstance(parent, dict) else None
        if target is not None:
            target[draw(st.sampled_from(UNKNOWN_KEYS))] = _replacement(draw)
    elif kind == "wrap":
        parent[key] = draw(st.sampled_from([[old], {"value": old}, [old, copy.deepcopy(old)]]))
    elif kind == "scale":
        parent[key] = _scale(old, draw(st.sampled_from([-1.0, 0.0, 1e-9, 0.5, 0.9, 1.1, 2.0,
                                                        1e3, 1e6, 1e300])))
    elif kind == "nest":
        value = old
        for _ in range(draw(st.sampled_from([5, 60]))):
            value = [value]
        parent[key] = value
    elif kind == "stringify":
        parent[key] = str(old) if not isinstance(old, str) else list(old)
    return doc, f"{kind} {'.'.join(map(str, path))}"


TEXT_MUTATIONS = [
    "tab", "unclosed", "tag", "nul", "complex_key", "duplicate", "utf16", "bom", "latin1",
    "png", "truncate", "empty", "comment_only", "two_documents", "huge_int", "deep",
    "delete_char", "anchor_key",
]


def mutate_text(draw, text: str) -> tuple[bytes, str]:
    """One text- or byte-level mutation; returns (file bytes, what)."""
    kind = draw(st.sampled_from(TEXT_MUTATIONS))
    lines = text.splitlines(keepends=True) or ["\n"]
    i = draw(st.integers(0, len(lines) - 1))
    if kind == "tab":
        lines[i] = "\t" + lines[i]
    elif kind == "unclosed":
        lines[i] = lines[i].rstrip("\n") + " [1, 2\n"
    elif kind == "tag":
        lines[i] = re.sub(r": ", ": !foo ", lines[i], count=1)
    elif kind == "nul":
        lines[i] = lines[i][:1] + "\x00" + lines[i][1:]
    elif kind == "complex_key":
        lines.append("? [a, b]\n: 1\n")
    elif kind == "duplicate":
        lines.append(lines[i] if not lines[i].startswith(" ") else "name: twice\n")
    elif kind == "utf16":
        return "".join(lines).encode("utf-16"), kind
    elif kind == "bom":
        return b"\xef\xbb\xbf" + "".join(lines).encode(), kind
    elif kind == "latin1":
        return ("# caf\xe9\n" + "".join(lines)).encode("latin-1"), kind
    elif kind == "png":
        return (REPO / "diagrams" / "figures" / "fig9_dcm.png").read_bytes()[:4096], kind
    elif kind == "truncate":
        n = draw(st.integers(0, max(len(text) - 1, 0)))
        return text[:n].encode(), kind
    elif kind == "empty":
        return b"", kind
    elif kind == "comment_only":
        return b"# nothing here\n", kind
    elif kind == "two_documents":
        lines.append("---\nname: second\n")
    elif kind == "huge_int":
        lines.append("run: {duration: 1" + "0" * 5000 + "}\n")
    elif kind == "deep":
        lines.append("push: " + "[" * 3000 + "]" * 3000 + "\n")
    elif kind == "delete_char":
        if lines[i]:
            j = draw(st.integers(0, len(lines[i]) - 1))
            lines[i] = lines[i][:j] + lines[i][j + 1:]
    elif kind == "anchor_key":
        lines.insert(0, "_defaults: &d {num_steps: 2}\n")
    return "".join(lines).encode(), kind


ROBOT_PATHS = [5, True, None, "x" * 5000, "a/" * 600, "diagrams/fig9_lateral_push.yaml",
               "diagrams/figures/fig9_dcm.png", "models", "models/nonexistent.yaml", "",
               "models/humanoid.sdf", "nul\x00byte.yaml", [1], {"model_path": 3}]


@st.composite
def cases(draw) -> dict:
    """A mutated scenario (and robot file), and the command to load it for."""
    name, doc, robot_name = draw(documents())
    command = draw(st.sampled_from(COMMANDS))
    how = draw(st.sampled_from(["data", "data", "data", "text", "robot_path", "data_twice"]))
    what = []
    if how in ("data", "data_twice", "text"):
        for _ in range(2 if how == "data_twice" else 1):
            if how != "text":
                doc, w = mutate_data(draw, doc)
                what.append(w)
    if robot_name is not None:  # the robot file is the mutated one
        robot_text = yaml.safe_dump(doc, allow_unicode=True)
        robot_bytes = robot_text.encode()
        if how == "text":
            robot_bytes, w = mutate_text(draw, robot_text)
            what.append(w)
        robot_file = WORK / f"robot_{robot_name}"
        robot_file.write_bytes(robot_bytes)
        scenario = yaml.safe_load((REPO / "diagrams" / name).read_text())
        scenario["robot"] = str(robot_file)
        data = yaml.safe_dump(scenario).encode()
    else:
        if how == "robot_path" and isinstance(doc, dict):
            doc["robot"] = copy.deepcopy(draw(st.sampled_from(ROBOT_PATHS)))
            what.append(f"robot = {str(doc['robot'])[:20]!r}")
        text = yaml.safe_dump(doc, allow_unicode=True)
        data = text.encode()
        if how == "text":
            data, w = mutate_text(draw, text)
            what.append(w)
    return {"scenario": name, "robot": robot_name, "command": command, "data": data,
            "what": "; ".join(what)}


MAX_MESSAGE = 2000


def check_case(case: dict, deep: bool = False) -> str:
    """Load the case for its command: "ok", or "error" for a clean ConfigError; raise
    AssertionError for an unclean error (or let an unexpected exception through).

    With `deep`, a case that loads also does what its command does before writing anything:
    `reference` plans the reference, `plan` solves the MPC once, `diagram` builds the
    diagram (`simulate` and `push-sweep` are not run: a simulation takes seconds)."""
    from drake_dcm.diagram import build_diagram
    from drake_dcm.mpc.planning import plan_from_rest
    from drake_dcm.reference import plan_reference
    from drake_dcm.scenario import load_simulation_scenario
    from drake_dcm.validation import ConfigError

    path = WORK / case["scenario"]
    path.write_bytes(case["data"])
    try:
        scenario = load_simulation_scenario(path, case["command"])
        if deep and case["command"] == "reference":
            plan_reference(scenario.plan.build(), scenario.reference)
        elif deep and case["command"] == "plan":
            plan_from_rest(scenario.plan.build(), scenario.reference, scenario.mpc)
        elif deep and case["command"] == "diagram":
            build_diagram(scenario)
    except ConfigError as err:
        message = str(err)
        assert "\n" not in message, f"{case['what']}: multi-line error {message!r}"
        assert len(message) <= MAX_MESSAGE, f"{case['what']}: {len(message)}-character error"
        assert message.startswith(str(path)), f"{case['what']}: error without file: {message}"
        assert re.search(r":\d+(:\d+)?: |: [\w.\[\]\-' ]+", message[len(str(path)):]), \
            f"{case['what']}: error names no field or line: {message}"
        assert HUGE_TEXT[:200] not in message, f"{case['what']}: echoes a long value"
        return "error"
    return "ok"


def main(n: int, deep: bool = False, seed: int | None = None) -> None:
    """Run `n` cases and print the counts of clean errors, normal loads and anything else."""
    from collections import Counter

    import hypothesis
    from hypothesis import HealthCheck, given, settings

    counts, failures = Counter(), []

    @settings(max_examples=n, deadline=None, database=None, derandomize=seed is None,
              suppress_health_check=list(HealthCheck))
    @given(cases())
    def run(case):
        try:
            counts[check_case(case, deep)] += 1
        except Exception as err:  # counted and reported
            counts["other"] += 1
            failures.append(f"{case['what']} ({case['scenario']}, {case['command']}): "
                            f"{type(err).__name__}: {str(err)[:300]}")

    if seed is not None:
        run = hypothesis.seed(seed)(run)
    run()
    print(dict(counts), f"total {sum(counts.values())}")
    for f in failures[:50]:
        print(" ", f)


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    seeds = [int(a.removeprefix("--seed=")) for a in sys.argv if a.startswith("--seed=")]
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1000, deep="--deep" in sys.argv,
         seed=seeds[0] if seeds else None)
