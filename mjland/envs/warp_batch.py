"""MuJoCo Warp behind the part of mujoco.batch.Batch that mjland.envs.worlds.WorldBatch uses.

`WarpBatch(model, nsim, device)` holds N worlds in one mujoco_warp Model / Data pair and
offers what the batched env calls on a `mujoco.batch.Batch`: `bind(name)` (per-world state
and sensor arrays), `expand(name)` (per-world model fields, such as `opt.wind`), `warning`,
`status`, `step(ids, nstep, stage)` (dm_control's legacy stepping, step2 then step1, so that
sensors describe the new state), `reset(ids, stage)`, `forward(ids)`, `get_model(i)` and
`get_data(i)`. The task logic (a domain's `Worlds`) runs unchanged on top.

Warp's arrays are float32, so a world here follows the C engine's (float64) within float32
rounding, not bit for bit: tests/test_warp.py states the tolerance. Where Warp differs from
mujoco.batch:

- `step(ids)` with a subset steps every world, then puts back the state of the others and
  recomputes their position and velocity stages from it (Warp steps all its worlds at once);
  `forward(ids)` likewise keeps the others' sensors.
- `opt.disableflags` is one value for every world in Warp: `expand` gives per-world flags, and
  `forward(ids)` applies those of the worlds it computes for that call.
- MuJoCo's instability warnings do not exist in Warp: a world whose position, velocity or
  acceleration is no longer finite counts one mjWARN_BADQACC, which the task logic reads as a
  diverged world, as it does MuJoCo's.
- On the CPU device the host arrays are the device arrays (no copies); on a GPU every `bind`
  and `expand` array is a host mirror copied to the device before each call and back after
  it, which is the host-device traffic the numpy task logic costs there.

Needs the `gpu` extra (`pip install 'mjland[gpu]'`: mujoco-warp and warp-lang).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mjland.tasks.options import TaskError

_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
# The Data fields a subset step puts back for the worlds it left out.
_KEPT = (
    "qpos",
    "qvel",
    "act",
    "ctrl",
    "mocap_pos",
    "mocap_quat",
    "time",
    "qacc_warmstart",
    "sensordata",
)
_MIN_CONTACTS = 64  # contacts allocated per world at least (the model's nconmax when larger)


def import_warp() -> tuple[Any, Any]:
    """Returns (warp, mujoco_warp), or raises TaskError naming the extra that provides them."""
    try:  # the optional `gpu` extra
        import mujoco_warp  # MuJoCo Warp
        import warp  # NVIDIA Warp, which MuJoCo Warp runs on
    except ImportError as error:
        raise TaskError(
            "backend='warp' needs MuJoCo Warp: pip install 'mjland[gpu]' "
            f"(mujoco-warp and warp-lang; {error})"
        ) from None
    warp.config.quiet = True
    return warp, mujoco_warp


def put_worlds(model: mujoco.MjModel, nworld: int, device: Any) -> tuple[Any, Any]:
    """Returns Warp's (Model, Data) of `nworld` worlds of `model` at its forwarded default
    state, on `device`."""
    wp, mjw = import_warp()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with wp.ScopedDevice(device):
        contacts = max(model.nconmax, _MIN_CONTACTS)
        return mjw.put_model(model), mjw.put_data(model, data, nworld=nworld, nconmax=contacts)


class WarpBatch:
    """N worlds of one model in MuJoCo Warp, with mujoco.batch.Batch's calls (module docs)."""

    def __init__(self, model: mujoco.MjModel, nsim: int, device: str = "cpu") -> None:
        wp, mjw = import_warp()
        self._wp, self._mjw = wp, mjw
        self.nsim = int(nsim)
        self.device = wp.get_device(device)
        self._mjm = model
        self._model, self._data = put_worlds(model, self.nsim, self.device)
        # name: (device array, its host array in the device's shape, the (N, ...) view given out)
        self._host: dict[str, tuple[Any, np.ndarray, np.ndarray]] = {}
        self._model_fields: dict[str, tuple[Any, np.ndarray, np.ndarray]] = {}
        self._disable = np.full(self.nsim, int(model.opt.disableflags), dtype=np.int64)
        warnings = int(mujoco.mjtWarning.mjNWARNING)  # MjData.warning's length
        self.warning = np.zeros((self.nsim, warnings, 2), np.int64)
        self.status = np.zeros(self.nsim, dtype=np.int64)
        self._ncon = np.zeros(self.nsim, dtype=np.int64)
        # sensordata columns of the acceleration-stage sensors (touch, accelerometer, forces):
        # Warp's step1 zeroes all of sensordata, where MuJoCo's writes only the position and
        # velocity sensors, so step2's readings of these are carried across it.
        stage = mujoco.mjtStage.mjSTAGE_ACC
        self._acc_columns = np.concatenate(
            [
                np.arange(model.sensor_adr[i], model.sensor_adr[i] + model.sensor_dim[i])
                for i in range(model.nsensor)
                if model.sensor_needstage[i] == stage
            ]
            or [np.zeros(0, dtype=int)]
        )
        # Geoms welded to the world: Warp poses them once, in put_data, where MuJoCo poses them
        # in every mj_kinematics; a task that moves static bodies per episode (intercept's
        # arena) needs them posed again after its reset (forward does it).
        body = model.geom_bodyid
        welded = (model.body_weldid[body] == 0) & (model.body_mocapid[model.body_rootid[body]] < 0)
        self._static_geoms = np.flatnonzero(welded & (body > 0))

    # -- Arrays. ---------------------------------------------------------------------------

    def _on_host(self, array: Any) -> np.ndarray:
        """Returns a device array on the host: the device's memory on the CPU device, else a
        copy."""
        return array.numpy() if self.device.is_cpu else array.numpy().copy()

    def _write(self, array: Any, index: Any, values: np.ndarray) -> None:
        """Writes `values` into `array[index]` through the host (sent back off the CPU)."""
        host = self._on_host(array)
        host[index] = values
        if not self.device.is_cpu:
            array.assign(host)

    def _mirror(self, array: Any) -> tuple[Any, np.ndarray, np.ndarray]:
        """Returns (device array, host array, its (N, ...) view): on the CPU device the host
        array is the device's memory; elsewhere a copy that _push and _pull keep in step."""
        host = self._on_host(array)
        view = host.reshape(self.nsim, -1) if host.ndim == 1 else host
        return array, host, view

    def bind(self, name: str) -> np.ndarray:
        """Returns the (N, ...) host array of a Data field (`ncon`: contacts per world)."""
        if name == "ncon":
            return self._ncon
        if name not in self._host:
            array, host, view = self._mirror(getattr(self._data, name))
            self._host[name] = (array, host, host if name == "time" else view)
        return self._host[name][2]

    def expand(self, name: str) -> np.ndarray:
        """Returns a model field with one value per world (N, ...), written in place.

        `opt.disableflags` is kept per world here and applied by `forward` (module docs).
        """
        if name == "opt.disableflags":
            return self._disable
        if name not in self._model_fields:
            owner = self._model.opt if name.startswith("opt.") else self._model
            field = name.removeprefix("opt.")
            array = getattr(owner, field)
            values = array.numpy()
            if values.shape[0] != self.nsim:
                values = np.repeat(values[:1], self.nsim, axis=0)
                with self._wp.ScopedDevice(self.device):
                    array = self._wp.array(values, dtype=array.dtype)
                setattr(owner, field, array)
            self._model_fields[name] = self._mirror(array)
        return self._model_fields[name][2]

    def _push(self) -> None:
        if self.device.is_cpu:
            return
        for array, host, _ in (*self._host.values(), *self._model_fields.values()):
            array.assign(host)

    def _pull(self) -> None:
        if not self.device.is_cpu:
            for array, host, _ in self._host.values():
                host[...] = array.numpy()
        self._count_contacts()

    def _count_contacts(self) -> None:
        count = int(self._data.nacon.numpy()[0])
        worlds = self._data.contact.worldid.numpy()[:count]
        self._ncon[:] = np.bincount(worlds, minlength=self.nsim)[: self.nsim]

    def _check_finite(self) -> None:
        state = [getattr(self._data, name).numpy() for name in ("qpos", "qvel", "qacc")]
        finite = np.logical_and.reduce([np.isfinite(s).all(axis=1) for s in state])
        self.warning[~finite, _BADQACC, 1] += 1

    # -- Stepping. --------------------------------------------------------------------------

    def _keep(self, ids: np.ndarray | None, names: tuple[str, ...]) -> dict | None:
        """Returns the listed fields of the worlds not in `ids` (None: nothing to keep)."""
        if ids is None:
            return None
        others = np.setdiff1d(np.arange(self.nsim), ids)
        if not others.size:
            return None
        return {"others": others, **{n: self.bind(n)[others].copy() for n in names}}

    def _restore(self, kept: dict | None) -> None:
        if kept is None:
            return
        others = kept.pop("others")
        for name, values in kept.items():
            self.bind(name)[others] = values
        if not self.device.is_cpu:
            self._push()

    def step(self, ids: Any = None, nstep: int = 1, stage: Any = None) -> None:
        """Advances the worlds `ids` (None: all) nstep physics steps, legacy stepping."""
        ids = None if ids is None else np.asarray(ids)
        kept = self._keep(ids, _KEPT)
        self._push()
        with self._wp.ScopedDevice(self.device):
            for _ in range(nstep):
                self._mjw.step2(self._model, self._data)
                self._step1()
        self._pull()
        if kept is not None:
            self._restore(kept)
            with self._wp.ScopedDevice(self.device):
                self._step1()  # the left-out worlds' poses, contacts and sensors, from their state
            self._pull()
        self._check_finite()

    def reset(self, ids: Any = None, stage: Any = None) -> None:
        """Resets the worlds `ids` to the model's defaults; computes nothing (stage NONE)."""
        mask = np.zeros(self.nsim, dtype=bool)
        mask[np.arange(self.nsim) if ids is None else np.asarray(ids)] = True
        self._push()
        with self._wp.ScopedDevice(self.device):
            self._mjw.reset_data(self._model, self._data, reset=self._wp.array(mask, dtype=bool))
        self._pull()
        self.warning[mask] = 0

    def forward(self, ids: Any = None) -> None:
        """Runs mj_forward for the worlds `ids` with their disable flags, then step1 with the
        model's own (as the single world's first step starts), keeping the others' sensors."""
        ids = np.arange(self.nsim) if ids is None else np.asarray(ids)
        kept = self._keep(ids, ("sensordata",))
        options = self._model.opt
        flags = int(options.disableflags)
        options.disableflags = int(self._disable[ids[0]]) if ids.size else flags
        self._push()
        with self._wp.ScopedDevice(self.device):
            self._mjw.forward(self._model, self._data)
            options.disableflags = flags
            self._step1()
        self._pose_static_geoms(ids)
        self._pull()
        self._check_finite()
        self._restore(kept)

    def _pose_static_geoms(self, ids: np.ndarray) -> None:
        """Poses the static geoms of worlds `ids` from their bodies' poses (as mj_kinematics
        does), when the task has made body poses per-world fields."""
        geoms = self._static_geoms
        if not geoms.size or not {"body_pos", "body_quat"} & set(self._model_fields):
            return
        body = self._mjm.geom_bodyid[geoms]
        data = self._data
        xpos, xquat = data.xpos.numpy()[ids][:, body], data.xquat.numpy()[ids][:, body]
        geom_pos, geom_quat = self._mjm.geom_pos[geoms], self._mjm.geom_quat[geoms]
        positions = np.empty((len(ids), len(geoms), 3))
        matrices = np.empty((len(ids), len(geoms), 9))
        offset, quat = np.empty(3), np.empty(4)
        for i in range(len(ids)):
            for j in range(len(geoms)):
                body_quat = xquat[i, j].astype(float)
                mujoco.mju_rotVecQuat(offset, geom_pos[j], body_quat)
                positions[i, j] = xpos[i, j] + offset
                mujoco.mju_mulQuat(quat, body_quat, geom_quat[j])
                mujoco.mju_quat2Mat(matrices[i, j], quat)
        rows = np.ix_(ids, geoms)
        self._write(data.geom_xpos, rows, positions)
        self._write(data.geom_xmat, rows, matrices.reshape(len(ids), len(geoms), 3, 3))

    def _step1(self) -> None:
        """Warp's step1, keeping the acceleration-stage sensors that it zeroes (see __init__)."""
        columns = self._acc_columns
        if not columns.size:
            self._mjw.step1(self._model, self._data)
            return
        readings = self._data.sensordata.numpy()[:, columns].copy()
        self._mjw.step1(self._model, self._data)
        self._write(self._data.sensordata, (slice(None), columns), readings)

    # -- One world on the host (renders, rays). ---------------------------------------------

    def get_model(self, index: int, out: mujoco.MjModel | None = None) -> mujoco.MjModel:
        """Returns the host model with world `index`'s per-world fields."""
        model = out if out is not None else mujoco.MjModel.__copy__(self._mjm)
        for name, (_, _, values) in self._model_fields.items():
            owner = model.opt if name.startswith("opt.") else model
            getattr(owner, name.removeprefix("opt."))[...] = values[index]
        return model

    def get_data(self, index: int, out: mujoco.MjData | None = None) -> mujoco.MjData:
        """Returns world `index`'s state as host MjData (forwarded, for renders and rays)."""
        data = out if out is not None else mujoco.MjData(self._mjm)
        self._mjw.get_data_into(data, self._mjm, self._data, world_id=int(index))
        return data
