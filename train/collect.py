"""Collectors: TorchRL's Collector in this process, or its RayCollector across processes.

Ray (`collector.backend=ray`, `pip install 'mjland[distributed]'`): with `ray_address` null a
local Ray starts on loopback with `num_workers` CPUs. For a cluster, start it (`ray start
--head` on one machine, `ray start --address HEAD:6379` on the others, mjland installed in
the same environment everywhere) and pass `collector.ray_address=auto` from a cluster
machine (or `HEAD:6379`, or `ray://HEAD:10001` through Ray Client).
"""

from __future__ import annotations

import contextlib
import copy
import threading
from collections.abc import Callable, Iterator
from typing import Any

from tensordict import TensorDict, TensorDictBase
from torchrl.collectors import Collector

from mjland.train.config import RecipeError, Run, TrainingError
from mjland.train.envs import env_factory


def make_collector(
    run: Run, policy: Any, seed: int, total_frames: int
) -> tuple[Any, Callable[[], None]]:
    """Returns (collector, sync): TorchRL's Collector, or its RayCollector (backend ray).

    `sync()`, called after each round of updates, brings the collector's copy of the policy up
    to date (a no-op when the collector acts with the training policy itself). Each Ray
    worker owns one env of `env.num_envs` worlds, worker k's worlds seeded `seed + k *
    num_envs + i`, and acts on the CPU; with ray_address null, Ray starts on this machine
    (loopback only).
    """
    cfg = run.cfg.collector
    frames_per_batch = cfg.frames_per_batch
    # TorchRL collects whole batches, rounding a budget up to them with a warning at every
    # start: ask for the frames it collects anyway.
    total_frames = -(-total_frames // frames_per_batch) * frames_per_batch
    init_random = max(0, cfg.init_random_frames - run.frames)
    if cfg.backend == "local":
        collector = Collector(
            env_factory(run, seed),
            policy,
            frames_per_batch=frames_per_batch,
            total_frames=total_frames,
            init_random_frames=init_random,
            env_device="cpu",
            policy_device=run.device,
            storing_device="cpu",
        )
        return collector, lambda: None
    try:  # Ray is an optional extra, imported only for the ray backend
        import ray  # noqa: F401 - fails here, with the hint below, when Ray is missing
        from torchrl.collectors.distributed import RayCollector
    except ImportError:
        raise RecipeError(
            "collector.backend=ray needs Ray: pip install 'mjland[distributed]'"
        ) from None
    workers = cfg.num_workers
    if workers < 1:
        raise RecipeError(f"collector.num_workers must be >= 1, got {workers}")
    num_envs = run.cfg.env.num_envs
    if cfg.ray_address:
        init = {"address": cfg.ray_address}
    else:
        init = {"num_cpus": workers, "_node_ip_address": "127.0.0.1", "include_dashboard": False}
    init.update({"ignore_reinit_error": True, "log_to_driver": False})
    acting = None if policy is None else copy.deepcopy(policy).cpu()  # None: random actions
    collector = RayCollector(
        [env_factory(run, seed + k * num_envs) for k in range(workers)],
        acting,
        collector_class=Collector,
        collector_kwargs={"device": "cpu", "storing_device": "cpu"},
        frames_per_batch=frames_per_batch,
        total_frames=total_frames,
        init_random_frames=init_random,
        sync=False,
        update_after_each_batch=True,  # each worker gets `acting`'s weights with every batch
        ray_init_config=init,
        remote_configs={"num_cpus": 1, "memory": 512 * 1024**2},
    )
    if acting is None:
        return collector, lambda: None
    collector.update_policy_weights_(acting)
    source, target = TensorDict.from_module(policy).data, TensorDict.from_module(acting).data

    def sync() -> None:
        target.update_(source.to("cpu"))

    return collector, sync


def batches(collector: Any, timeout_s: float) -> Iterator[TensorDictBase]:
    """Yields a collector's batches; a dead or silent Ray worker becomes a TrainingError.

    A Ray worker that dies fails the next batch (so does any error collecting from the
    workers); one that stops answering for `timeout_s` is killed by a watchdog, which fails it
    the same way: training stops with a clear message instead of hanging.
    """
    ray_backend = hasattr(collector, "remote_collectors")
    iterator = iter(collector)
    stalled = threading.Event()

    def stall() -> None:
        import ray  # the ray backend is running: Ray is installed

        stalled.set()
        for actor in list(collector.remote_collectors):
            ray.kill(actor)

    while True:
        watchdog = threading.Timer(timeout_s, stall) if ray_backend else None
        if watchdog is not None:
            watchdog.daemon = True
            watchdog.start()
        try:
            batch = next(iterator)
        except StopIteration:
            return
        except Exception as error:
            # A dead worker shows as a RayError, or as an error of the weight transfer to
            # the workers (a gloo RuntimeError, when the kill lands during a transfer).
            if not ray_backend:
                raise
            if stalled.is_set():
                why = f"no batch arrived for {timeout_s:g} s (collector.timeout_s)"
            elif _is_ray_error(error):
                why = f"a worker died ({type(error).__name__})"
            else:
                why = f"a worker failed ({type(error).__name__}: {_first_line(error)})"
            raise TrainingError(
                f"Ray collection failed: {why}; training stopped. The last checkpoint can be "
                "continued with --resume."
            ) from None
        finally:
            if watchdog is not None:
                watchdog.cancel()
        yield batch


def _is_ray_error(error: BaseException) -> bool:
    import ray.exceptions  # the ray backend is running: Ray is installed

    return isinstance(error, ray.exceptions.RayError)


def _first_line(error: BaseException, limit: int = 160) -> str:
    line = (str(error).strip().splitlines() or [""])[0]
    return line if len(line) <= limit else line[: limit - 3] + "..."


def shutdown(collector: Any) -> None:
    """Stops a collector (and Ray's workers), quietly."""
    with contextlib.suppress(Exception):  # a dead worker cannot be stopped twice
        collector.shutdown()
