"""`drake-dcm render` and `simulate --video`: a short real run with a push, replayed offscreen.

The run (0.5 s of a walk, a 60 N lateral push on the torso for 0.2 s from
t = 0.2 s) is simulated once with `simulate --video`; the tests render its log
again at small sizes and look at the pixels.
"""

from __future__ import annotations

import numpy as np
import pytest

from drake_dcm.cli import main
from drake_dcm.robot.config import REPO_ROOT

SCENARIO = """
name: render_test
plan:
  walk: {num_steps: 2, step_length: 0.2, step_width: 0.25, step_duration: 1.5,
         double_support_duration: 0.45}
reference: {com_height: 0.925}
mpc: {enabled: false}
run: {duration: 0.5, figures: false}
push: {force: [0.0, 60.0, 0.0], start_time: 0.2, duration: 0.2, body: torso}
"""
PUSH = (0.2, 0.4)  # s


def egl_renderer(log, width, height):
    """A `RunRenderer`, or a skip when this machine cannot render offscreen with EGL."""
    from drake_dcm.render import RunRenderer

    try:
        renderer = RunRenderer(log, width, height)
        renderer.frame(0.0)
    except RuntimeError as err:
        if any(word in str(err) for word in ("EGL", "OpenGL", "GLX", "display")):
            pytest.skip(f"no offscreen OpenGL (EGL) rendering here: {err}")
        raise
    return renderer


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """(run directory, video path, exit code) of `simulate --video` on the short pushed walk."""
    root = tmp_path_factory.mktemp("render")
    scenario = root / "render_test.yaml"
    scenario.write_text(SCENARIO)
    out, video = root / "run", root / "run.mp4"
    code = main(["simulate", str(scenario), "--out", str(out), "--quiet", "--video", str(video)])
    return out, video, code


@pytest.fixture(scope="module")
def log(run):
    from drake_dcm.render import load_run_log

    return load_run_log(run[0])


def test_log_records_positions_at_the_video_rate(run, log):
    assert run[2] == 0
    t, q = log["q_video_t"], log["q_video"]
    np.testing.assert_allclose(np.diff(t), 1.0 / 30.0, rtol=1e-9)
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.5, abs=1.0 / 30.0)
    assert q.shape == (len(t), 39)  # the humanoid's nq: quaternion, position, 32 joints
    np.testing.assert_allclose(np.linalg.norm(q[:, :4], axis=1), 1.0, atol=1e-5)  # unit quaternion
    assert np.ptp(q[:, 5]) > 1e-3  # the pelvis moved sideways under the push and the sway
    assert str(log["push_body"]) == "torso"


def test_simulate_video_writes_an_mp4(run):
    import imageio.v3 as iio

    _, video, _ = run
    frames = iio.imread(video, plugin="FFMPEG")
    assert frames.shape == (16, 480, 640, 3)  # 0.5 s at 30 fps, both ends, default size
    assert frames.std() > 10  # not blank


def test_frames_show_the_robot_and_the_push_only_while_it_acts(log):
    renderer = egl_renderer(log, 320, 240)
    away = dict(log)  # the same run with the robot 30 m away, the same camera
    away["q_video"] = log["q_video"].copy()
    away["q_video"][:, 4] += 30.0
    empty = egl_renderer(away, 320, 240)
    empty.camera_targets = renderer.camera_targets
    for t in (0.1, 0.3, 0.45):
        frame, background = renderer.frame(t).astype(int), empty.frame(t).astype(int)
        robot = np.abs(frame - background).sum(axis=2) > 30
        assert robot.mean() > 0.03, f"t = {t}: the robot covers {robot.mean():.1%} of the image"
        rows, cols = np.nonzero(robot)  # the camera looks at the pelvis: the robot is central
        assert abs(cols.mean() - 160) < 50 and abs(rows.mean() - 120) < 70
        r, g, b = frame[..., 0], frame[..., 1], frame[..., 2]
        orange = (r > 100) & (g > 0.35 * r) & (g < 0.75 * r) & (b < 0.3 * r)
        red = (r > 100) & (g < 0.3 * r) & (b < 0.3 * r)
        pushed = PUSH[0] <= t < PUSH[1]
        assert (orange.sum() > 20) == pushed, f"t = {t}: {orange.sum()} orange (arrow) pixels"
        assert red.sum() > 10, "the nominal footsteps' red outlines are drawn"
        if t == 0.1:  # a frame 0.15 s long, from 0.1 s, overlaps the push: the arrow shows
            r, g, b = np.moveaxis(renderer.frame(t, span=0.15).astype(int), 2, 0)
            assert ((r > 100) & (g > 0.35 * r) & (g < 0.75 * r) & (b < 0.3 * r)).sum() > 20
        r, g, b = background[..., 0], background[..., 1], background[..., 2]
        blue = (b > 100) & (r < 0.6 * b) & (g < 0.75 * b)
        assert blue.sum() > 10, "the initial feet (under the robot's soles) are footholds"


def test_render_writes_a_gif_at_the_given_rate_and_size(run, tmp_path):
    from PIL import Image

    out = tmp_path / "v.gif"
    assert main(["render", str(run[0]), "--out", str(out), "--fps", "8", "--width", "96",
                 "--height", "64"]) == 0
    with Image.open(out) as gif:
        assert gif.size == (96, 64)
        assert gif.n_frames == 5  # t = 0, 0.125, ..., 0.5 s
        gif.seek(0)
        durations = []
        for k in range(gif.n_frames):
            gif.seek(k)
            durations.append(gif.info["duration"])
    assert sum(durations) == pytest.approx(5 * 125, abs=10)  # ms, mean rate 8 fps


@pytest.mark.parametrize("argv, words", [
    (["--out", "v.avi"], ["--out", ".mp4", ".gif"]),
    (["--out", "v.gif", "--fps", "0"], ["--fps", "[1, 60]"]),
    (["--out", "v.gif", "--width", "95"], ["--width", "even"]),
    (["--out", "v.gif", "--height", "4000"], ["--height", "[64, 1080]"]),
    (["--out", "v.gif", "--speed", "0"], ["--speed", "[0.1, 10]"]),
])
def test_render_options_are_checked(run, tmp_path, capsys, argv, words):
    argv = [a if not a.startswith("v.") else str(tmp_path / a) for a in argv]
    assert main(["render", str(run[0]), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err
    assert not list(tmp_path.iterdir())


def test_render_needs_a_log_and_simulate_checks_video_first(tmp_path, capsys):
    assert main(["render", str(tmp_path), "--out", str(tmp_path / "v.gif")]) == 2
    assert "log.npz" in capsys.readouterr().err
    stand = REPO_ROOT / "diagrams" / "stand.yaml"
    assert main(["simulate", str(stand), "--out", str(tmp_path / "run"),
                 "--video", str(tmp_path / "v.webm")]) == 2
    err = capsys.readouterr().err
    assert "--video" in err and ".mp4" in err
    assert not (tmp_path / "run").exists()  # refused before simulating
