"""Exported policies: a network checkpoint as one ONNX or TorchScript file, and back as a policy.

The exported graph is the whole greedy policy, so the file deployed is the file judged:

    observation (batch, D) float32  ->  action (batch, A) float32   (continuous tasks)
                                    ->  action (batch,) int64       (discrete tasks)

`observation` is the task's observation keys side by side in the order of the file's
metadata["observation"], each flattened in C (row-major) order and in the task's own units;
the network's input normalisation, the tanh squashing into the action bounds and, for discrete
tasks, the argmax are inside the graph. The metadata (JSON; ONNX `metadata_props["mjland"]`,
TorchScript's extra file `mjland.json`) records the order, shapes and units of the observation,
the action's kind and bounds, the task, the control step the policy acts at (a policy trained
at a longer step holds each action for that many env steps; `ExportedPolicy` does) and the
source checkpoint's tensor checksum. docs/training/export.md describes the files for their users.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import logging
import os
import warnings
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mjland import tasks
from mjland.policies.checkpoints import PolicyError, read_checksum
from mjland.policies.networks import CheckpointPolicy, NetworkPolicy
from mjland.sim.files import atomic_path

FORMATS = {"onnx": ".onnx", "torchscript": ".pt"}  # format -> file suffix
METADATA_KEY = "mjland"  # ONNX metadata_props key
EXTRA_FILE = "mjland.json"  # TorchScript extra file
FORMAT_VERSION = 1
_OPSET = 18
_EXPORT_HINT = "pip install 'mjland[export]'"


class PolicyGraph(torch.nn.Module):
    """A checkpoint policy's network with its observation flattening and action mapping: one
    flat float32 observation batch in, actions in the task's units out."""

    def __init__(self, policy: CheckpointPolicy) -> None:
        super().__init__()
        self.network = policy.network
        self.shapes = [list(shape) for _, shape, _ in self.network.inputs]
        self.widths = [int(np.prod(shape)) for shape in self.shapes]
        self.discrete = policy.action["kind"] == "discrete"
        if not self.discrete:
            low = torch.tensor(policy.action["low"], dtype=torch.float32)
            high = torch.tensor(policy.action["high"], dtype=torch.float32)
            self.register_buffer("low", low)
            self.register_buffer("half_range", (high - low) / 2.0)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        parts = torch.split(observation, self.widths, dim=-1)
        inputs = [
            part.reshape(part.shape[0], *shape)
            for part, shape in zip(parts, self.shapes, strict=True)
        ]
        values = self.network(*inputs)
        if self.discrete:
            return values.argmax(dim=-1)
        return self.low + (torch.tanh(values) + 1.0) * self.half_range


def metadata(policy: CheckpointPolicy, task: str, source: str | os.PathLike) -> dict[str, Any]:
    """Returns the metadata an exported file carries: observation layout and units, action,
    task, control step and the source checkpoint's tensor checksum."""
    domain, _ = tasks.split_name(task)
    units = tasks.observation_units(domain)
    layout, start = [], 0
    for key, shape, _ in policy.network.inputs:
        size = int(np.prod(shape))
        layout.append(
            {
                "key": key,
                "shape": list(shape),
                "start": start,
                "size": size,
                "unit": units.get(key, ""),
            }
        )
        start += size
    stack = {"frame_stack": policy.frame_stack} if policy.frame_stack > 1 else {}
    action = dict(policy.action)
    if action["kind"] == "discrete":
        action.update(values=int(policy.network.spec["outputs"]), dtype="int64")
    else:
        action.update(size=len(action["low"]), dtype="float32")
    return {
        "format_version": FORMAT_VERSION,
        "task": task,
        "observation": layout,
        "observation_size": start,
        "observation_dtype": "float32",
        "action": action,
        "control_timestep": policy.control_timestep,
        "source": {
            "file": Path(source).name,
            "tensors_sha256": read_checksum(source),
        },
        **stack,
    }


