"""The `mjland` command: list tasks, evaluate policies, render videos, train.

Bad input (unknown task, policy or kwarg, missing or corrupt file) prints one line on stderr
and exits with status 2, without a traceback; a training run that cannot go on (a Ray worker
died) prints one line and exits with status 1.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import yaml

from mjland import evaluation, policies, render, tasks
from mjland.envs.gymnasium_env import gym_id
from mjland.policies import PolicyError
from mjland.render import RenderBackendError
from mjland.train import run as training
from mjland.train.config import RecipeError, TrainingError

_USAGE_ERROR = 2  # exit status for bad input


class UsageError(Exception):
    """Bad input from the user; reported as one line and exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # One line instead of argparse's usage block.
        raise UsageError(f"{message} (see `{self.prog} --help`)")


def _task_kwargs(pairs: Sequence[str]) -> dict[str, Any]:
    kwargs = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise UsageError(f"--task-kwarg expects KEY=VALUE, got {pair!r}")
        try:
            kwargs[key] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UsageError(f"--task-kwarg {key}: cannot parse value {value!r}") from None
    return kwargs


def _cmd_tasks(args: argparse.Namespace) -> int:
    rows = [("task", "gymnasium id", "baseline", "kwargs")]
    for domain, task in tasks.ALL_TASKS:
        rows.append(
            (
                f"{domain}/{task}",
                gym_id(domain, task),
                tasks.variant(domain, task).baseline.name,
                ", ".join(tasks.task_kwargs(domain, task)),
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        cells = (cell.ljust(width) for cell, width in zip(row, widths, strict=True))
        print("  ".join(cells).rstrip())
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    report = evaluation.evaluate(
        args.task,
        args.policy,
        episodes=args.episodes,
        seed=args.seed,
        task_kwargs=_task_kwargs(args.task_kwarg),
        progress=sys.stderr.isatty() or args.progress,
    )
    print(evaluation.format_table(report))
    if args.out:
        written = evaluation.write_report(report, args.out)
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    domain, name = tasks.split_name(args.task)
    policy = policies.resolve(args.policy, args.task)
    env = tasks.load(domain, name, {**_task_kwargs(args.task_kwarg), "random": args.seed})
    args.camera = args.camera or env.task.video_camera
    if args.camera not in [env.physics.model.camera(i).name for i in range(env.physics.model.ncam)]:
        known = ", ".join(env.physics.model.camera(i).name for i in range(env.physics.model.ncam))
        raise UsageError(f"unknown camera {args.camera!r}; known: {known}")
    every = max(1, round(1.0 / (args.fps * env.control_timestep())))
    fps = 1.0 / (every * env.control_timestep())
    # Tasks with long actions (intercept: 1 s) hand out frames from inside each action.
    within_action: list[Any] = []
    per_frame = max(1, round(1.0 / (args.fps * env.physics.timestep())))
    inside = per_frame * env.physics.timestep() < env.control_timestep()
    if inside:
        fps = 1.0 / (per_frame * env.physics.timestep())
    task_frame = getattr(env.task, "video_frame", None)  # a task's own panels, for --depth
    renderer = render.Renderer(env.physics, args.height, args.width)
    try:

        def frame() -> Any:
            if args.depth and task_frame is not None:
                return task_frame(env.physics, args.height, args.width)
            rgb = renderer.rgb(env.physics, args.camera)
            if not args.depth:
                return rgb
            depth = render.depth_to_rgb(renderer.depth(env.physics, args.camera), far=args.far)
            return render.panel([rgb, depth], ["rgb", f"depth (0-{args.far:g} m)"])

        def frames() -> Any:
            time_step = env.reset()
            policy.reset(env, args.seed)
            if inside:
                env.physics.set_frame_hook(per_frame, lambda: within_action.append(frame()))
                yield frame()
            step = 0
            while not time_step.last():
                if not inside and step % every == 0:
                    yield frame()
                time_step = env.step(policy(time_step.observation))
                yield from within_action
                within_action.clear()
                step += 1
            last = frame()
            for _ in range(round(fps)):  # hold the final frame for a second
                yield last
            if args.still:
                render.write_png(args.still, last)

        path = render.write_video(args.out, frames(), fps)
    finally:
        renderer.close()
    outcome = env.task.outcome(env.physics)
    env.physics.free()
    print(f"wrote {path}  ({outcome['reason']})" + (f", still {args.still}" if args.still else ""))
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    recipe, overrides = args.recipe, list(args.overrides)
    if recipe is not None and "=" in recipe:  # `mjland train --resume RUN key=value`
        recipe, overrides = None, [recipe, *overrides]
    try:
        summary = training.train(recipe, overrides, resume=args.resume, out=args.out)
    except RecipeError as error:
        raise UsageError(str(error)) from None
    except TrainingError as error:
        print(f"mjland: error: {error}", file=sys.stderr)
        return 1
    report = summary["eval"]
    print(
        f"{summary['run_dir']}: {summary['frames']} frames, {summary['frames_per_s']:.0f} "
        f"frames/s, {summary['updates_per_s']:.1f} updates/s; evaluation success "
        f"{report['success_rate']:.0%} over {report['episodes']} episodes"
    )
    print(f"policy: {Path(summary['run_dir']) / 'policy.safetensors'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Returns the parser of the `mjland` command."""
    parser = _Parser(prog="mjland", description="MuJoCo landing and interception tasks.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    commands.add_parser("tasks", help="list every task, its Gymnasium id and baseline")

    def policy_options(sub: argparse.ArgumentParser) -> None:
        sub.add_argument("task", help="DOMAIN/TASK, e.g. ship_landing/vertical")
        sub.add_argument(
            "--policy",
            default="pid",
            help="pid | scripted | random | pretrained | PATH.safetensors | module:callable",
        )
        sub.add_argument("--seed", type=int, default=0, help="episode i uses random = seed + i")
        sub.add_argument(
            "--task-kwarg",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="task keyword argument, value parsed as YAML (repeatable)",
        )

    evaluation = commands.add_parser("eval", help="evaluate a policy over seeded episodes")
    policy_options(evaluation)
    evaluation.add_argument("--episodes", type=int, default=100)
    evaluation.add_argument(
        "--out", type=Path, help="report.json (Markdown and plots beside it) or a folder"
    )
    evaluation.add_argument("--progress", action="store_true", help="progress bar without a tty")

    video = commands.add_parser("render", help="render one episode to an MP4")
    policy_options(video)
    video.add_argument("--out", type=Path, default=Path("renders/episode.mp4"))
    video.add_argument("--camera", help="camera name (default: the task's video camera)")
    video.add_argument("--depth", action="store_true", help="add a depth panel beside the RGB")
    video.add_argument("--far", type=float, default=30.0, help="depth colour scale limit (m)")
    video.add_argument("--width", type=int, default=480)
    video.add_argument("--height", type=int, default=360)
    video.add_argument("--fps", type=float, default=25.0)
    video.add_argument("--still", type=Path, help="also save the final frame as a PNG")

    trainer = commands.add_parser("train", help="train a policy from a recipe (TorchRL)")
    trainer.add_argument("recipe", nargs="?", help="recipe name in train/configs or a YAML path")
    trainer.add_argument(
        "overrides", nargs="*", metavar="KEY=VALUE", help="recipe overrides, e.g. seed=1073741825"
    )
    trainer.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue a run")
    trainer.add_argument("--out", type=Path, metavar="RUN_DIR", help="run folder")
    return parser


_COMMANDS = {"tasks": _cmd_tasks, "eval": _cmd_eval, "render": _cmd_render, "train": _cmd_train}


def _fail(message: str) -> int:
    print(f"mjland: error: {message}", file=sys.stderr)
    return _USAGE_ERROR


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return _COMMANDS[args.command](args)
    except (UsageError, PolicyError, RenderBackendError, FileNotFoundError) as error:
        return _fail(str(error))
    except (ValueError, TypeError) as error:
        # Task factories and configs validate their arguments with these; MJLAND_DEBUG=1 shows
        # the traceback when one comes from a bug instead.
        if os.environ.get("MJLAND_DEBUG"):
            raise
        return _fail(str(error))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # The reader went away (`mjland eval ... | head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
