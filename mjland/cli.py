"""The `mjland` command: list tasks, evaluate policies, render videos, train, export.

Every argument is checked before any work starts. Bad input (unknown task, policy or kwarg, a
value out of range, a missing or corrupt file, an output path of the wrong kind) prints one
line on stderr and exits with status 2, without a traceback. A run that cannot go on (a file
that cannot be written, a Ray worker that died, an exception raised by the user's own policy
code) prints one line and exits with status 1. MJLAND_DEBUG=1 shows the traceback instead.

The parser, `mjland tasks` and the checks of the arguments need no torch: each command imports
the torch-side layers (evaluation, policies, train: about 5 s of torch, tensordict and TorchRL
imports) when it runs, so `mjland --help` and a mistyped option answer at once.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

import yaml

from mjland import render, tasks
from mjland.envs.gymnasium_env import gym_id
from mjland.render import RenderBackendError
from mjland.sim.files import WriteError

_USAGE_ERROR = 2  # exit status for bad input
_RUN_ERROR = 1  # exit status for a run that could not go on
_REGRESSION = 3  # exit status of `suite --compare` when a cell's intervals no longer overlap
# The errors a command reports in one line, with the modules that define them. Those of the
# torch-side layers are looked up only in the modules a command has loaded (`_loaded`): a
# class whose module never loaded cannot have been raised, and looking it up loads nothing.
_BAD_INPUT = (FileNotFoundError, RenderBackendError, tasks.TaskError)
_BAD_INPUT_LOADED = (
    ("mjland.evaluation.protocol", "EvaluationError"),
    ("mjland.policies.checkpoints", "PolicyError"),
    ("mjland.train.config", "RecipeError"),
)
_RUN_FAILED = (WriteError,)
_RUN_FAILED_LOADED = (
    ("mjland.policies", "PolicyCodeError"),
    ("mjland.train.config", "TrainingError"),
)
_STOPPED_LOADED = (("mjland.train.loop", "Stopped"),)  # training checkpointed, then stopped
_EPILOG = """\
exit status: 0 done, 1 the run could not go on (a write failed, a Ray worker died, the
policy's own code raised), 2 bad input (one line on stderr, no traceback), 3 `suite
--compare` flagged a cell whose interval no longer overlaps the old one, 130 / 143 training
stopped by Ctrl-C / SIGTERM after writing a checkpoint (continue it with --resume).
MJLAND_DEBUG=1 shows the full traceback of any error.
A module:callable policy imports MODULE, running its code, with the current folder on the
import path."""


class UsageError(Exception):
    """Bad input from the user; reported as one line and exit status 2."""


def _loaded(classes: Sequence[tuple[str, str]]) -> tuple[type[BaseException], ...]:
    """Returns the classes (module, class name) whose modules have been imported."""
    return tuple(getattr(sys.modules[m], name) for m, name in classes if m in sys.modules)


class _Choices:
    """An argument's choices, read from a torch-side module when argparse first checks or
    shows them (that command's parsing or help), not whenever the parser is built. Its
    argument needs a metavar: argparse formats one from the choices when it is added."""

    def __init__(self, names: Callable[[], Iterable[str]]) -> None:
        self._names = names
        self._read: list[str] | None = None

    def _list(self) -> list[str]:
        if self._read is None:
            self._read = sorted(self._names())
        return self._read

    def __iter__(self) -> Iterator[str]:
        return iter(self._list())

    def __contains__(self, value: object) -> bool:
        return value in self._list()


def _papers() -> Iterable[str]:
    from mjland.evaluation import reproduce  # torch-side: loaded on use (module docstring)

    return reproduce.PAPERS


def _export_formats() -> Iterable[str]:
    from mjland.policies import export  # torch-side: loaded on use (module docstring)

    return export.FORMATS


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
            parsed = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UsageError(f"--task-kwarg {key}: cannot parse value {value!r}") from None
        kwargs[key] = _number(parsed)
    return kwargs


def _number(value: Any) -> Any:
    """YAML 1.1 reads 1e9 and 1e-4 (no dot) as strings; they are numbers to a user."""
    if isinstance(value, str):
        try:
            return float(value) if value.strip().lower() not in ("nan", "inf", "-inf") else value
        except ValueError:
            return value
    return value


def _output(path: Path, option: str, suffixes: Sequence[str]) -> Path:
    """Checks an output path before any work: its suffix, and that it can be written."""
    if path.suffix.lower() not in suffixes:
        kinds = " or ".join(s if s else "a folder" for s in suffixes)
        raise UsageError(f"{option} {path}: expected {kinds}")
    if path.suffix and path.is_dir():
        raise UsageError(f"{option} {path} is a folder, not a file")
    if not path.suffix and path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path} is an existing file, not a folder")
    folder = path.parent if path.suffix else path
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        raise UsageError(f"{option} {path}: {existing} is a file, not a folder")
    try:  # os.access says yes to root everywhere, /proc included: try a file
        tempfile.TemporaryFile(dir=existing).close()
    except OSError as error:
        raise UsageError(
            f"{option} {path}: cannot write in {existing} ({error.strerror})"
        ) from None
    return path


def _positive(value: float, option: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} must be a positive finite number, got {value:g}")
    return value


def _cmd_tasks(args: argparse.Namespace) -> int:
    if args.kwargs:
        print("\n\n".join(f"### {d}\n\n{tasks.kwarg_table(d)}" for d in tasks.DOMAINS))
        return 0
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
    tasks.split_name(args.task)  # a mistyped task or output answers before torch loads
    if args.out:
        _output(args.out, "--out", (".json", ""))
    from mjland import evaluation  # torch-side: loaded when the command runs (module docstring)

    evaluation.check_arguments(args.episodes, args.seed)
    report = evaluation.evaluate_fastest(  # networks and random: many worlds, same episodes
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


def _names(value: str | None) -> list[str] | None:
    """Returns a comma-separated option's names (None when the option was not given)."""
    if value is None:
        return None
    names = [name.strip() for name in value.split(",") if name.strip()]
    if not names:
        raise UsageError(f"expected comma-separated names, got {value!r}")
    return names


def _cmd_suite(args: argparse.Namespace) -> int:
    from mjland import evaluation  # torch-side: loaded when the command runs (module docstring)
    from mjland.evaluation import suite  # (the same)

    args.seed = suite.CARD_SEED if args.seed is None else args.seed
    old = suite.load_suite(args.compare) if args.compare else None
    if args.results:
        if not args.compare:
            raise UsageError("--results reads a finished suite to compare: give --compare too")
        results = suite.load_suite(args.results)
    else:
        evaluation.check_arguments(args.episodes, args.seed)
        _output(args.out, "--out", ("",))
        cells = suite.plan(_names(args.tasks), _names(args.policies), _names(args.conditions))
        previous = None
        if args.update:  # refused before any work when there is nothing to update
            previous = suite.load_suite(Path(args.out) / "suite.json")
            suite.check_update(previous, args.episodes, args.seed)
        print(f"{len(cells)} cells x {args.episodes} episodes", file=sys.stderr)

        def report(record: dict[str, Any]) -> None:
            rate = suite.format_percent(record["success_rate"], record["success_ci95"])
            print(
                f"  {record['task']} {record['policy']} {record['condition']}: {rate} "
                f"({record['episodes_per_s']:.1f} episodes/s, {record['runner']})",
                file=sys.stderr,
            )

        results = suite.run_suite(
            cells, args.episodes, args.seed, args.progress, report, workers=args.workers
        )
        if previous is not None:
            results = suite.merge(previous, results)
        print(suite.format_suite(results))
        written = suite.write_suite(results, args.out)
        print("wrote " + ", ".join(str(p) for p in written))
    if old is None:
        return 0
    comparison = suite.compare(old, results)
    print(suite.format_comparison(comparison))
    return _REGRESSION if comparison["flagged"] else 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    if args.train and args.quick:
        raise UsageError("--train and --quick are two budgets: give one")
    mode = "train" if args.train else "quick" if args.quick else "committed"
    from mjland.evaluation import reproduce  # torch-side: loaded when the command runs
    from mjland.train import run as training  # (the module docstring says why)

    out = _output(args.out or Path("results") / "reproduce" / args.paper, "--out", ("",))
    report = reproduce.reproduce(
        args.paper,
        out,
        mode,
        trainer=training.train_in,
        curves=args.curves,
        episodes=args.episodes,
        progress=args.progress,
    )
    print(reproduce.format_report(report))
    print(f"wrote {out / 'report.md'}, {out / 'report.json'} and {len(report['figures'])} figures")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    domain, name = tasks.split_name(args.task)
    _output(args.out, "--out", (".mp4", ".gif"))
    if args.still:
        _output(args.still, "--still", (".png",))
    for option in ("fps", "far"):
        _positive(getattr(args, option), f"--{option}")
    for option in ("width", "height"):
        if not 16 <= getattr(args, option) <= 4096:
            raise UsageError(f"--{option} must be within [16, 4096], got {getattr(args, option)}")
    from mjland import evaluation, policies  # torch-side: loaded after the arguments' checks

    evaluation.check_arguments(1, args.seed)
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
    final: list[Any] = []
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
            final.append(frame())
            for _ in range(round(fps)):  # hold the final frame for a second
                yield final[0]

        path = render.write_video(args.out, frames(), fps)
        outcome = env.task.outcome(env.physics)
    finally:
        renderer.close()
        env.close()
    if args.still:  # after the video, which a failure here leaves in place
        render.write_png(args.still, final[0])
    print(f"wrote {path}  ({outcome['reason']})" + (f", still {args.still}" if args.still else ""))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from mjland import policies  # torch-side: loaded when the command runs (module docstring)

    _output(args.out, "--out", (policies.export.FORMATS[args.format],))
    if args.task is not None:
        tasks.split_name(args.task)
    source = policies.checkpoint_path(args.policy, args.task)
    info = policies.export.export(source, args.out, args.format, args.task)
    hold = info["control_timestep"]
    print(
        f"wrote {args.out} ({args.format}, {info['task']}: observation {info['observation_size']} "
        f"float32 -> action {_action_text(info['action'])}"
        + (f", acts every {hold:g} s" if hold else "")
        + f"), sha256 {info['sha256']}"
    )
    return 0


def _action_text(action: dict[str, Any]) -> str:
    if action["kind"] == "discrete":
        return f"one of {action['values']} (int64)"
    return f"{action['size']} float32"


def _cmd_train(args: argparse.Namespace) -> int:
    recipe, overrides = args.recipe, list(args.overrides)
    if recipe is not None and "=" in recipe:  # `mjland train --resume RUN key=value`
        recipe, overrides = None, [recipe, *overrides]
    if args.resume is not None and args.out is not None:
        raise UsageError("--out cannot be used with --resume: a run resumes in its own folder")
    if args.out is not None:
        _output(args.out, "--out", ("",))
    if args.init_from is not None:
        if args.resume is not None:
            raise UsageError("--init-from starts a new run; a resumed run keeps its own networks")
        overrides.append(f"init_from={json.dumps(str(args.init_from))}")
    from mjland.train import run as training  # torch-side: loaded when the command runs

    summary = training.train(recipe, overrides, resume=args.resume, out=args.out)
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
    parser = _Parser(
        prog="mjland",
        description="MuJoCo landing and interception tasks.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    listing = commands.add_parser("tasks", help="list every task, its Gymnasium id and baseline")
    listing.add_argument(
        "--kwargs", action="store_true", help="print each domain's task kwargs as Markdown tables"
    )

    def policy_options(sub: argparse.ArgumentParser) -> None:
        sub.add_argument("task", help="DOMAIN/TASK, e.g. ship_landing/vertical")
        sub.add_argument(
            "--policy",
            default="pid",
            help="pid | scripted | random | pretrained | PATH.safetensors | PATH.onnx | "
            "PATH.pt | module:callable",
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

    table = commands.add_parser(
        "suite",
        help="every task x policy x condition: suite.json, suite.md and plots",
        description="Evaluates every task with the random policy, its baseline and its shipped "
        "policy under each named condition its domain declares, on the same seeded episodes.",
    )
    table.add_argument("--tasks", help="comma-separated tasks or domains (default: all)")
    table.add_argument(
        "--policies", help="comma-separated of random, baseline, pretrained (default: all)"
    )
    table.add_argument("--conditions", help="comma-separated condition names (default: all)")
    table.add_argument("--episodes", type=int, default=100, help="episodes per cell")
    table.add_argument(
        "--seed",
        type=int,
        help="episode i uses random = seed + i (default: the seed of the shipped cards)",
    )
    table.add_argument("--out", type=Path, default=Path("suite"), help="output folder")
    table.add_argument(
        "--compare", type=Path, metavar="OLD.json", help="also list what changed since OLD.json"
    )
    table.add_argument(
        "--results", type=Path, metavar="NEW.json", help="compare this suite.json, not a new run"
    )
    table.add_argument(
        "--update",
        action="store_true",
        help="rerun the selected cells into the suite already in --out, keeping the others",
    )
    table.add_argument("--progress", action="store_true", help="progress bars per cell")
    table.add_argument("--workers", type=int, default=1, help="processes evaluating cells at once")

    paper = commands.add_parser(
        "reproduce",
        help="a seed paper's tables and figures on mjland, beside its numbers",
        description="Regenerates a seed paper's tables and figures into a report folder "
        "(report.md, report.json, PNGs), each published number beside mjland's. By default "
        "from the shipped policies and committed training logs (minutes).",
    )
    paper.add_argument("paper", metavar="PAPER", choices=_Choices(_papers), help="%(choices)s")
    paper.add_argument("--out", type=Path, help="report folder (default results/reproduce/PAPER)")
    paper.add_argument(
        "--train", action="store_true", help="rerun every training with its recipe's budget"
    )
    paper.add_argument(
        "--quick", action="store_true", help="train each run on a tiny budget (smoke check)"
    )
    paper.add_argument(
        "--curves", type=Path, help="learning-curve CSVs: read, or written when training"
    )
    paper.add_argument("--episodes", type=int, help="episodes per evaluation (default 100)")
    paper.add_argument("--progress", action="store_true", help="progress bars")

    video = commands.add_parser("render", help="render one episode to an MP4 (or a looping GIF)")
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
    trainer.add_argument(
        "--init-from",
        metavar="RUN_OR_POLICY",
        help="start the networks from a run, a checkpoint or policy file, or 'pretrained' "
        "(fresh optimiser, exploration and buffer)",
    )
    exporter = commands.add_parser(
        "export",
        help="write a network policy as ONNX or TorchScript",
        description="Writes a policy network as one ONNX or TorchScript file: a flat float32 "
        "observation in, the action in the task's units out (normalisation, action scaling "
        "and the argmax inside), with the observation's order and units in its metadata. "
        "`mjland eval TASK --policy FILE` evaluates the file.",
    )
    exporter.add_argument(
        "policy",
        help="a checkpoint (*.safetensors), a run folder, or pretrained / pretrained:robust "
        "with --task",
    )
    exporter.add_argument(
        "--format",
        required=True,
        metavar="FORMAT",
        choices=_Choices(_export_formats),
        help="%(choices)s",
    )
    exporter.add_argument("--out", type=Path, required=True, help="FILE.onnx or FILE.pt")
    exporter.add_argument("--task", help="DOMAIN/TASK (needed for pretrained)")
    return parser


_COMMANDS = {
    "tasks": _cmd_tasks,
    "eval": _cmd_eval,
    "suite": _cmd_suite,
    "reproduce": _cmd_reproduce,
    "render": _cmd_render,
    "train": _cmd_train,
    "export": _cmd_export,
}


def _fail(message: str, status: int) -> int:
    print(f"mjland: error: {message}", file=sys.stderr)
    return status


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    """Parses argv; `train` takes its KEY=VALUE overrides before or after its options."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and args.command == "train" and all("=" in e and not e.startswith("-") for e in extra):
        args.overrides = [*args.overrides, *extra]
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
    try:
        args = _parse(argv)
        return _COMMANDS[args.command](args)
    except KeyboardInterrupt as stop:
        if isinstance(stop, _loaded(_STOPPED_LOADED)):  # training checkpointed, then stopped
            print(f"mjland: {stop}", file=sys.stderr)
            return 128 + stop.signal
        return 128 + signal.SIGINT
    except BrokenPipeError:
        # The reader went away (`mjland eval ... | head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except UsageError as error:
        return _fail(str(error), _USAGE_ERROR)
    except Exception as error:
        if os.environ.get("MJLAND_DEBUG"):
            raise
        if isinstance(error, _BAD_INPUT + _loaded(_BAD_INPUT_LOADED)):
            return _fail(str(error), _USAGE_ERROR)
        if isinstance(error, _RUN_FAILED + _loaded(_RUN_FAILED_LOADED)):
            return _fail(str(error), _RUN_ERROR)
        kind = type(error).__name__
        return _fail(
            f"internal error, {kind}: {error} (MJLAND_DEBUG=1 shows the traceback; "
            "please report it)",
            _RUN_ERROR,
        )


if __name__ == "__main__":
    sys.exit(main())