def export(
    source: str | os.PathLike,
    out: str | os.PathLike,
    fmt: str | None = None,
    task: str | None = None,
) -> dict[str, Any]:
    """Writes the policy of a checkpoint file (mjland.policies.checkpoint_path finds it for
    a run folder or a shipped policy) to `out` as ONNX or TorchScript, atomically.

    fmt: "onnx" or "torchscript" (None: from out's suffix, .onnx or .pt). task: checked
    against the checkpoint's (None: the checkpoint's). Returns the metadata written, with the
    file's SHA-256 under "sha256".
    """
    out = Path(out)
    fmt = fmt or next((name for name, suffix in FORMATS.items() if out.suffix == suffix), None)
    if fmt not in FORMATS:
        raise PolicyError(
            f"unknown export format {fmt!r} for {out}; expected onnx (.onnx) or torchscript (.pt)"
        )
    policy = CheckpointPolicy(source, task)
    task = task or policy.metadata.get("task")
    if task is None:
        raise PolicyError(f"{source} names no task: pass --task")
    info = metadata(policy, task, source)
    graph = PolicyGraph(policy).eval()
    # A batch of two: torch.export (and so the ONNX graph) would fix a batch axis of size one.
    example = torch.zeros(2, info["observation_size"])
    payload = (
        _onnx_bytes(graph, example, info)
        if fmt == "onnx"
        else _torchscript_bytes(graph, example, info)
    )
    with atomic_path(out) as temporary:
        Path(temporary).write_bytes(payload)
    return {**info, "format": fmt, "sha256": hashlib.sha256(payload).hexdigest()}


def _onnx_bytes(graph: PolicyGraph, example: torch.Tensor, info: Mapping[str, Any]) -> bytes:
    onnx = _require("onnx")
    _require("onnxscript")  # torch.onnx's exporter writes through it
    buffer = io.BytesIO()
    with _quiet():
        program = torch.onnx.export(
            graph,
            (example,),
            input_names=["observation"],
            output_names=["action"],
            dynamic_shapes=({0: torch.export.Dim("batch")},),
            opset_version=_OPSET,
            dynamo=True,
            verbose=False,
        )
        program.save(buffer)
    model = onnx.load_from_string(buffer.getvalue())
    for node in model.graph.node:  # the exporter's stack traces name this machine's paths
        kept = [p for p in node.metadata_props if p.key != "pkg.torch.onnx.stack_trace"]
        del node.metadata_props[:]
        node.metadata_props.extend(kept)
    model.doc_string = "an mjland policy: metadata_props['mjland'] (JSON) describes its input"
    entry = model.metadata_props.add()
    entry.key, entry.value = METADATA_KEY, json.dumps(info, sort_keys=True)
    return model.SerializeToString()


def _torchscript_bytes(graph: PolicyGraph, example: torch.Tensor, info: Mapping[str, Any]) -> bytes:
    with _quiet(), torch.no_grad():
        traced = torch.jit.trace(graph, (example,), check_trace=False)
        buffer = io.BytesIO()
        torch.jit.save(traced, buffer, _extra_files={EXTRA_FILE: json.dumps(info, sort_keys=True)})
    # The archive again without what names the exporting machine and its source: the
    # *.debug_pkl records (source ranges for error messages, with this machine's paths) and
    # .data/serialization_id (derived from them); torch.jit.load needs neither.
    archive, out = zipfile.ZipFile(buffer), io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as stripped:
        for record in archive.infolist():
            name = record.filename
            if not name.endswith((".debug_pkl", "/.data/serialization_id")):
                stripped.writestr(zipfile.ZipInfo(name), archive.read(record))
    return out.getvalue()


@contextlib.contextmanager
def _quiet() -> Any:
    """Silences the exporters' progress lines, log records and deprecation warnings (torch.jit
    is deprecated in favour of torch.export, whose files TorchScript runtimes cannot load)."""
    loggers = [logging.getLogger(name) for name in ("torch.onnx", "torch.export", "torch._export")]
    levels = [logger.level for logger in loggers]
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        for logger in loggers:
            logger.setLevel(logging.ERROR)
        try:
            yield
        finally:
            for logger, level in zip(loggers, levels, strict=True):
                logger.setLevel(level)


