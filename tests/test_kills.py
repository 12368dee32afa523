"""Training killed at any moment resumes with no transition lost or stored twice.

A run is SIGKILLed between the buffer and checkpoint writes, between the checkpoint and the
buffer's rename, and at a random moment; SIGTERMed; then resumed to the end. After each stop
the files on disk must form a matching pair (the buffer holds exactly the frames the
checkpoint counts), and at the end the buffer must hold every frame once.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import torch

from mjland import policies
from mjland.train import checkpoints

TOTAL = 6144  # frames
RECIPE = [
    "rocket_gimbal_ddpg",
    f"collector.total_frames={TOTAL}",
    "collector.frames_per_batch=512",
    "collector.init_random_frames=512",
    "env.num_envs=8",
    "replay_buffer.batch_size=32",
    "optim.updates_per_batch=2",
    "demonstrations.episodes=0",
    "logger.checkpoint_interval=512",
    "logger.tensorboard=false",
    "eval.interval=0",
    "eval.episodes=1",
]

# Runs `mjland train` with a fault: SIGKILL itself right after the n-th buffer write
# (replay.save_buffer) or the n-th checkpoint write.
_FAULTY = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    from mjland import cli, policies
    from mjland.train import replay

    where, n = sys.argv[1], int(sys.argv[2])
    calls = []

    def killed_after(write, counts):
        def wrapper(*args, **kwargs):
            result = write(*args, **kwargs)
            if counts(*args):
                calls.append(args[0])
                if len(calls) == n:
                    os.kill(os.getpid(), signal.SIGKILL)
            return result
        return wrapper

    if where == "buffer":
        replay.save_buffer = killed_after(replay.save_buffer, lambda *args: True)
    else:
        policies.save_checkpoint = killed_after(
            policies.save_checkpoint, lambda path, *rest: Path(path).name == where
        )
    sys.exit(cli.main(sys.argv[3:]))
    """
)


def _start(argv: list[str], cwd: Path, fault: tuple[str, int] | None = None) -> subprocess.Popen:
    if fault is None:
        command = [sys.executable, "-m", "mjland.cli", *argv]
    else:
        command = [sys.executable, "-c", _FAULTY, fault[0], str(fault[1]), *argv]
    return subprocess.Popen(
        command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _on_disk(run: Path) -> tuple[int, int]:
    """Returns (checkpoint frames, transitions in the buffer resume would load), after the
    same settling of an interrupted write that resume does."""
    frames = int(policies.read_metadata(run / "checkpoint.safetensors")["frames"])
    buffer = checkpoints.matching_buffer(run, frames)
    return frames, int(policies.read_metadata(buffer)["length"])


def _wait_for_checkpoint(process: subprocess.Popen, run: Path, after: float) -> None:
    path = run / "checkpoint.safetensors"
    deadline = time.monotonic() + 240
    while not (path.exists() and path.stat().st_mtime > after):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no checkpoint within 240 s"
        time.sleep(0.05)


def test_kills_at_any_moment_lose_and_duplicate_nothing(tmp_path):
    run = tmp_path / "run"
    resume = ["train", "--resume", str(run)]
    stops = []

    # Killed right after the buffer of the third checkpoint, before the checkpoint itself.
    process = _start(
        ["train", *RECIPE, "--out", str(run)], tmp_path, ("buffer.next.safetensors", 3)
    )
    assert process.wait(timeout=300) == -signal.SIGKILL
    stops.append(_on_disk(run))

    # Killed right after a checkpoint, before its buffer is renamed.
    process = _start(resume, tmp_path, ("checkpoint.safetensors", 2))
    assert process.wait(timeout=300) == -signal.SIGKILL
    stops.append(_on_disk(run))

    # Killed at a random moment after the next checkpoint.
    started = time.time()
    process = _start(resume, tmp_path)
    _wait_for_checkpoint(process, run, started)
    time.sleep(random.Random(0).uniform(0.0, 0.25))  # within a batch or two on a fast machine
    process.kill()
    process.wait(timeout=60)
    stops.append(_on_disk(run))

    # SIGTERM: a checkpoint at the frame it stopped, a message, status 128 + 15.
    started = time.time()
    process = _start(resume, tmp_path)
    _wait_for_checkpoint(process, run, started)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 128 + signal.SIGTERM, err
    frames, length = _on_disk(run)
    assert f"stopped by SIGTERM at {frames} frames" in err.strip().splitlines()[-1]
    stops.append((frames, length))

    process = _start(resume, tmp_path)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 0, err

    for frames, length in stops:
        assert length == frames  # the buffer resume loads matches its checkpoint exactly
    assert [frames for frames, _ in stops] == sorted(frames for frames, _ in stops)
    tensors, metadata = policies.load_checkpoint(run / checkpoints.BUFFER)
    assert metadata["frames"] == TOTAL and metadata["length"] == TOTAL
    rows = torch.cat(
        [
            tensors[f"data/{key}"].reshape(TOTAL, -1).double()
            for key in ("rocket", "pad", "action", "next/rocket")
        ],
        dim=1,
    )
    assert torch.unique(rows, dim=0).shape[0] == TOTAL  # every transition once
    leftovers = [p.name for p in run.iterdir() if ".tmp" in p.name or p.name.startswith(".")]
    assert leftovers == [] and not (run / checkpoints.NEXT_BUFFER).exists()
    for log in (run / "logs" / "scalars" / "train").glob("*.csv"):
        steps = [int(line.split(",")[0]) for line in log.read_text().splitlines()]
        assert steps == sorted(set(steps)), log.name  # resumes cut the rows past a checkpoint
    assert os.path.getsize(run / "policy.safetensors") > 0


# Runs `mjland train` SIGTERMing itself as the baseline's demonstrations start: a stop before
# the first collected frame, when the run has no checkpoint yet.
_STOPPED_BEFORE_FRAMES = textwrap.dedent(
    """
    import os, signal, sys, time
    from mjland import cli
    from mjland.train import envs

    def record_baseline(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(10)
        raise SystemExit("SIGTERM did not stop the run")

    envs.record_baseline = record_baseline
    sys.exit(cli.main(sys.argv[1:]))
    """
)


def test_a_stop_before_the_first_frame_says_in_one_line_that_there_is_nothing_to_resume(
    tmp_path,
):
    run = tmp_path / "run"
    argv = ["train", *RECIPE, "demonstrations.episodes=2", "--out", str(run)]
    command = [sys.executable, "-c", _STOPPED_BEFORE_FRAMES, *argv]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    lines = done.stderr.strip().splitlines()
    assert "Traceback" not in done.stderr
    assert lines[-1].startswith("mjland: stopped by SIGTERM before the first collected frame")
    assert f"no checkpoint yet, start it again (--out {run})" in lines[-1]
    assert not (run / "checkpoint.safetensors").exists()
