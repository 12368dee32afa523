"""The mjland command: readable output (bad input: tests/test_reliability.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from mjland import cli


def _run(capsys, *argv):
    status = cli.main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_tasks_kwargs_prints_a_table_per_domain(capsys):
    assert cli.main(["tasks", "--kwargs"]) == 0
    out = capsys.readouterr().out
    for domain in ("ship_landing", "rocket", "intercept"):
        assert f"### {domain}" in out
    assert "| `dynamics` | `'nominal'` |" in out and "| `sensing` | `'ideal'` |" in out


def test_tasks_lists_every_task_with_its_gymnasium_id(capsys):
    import mjland

    status, out, _ = _run(capsys, "tasks")
    assert status == 0
    for domain, task in mjland.ALL_TASKS:
        assert f"{domain}/{task}" in out
    assert "mjland/ShipLandingVertical-v0" in out


def test_eval_prints_success_interval_and_metrics_and_writes_report(capsys, tmp_path):
    out = tmp_path / "report.json"
    status, printed, _ = _run(
        capsys, "eval", "ship_landing/vertical", "--episodes", "3", "--seed", "7", "--out", str(out)
    )
    assert status == 0
    assert "success rate" in printed and "95 % CI" in printed
    assert "time_to_land_s" in printed and "touchdown_vz_rel_mps" in printed
    report = json.loads(out.read_text())
    assert report["episodes"] == 3 and [r["seed"] for r in report["per_episode"]] == [7, 8, 9]
    assert out.with_suffix(".md").is_file() and out.with_suffix(".png").stat().st_size > 1000


_WITHOUT_TORCH = """
import sys
import gymnasium
import mjland
from mjland import cli
for argv in {argvs!r}:
    try:
        status = cli.main(argv)
    except SystemExit as exit:  # argparse's --help
        status = exit.code
    print(argv, status, file=sys.stderr)
env = gymnasium.make("mjland/RocketDiscrete-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("torch", "tensordict", "torchrl"))
print(loaded[:5])
"""


def test_help_tasks_bad_arguments_and_gymnasium_need_no_torch():
    # torch, tensordict and TorchRL take seconds to import: the help, `tasks`, a mistyped
    # option, task or output, and a Gymnasium user's env do without them.
    argvs = [["--help"], ["eval", "--help"], ["train", "--help"], ["tasks"], ["eval", "--bad"]]
    argvs += [["eval", "ship_landing/nope"], ["render", "rocket/gimbal", "--out", "video.txt"]]
    result = subprocess.run(
        [sys.executable, "-c", _WITHOUT_TORCH.format(argvs=argvs)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "[]", result.stdout[-2000:]
    statuses = [line.rsplit(" ", 1)[1] for line in result.stderr.splitlines() if "] " in line]
    assert statuses == ["0", "0", "0", "0", "2", "2", "2"], result.stderr
    # and torch comes when a command that needs it runs
    probe = "import sys, mjland; mjland.evaluate; print('torch' in sys.modules)"
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert loaded.stdout.strip() == "True", loaded.stderr


def test_console_script_reports_bad_input_without_a_traceback():
    result = subprocess.run(
        [sys.executable, "-m", "mjland.cli", "eval", "ship_landing/nope"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "mjland: error: unknown task 'ship_landing/nope'; known: vertical, full, vision"
    ]


def test_render_writes_a_looping_gif(capsys, tmp_path):
    import imageio.v3 as iio

    from mjland import render

    try:
        render.select_backend()
    except render.RenderBackendError as error:
        pytest.skip(f"no GL backend: {error}")
    gif = tmp_path / "episode.gif"
    argv = ["render", "rocket/gimbal", "--policy", "scripted", "--width", "96", "--height", "72"]
    status, printed, _ = _run(capsys, *argv, "--fps", "10", "--out", str(gif))
    assert status == 0 and "landed" in printed
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] > 20 and frames.shape[1:] == (72, 96, 3)
    meta = iio.immeta(gif)
    assert meta["loop"] == 0 and meta["duration"] == 100  # for ever, 10 frames a second
    assert frames[0].std() > 0 and not np.array_equal(frames[0], frames[-1])


def test_render_writes_an_mp4_with_a_depth_panel(capsys, tmp_path):
    import imageio.v2 as imageio

    from mjland import render

    try:
        render.select_backend()
    except render.RenderBackendError as error:
        pytest.skip(f"no GL backend: {error}")
    video, still = tmp_path / "episode.mp4", tmp_path / "last.png"
    argv = ["render", "ship_landing/vertical", "--depth", "--width", "160", "--height", "120"]
    status, printed, _ = _run(capsys, *argv, "--out", str(video), "--still", str(still))
    assert status == 0 and "landed" in printed
    reader = imageio.get_reader(str(video))
    frames = [frame for frame in reader.iter_data()]
    reader.close()
    assert len(frames) > 100
    height, width, _ = frames[0].shape
    assert width > 2 * 160 and height >= 120  # RGB | depth side by side, labels above
    assert imageio.imread(still).shape == frames[0].shape