def _require(module: str) -> Any:
    try:
        return __import__(module)
    except ImportError:
        raise PolicyError(f"exported policies need {module}: {_EXPORT_HINT}") from None


class ExportedPolicy(NetworkPolicy):
    """The greedy policy of an exported file (ONNX through onnxruntime, or TorchScript), run
    through the same protocol as its checkpoint: one thread, batch 1, actions held as the
    metadata's control step asks."""

    def __init__(self, path: str | os.PathLike, task: str | None = None) -> None:
        path = Path(path)
        if not path.is_file():
            raise PolicyError(f"exported policy not found: {path}")
        self.format = "onnx" if path.suffix == FORMATS["onnx"] else "torchscript"
        run, info = _load_onnx(path) if self.format == "onnx" else _load_torchscript(path)
        self.metadata = info
        if task is not None and info.get("task") not in (None, task):
            raise PolicyError(f"{path} is for task {info['task']!r}, not {task!r}")
        self._graph = run
        layout = info["observation"]
        super().__init__(
            None,
            [entry["key"] for entry in layout],
            info["action"],
            str(path),
            info.get("control_timestep"),
            info.get("frame_stack", 1),
        )

    def _declared(self) -> tuple[list[tuple[str, list[int]]], int]:
        action = self._action
        outputs = action["values"] if action["kind"] == "discrete" else action["size"]
        return [(entry["key"], entry["shape"]) for entry in self.metadata["observation"]], outputs

    def graph(self, observations: np.ndarray) -> np.ndarray:
        """Runs the exported graph alone on flat float32 observations (batch, D)."""
        return self._graph(observations)

    def flatten(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Returns an observation dict as the graph's input row: (D,) float32, the keys in the
        metadata's order, each flattened row-major."""
        return np.concatenate(
            [np.asarray(observation[key], dtype=np.float32).reshape(-1) for key in self._keys]
        )

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        action = self._graph(self.flatten(observation)[None, :])[0]
        if self._action["kind"] == "discrete":
            return np.array(int(action))
        return action.astype(np.float64)


def _load_onnx(path: Path) -> tuple[Any, dict[str, Any]]:
    runtime = _require("onnxruntime")
    options = runtime.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    options.log_severity_level = 3
    try:
        session = runtime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        info = json.loads(session.get_modelmeta().custom_metadata_map[METADATA_KEY])
    except Exception as error:  # onnxruntime raises its own classes for a bad file
        raise PolicyError(f"corrupt exported policy {path}: {error}") from None
    return (lambda x: session.run(None, {"observation": x})[0]), _checked(info, path)


def _load_torchscript(path: Path) -> tuple[Any, dict[str, Any]]:
    extra = {EXTRA_FILE: ""}
    try:
        with _quiet():
            module = torch.jit.load(str(path), map_location="cpu", _extra_files=extra)
        info = json.loads(extra[EXTRA_FILE])
    except Exception as error:  # torch.jit raises RuntimeError and its own for a bad file
        raise PolicyError(f"corrupt exported policy {path}: {error}") from None
    module.eval()

    def run(x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return module(torch.from_numpy(x)).numpy()

    return run, _checked(info, path)


def _checked(info: Any, path: Path) -> dict[str, Any]:
    if not isinstance(info, dict) or info.get("format_version") != FORMAT_VERSION:
        raise PolicyError(f"{path} is not an mjland policy export (format {FORMAT_VERSION})")
    return info


def file_sha256(path: str | os.PathLike) -> str:
    """Returns the SHA-256 of a file's bytes (the checksum cards record for exports)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


__all__ = [
    "FORMATS",
    "ExportedPolicy",
    "PolicyGraph",
    "export",
    "file_sha256",
    "metadata",
]
