"""Training throughput: frames/s and updates/s of each recipe's loop, and Ray collection.

    python benchmarks/train_speed.py [--batches 6] [--recipes rocket_discrete_dqn ...] [--no-ray]
        [--threads 1 0]

Each recipe trains for a few collected batches with its own settings (worlds, frames per
batch, updates per batch, network), after one batch of warm-up; the rates cover collection
and updates together, as a run sees them, once per `--threads` value (the recipes' `threads`:
1 by default; 0 is torch's default, one per core), with each one's ratio to the first. Ray:
frames/s of collection alone on intercept/depth with 1 and 2 local workers (loopback), beside
the same collection in one process. Numbers depend on the machine and its load; nothing is
asserted.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mjland.train import collect, dqn, loop, run

_COMMON = ["eval.episodes=1", "eval.interval=0", "replay_buffer.size=20000"]
_DQFD = ["dqfd.demo_episodes=1", "dqfd.pretrain_updates=10"]


def recipe_rates(recipe: str, batches: int, folder: Path, threads: int) -> dict[str, float]:
    """Returns the frames/s and updates/s of a short run of a recipe."""
    _, cfg = run.load_recipe(recipe)
    per_batch = cfg.collector.frames_per_batch
    overrides = [
        f"threads={threads}",
        *_COMMON,
        f"collector.total_frames={per_batch * (batches + 1)}",
        f"collector.init_random_frames={per_batch}",
        f"logger.checkpoint_interval={per_batch * (batches + 2)}",
        f"replay_buffer.batch_size={min(cfg.replay_buffer.batch_size, per_batch)}",
    ]
    if cfg.algorithm == "dqn" and cfg.dqfd.enabled:
        overrides += _DQFD
    summary = run.train(recipe, overrides, out=folder / f"{recipe}-threads{threads}")
    return {
        "frames_per_s": summary["frames_per_s"],
        "updates_per_s": summary["updates_per_s"],
        "updates_per_batch": cfg.optim.updates_per_batch,
        "frames_per_batch": per_batch,
    }


def collection_rate(workers: int, batches: int, folder: Path) -> float:
    """Returns frames/s of collecting intercept/depth (workers 0: in this process)."""
    import ray  # an optional extra: only the Ray rows need it

    backend = ["collector.backend=ray", f"collector.num_workers={workers}"] if workers else []
    overrides = ["collector.frames_per_batch=32", "env.num_envs=2", *backend]
    started_run = run.start_run("intercept_depth_dqn", overrides, out=folder / f"ray{workers}")
    policy = dqn.Learner(started_run).policy
    total = 32 * (batches + 1)
    seed = started_run.cfg.seed
    collector, _ = collect.make_collector(started_run, policy, seed, total_frames=total)
    iterator = collect.batches(collector, 300.0)
    next(iterator)  # workers started and warm
    started, frames = time.perf_counter(), 0
    for batch in iterator:
        frames += batch.numel()
    elapsed = time.perf_counter() - started
    collect.shutdown(collector)
    if workers and ray.is_initialized():
        ray.shutdown()
    return frames / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=6, help="timed batches per recipe")
    parser.add_argument("--recipes", nargs="*", default=run.recipe_names())
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray collection rows")
    parser.add_argument("--threads", type=int, nargs="+", default=[1], help="torch threads")
    args = parser.parse_args()
    loop.quiet_torchrl()
    with tempfile.TemporaryDirectory() as folder:
        rows = [
            (name, threads, recipe_rates(name, args.batches, Path(folder), threads))
            for name in args.recipes
            for threads in args.threads
        ]
        print(
            f"{'recipe':32} {'threads':>7} {'frames/s':>9} {'updates/s':>10} {'ratio':>6}  "
            "(frames, updates per batch)"
        )
        first: dict[str, float] = {}
        for name, threads, rates in rows:
            base = first.setdefault(name, rates["frames_per_s"])
            print(
                f"{name:32} {threads:7d} {rates['frames_per_s']:9.0f} "
                f"{rates['updates_per_s']:10.1f} {rates['frames_per_s'] / base:6.2f}  "
                f"({rates['frames_per_batch']}, {rates['updates_per_batch']})"
            )
        if args.no_ray:
            return
        try:
            import ray  # noqa: F401 - an optional extra, only probed here
        except ImportError:
            print("ray not installed (pip install 'mjland[distributed]'): no Ray rows")
            return
        local = collection_rate(0, args.batches, Path(folder))
        print("\nintercept/depth collection, 2 worlds per collector, frames/s:")
        print(f"  one process    {local:7.1f}  (1.00x)")
        for workers in (1, 2):
            rate = collection_rate(workers, args.batches, Path(folder))
            label = f"ray {workers} worker" + ("s" if workers > 1 else " ")
            print(f"  {label} {rate:7.1f}  ({rate / local:.2f}x)")


if __name__ == "__main__":
    main()
