"""Headless rendering: GL backend selection, cameras (RGB, depth, segmentation), overlays, video."""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import functools
import importlib
import importlib.util
import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

__all__ = [
    "Box",
    "DetectorNoise",
    "RenderBackendError",
    "Renderer",
    "box_outline",
    "camera_pose",
    "dartboard_mask",
    "depth_to_rgb",
    "detection_box",
    "draw_detection",
    "geofence_grid",
    "look_at",
    "paint",
    "panel",
    "project_points",
    "resize_nearest",
    "select_backend",
    "write_png",
    "write_video",
]

# MUJOCO_GL values this module knows how to run; glfw needs a display and is never auto-selected.
_VALID_BACKENDS = ("egl", "osmesa", "glfw")
# Headless backends in order of preference: EGL is faster and uses a GPU when one is present.
_AUTO_ORDER = ("egl", "osmesa")
# mujoco picks its GLContext class from one of these modules; used to check which one it bound.
_CONTEXT_MODULES = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw"}
_INSTALL_HINT = (
    "install a headless OpenGL backend: "
    "`apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri` (EGL) or "
    "`apt-get install libosmesa6` (OSMesa), or set MUJOCO_GL=glfw on a machine with a display"
)

# EGL constants (Khronos eglext.h / egl.h).
_EGL_PLATFORM_DEVICE_EXT = 0x313F
_EGL_NONE = 0x3038
_EGL_RED_SIZE = 0x3024
_EGL_GREEN_SIZE = 0x3023
_EGL_BLUE_SIZE = 0x3022
_EGL_DEPTH_SIZE = 0x3025
_EGL_SURFACE_TYPE = 0x3033
_EGL_PBUFFER_BIT = 0x0001
_EGL_RENDERABLE_TYPE = 0x3040
_EGL_OPENGL_BIT = 0x0008
_EGL_MAX_DEVICES = 16
# OSMesa constants (GL/osmesa.h).
_OSMESA_RGBA = 0x1908

# Separator between panel tiles (pixels) and its colour.
_PANEL_SEPARATOR_PX = 2
_PANEL_SEPARATOR_RGB = (255, 255, 255)
# Height of the label strip drawn above each tile (pixels) and its font size (points at 100 dpi).
_LABEL_STRIP_PX = 16
_LABEL_FONT_PT = 8.5

# Inferno (matplotlib, CC0) sampled at 9 evenly spaced points; depth_to_rgb interpolates it.
_INFERNO_ANCHORS = np.array(
    [
        [0.001, 0.000, 0.014],
        [0.129, 0.047, 0.291],
        [0.342, 0.062, 0.429],
        [0.541, 0.135, 0.415],
        [0.736, 0.216, 0.330],
        [0.894, 0.353, 0.194],
        [0.978, 0.558, 0.035],
        [0.975, 0.798, 0.206],
        [0.988, 0.998, 0.645],
    ]
)


class RenderBackendError(RuntimeError):
    """No usable OpenGL backend for offscreen rendering."""


# ---------------------------------------------------------------------------------------------
# Backend selection


def _load_library(names: Sequence[str]) -> ctypes.CDLL | None:
    for name in names:
        try:
            return ctypes.CDLL(name)
        except OSError:
            continue
    return None


def _probe_egl() -> str | None:
    """Returns None when an EGL device display initializes, else why it did not."""
    egl = _load_library(("libEGL.so.1", "libEGL.so"))
    if egl is None:
        return "libEGL.so.1 not found"
    # PyOpenGL's EGL platform also loads desktop GL (libglvnd's libOpenGL, or libGL).
    if _load_library(("libOpenGL.so.0", "libGL.so.1")) is None:
        return "libOpenGL.so.0 / libGL.so.1 not found"
    get_proc = egl.eglGetProcAddress
    get_proc.restype = ctypes.c_void_p
    get_proc.argtypes = [ctypes.c_char_p]
    query_devices_ptr = get_proc(b"eglQueryDevicesEXT")
    platform_display_ptr = get_proc(b"eglGetPlatformDisplayEXT")
    if not query_devices_ptr or not platform_display_ptr:
        return "EGL lacks EGL_EXT_device_enumeration / EGL_EXT_platform_device"
    query_devices = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_devices_ptr)
    platform_display = ctypes.CFUNCTYPE(
        ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p
    )(platform_display_ptr)
    egl.eglInitialize.restype = ctypes.c_uint
    egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    egl.eglChooseConfig.restype = ctypes.c_uint
    egl.eglChooseConfig.argtypes = [
        ctypes.c_void_p,
        ctypes.POINTER(ctypes.c_int),
        ctypes.POINTER(ctypes.c_void_p),
        ctypes.c_int,
        ctypes.POINTER(ctypes.c_int),
    ]

    devices = (ctypes.c_void_p * _EGL_MAX_DEVICES)()
    count = ctypes.c_int(0)
    if not query_devices(_EGL_MAX_DEVICES, devices, ctypes.byref(count)) or count.value == 0:
        return "no EGL devices (is libegl-mesa0 or a GPU driver's EGL vendor library installed?)"
    # The same framebuffer mujoco.egl asks for, so success here means mujoco's context will work.
    attributes = (ctypes.c_int * 13)(
        _EGL_RED_SIZE,
        8,
        _EGL_GREEN_SIZE,
        8,
        _EGL_BLUE_SIZE,
        8,
        _EGL_DEPTH_SIZE,
        24,
        _EGL_SURFACE_TYPE,
        _EGL_PBUFFER_BIT,
        _EGL_RENDERABLE_TYPE,
        _EGL_OPENGL_BIT,
        _EGL_NONE,
    )
    for index in range(count.value):
        display = platform_display(_EGL_PLATFORM_DEVICE_EXT, devices[index], None)
        if not display or not egl.eglInitialize(display, None, None):
            continue
        config = ctypes.c_void_p()
        num_configs = ctypes.c_int(0)
        ok = egl.eglChooseConfig(
            display, attributes, ctypes.byref(config), 1, ctypes.byref(num_configs)
        )
        # The display is left initialized on purpose: eglTerminate would also tear down a display
        # another library in this process may already be rendering on, and mujoco reuses it.
        if ok and num_configs.value > 0:
            return None
    return (
        f"none of {count.value} EGL device(s) could initialize a display with an OpenGL "
        "pbuffer config (is libgl1-mesa-dri installed?)"
    )


def _probe_osmesa() -> str | None:
    """Returns None when an OSMesa context can be created, else why it could not."""
    osmesa = _load_library(("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"))
    if osmesa is None:
        return "libOSMesa.so.8 not found"
    osmesa.OSMesaCreateContextExt.restype = ctypes.c_void_p
    osmesa.OSMesaCreateContextExt.argtypes = [
        ctypes.c_uint,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_void_p,
    ]
    osmesa.OSMesaDestroyContext.restype = None
    osmesa.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
    context = osmesa.OSMesaCreateContextExt(_OSMESA_RGBA, 24, 8, 0, None)
    if not context:
        return "OSMesaCreateContextExt failed"
    osmesa.OSMesaDestroyContext(context)
    return None


_PROBES: dict[str, Callable[[], str | None]] = {"egl": _probe_egl, "osmesa": _probe_osmesa}
# Probe outcomes per backend (None = works, else the reason); probes run once per process.
_probe_results: dict[str, str | None] = {}


def _load_triton_llvm_first() -> None:
    """Loads triton's LLVM before Mesa's, when triton is installed.

    Mesa's llvmpipe (behind EGL and OSMesa on a CPU) and triton (imported by torch's compiler
    stack, e.g. through tensordict) each carry an LLVM; loading triton's after Mesa's crashes
    the process with a segmentation fault (torch 2.14.1, Mesa 22.3), the other order works.
    """
    if "triton" in sys.modules or importlib.util.find_spec("triton") is None:
        return
    with contextlib.suppress(ImportError):
        importlib.import_module("triton._C.libtriton")


def _probe(backend: str) -> str | None:
    if backend not in _probe_results:
        _load_triton_llvm_first()
        try:
            _probe_results[backend] = _PROBES[backend]()
        except (OSError, AttributeError, ctypes.ArgumentError) as error:
            # A library without the expected symbols counts as "not usable", never as a crash.
            _probe_results[backend] = f"{type(error).__name__}: {error}"
    return _probe_results[backend]


def _check_pyopengl_platform(backend: str) -> None:
    """Sets PYOPENGL_PLATFORM for EGL/OSMesa, refusing a conflicting preset value."""
    if backend == "glfw":
        return
    preset = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if preset and preset != backend:
        raise RenderBackendError(
            f"MUJOCO_GL={backend} needs PYOPENGL_PLATFORM={backend} (or unset), "
            f"but PYOPENGL_PLATFORM={preset!r}; unset one of them or make them agree"
        )
    os.environ["PYOPENGL_PLATFORM"] = backend


# MUJOCO_GL as preselect_backend() set it (None when the user set it, or nobody did).
_preselected: str | None = None


def preselect_backend() -> None:
    """Sets MUJOCO_GL, when unset, to the first headless backend whose library loads.

    Creates no GL context (so it is cheap and loads no driver): it exists so that dm_control and
    mujoco, which bind a backend when imported, bind a headless one. `select_backend()` later
    probes it for real and may still fall back to OSMesa.
    """
    global _preselected
    # dm_control initializes an EGL display when imported with MUJOCO_GL=egl, loading Mesa.
    _load_triton_llvm_first()
    if os.environ.get("MUJOCO_GL"):
        return
    for backend, names in (("egl", ("libEGL.so.1",)), ("osmesa", ("libOSMesa.so.8",))):
        if _load_library(names) is not None:
            os.environ["MUJOCO_GL"] = _preselected = backend
            return


def select_backend() -> str:
    """Returns the OpenGL backend for offscreen rendering, setting MUJOCO_GL if it was unset.

    A preset MUJOCO_GL (egl, osmesa or glfw) is respected: it is validated, and egl/osmesa are
    checked to work. Otherwise EGL is probed, then OSMesa, and the first that works is written
    to MUJOCO_GL and PYOPENGL_PLATFORM. Probes load the GL libraries with ctypes and create a
    display (EGL) or a context (OSMesa) in-process; they run once per process, so repeated calls
    are cheap. `Renderer` calls this in its constructor, so users rarely need to.

    Raises:
        RenderBackendError: MUJOCO_GL holds an unknown value, the preset backend does not work,
            or no headless backend works; the message names the Debian packages to install.
    """
    preset = os.environ.get("MUJOCO_GL", "").strip().lower()
    if preset and preset == _preselected:
        preset = ""  # mjland's own guess, not the user's choice: probe as if unset
    if preset:
        if preset not in _VALID_BACKENDS:
            raise RenderBackendError(
                f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not supported; "
                f"expected one of {', '.join(_VALID_BACKENDS)} (or unset to auto-select)"
            )
        if preset in _PROBES:
            reason = _probe(preset)
            if reason is not None:
                raise RenderBackendError(
                    f"MUJOCO_GL={preset} does not work: {reason}; {_INSTALL_HINT}"
                )
        _check_pyopengl_platform(preset)
        os.environ["MUJOCO_GL"] = preset
        return preset

    pyopengl = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    candidates = [name for name in _AUTO_ORDER if pyopengl in ("", name)]
    if not candidates:
        raise RenderBackendError(
            f"PYOPENGL_PLATFORM={pyopengl!r} rules out both headless backends (egl, osmesa); "
            "unset it, or set MUJOCO_GL=glfw to render through a display"
        )
    reasons = []
    for backend in candidates:
        reason = _probe(backend)
        if reason is None:
            os.environ["MUJOCO_GL"] = backend
            _check_pyopengl_platform(backend)
            return backend
        reasons.append(f"{backend}: {reason}")
    raise RenderBackendError(
        f"no offscreen OpenGL backend works ({'; '.join(reasons)}); {_INSTALL_HINT}"
    )


def _bind_mujoco_context(backend: str) -> None:
    """Makes mujoco.Renderer create its GL context through `backend`.

    mujoco chooses its GLContext class when `import mujoco` runs, from MUJOCO_GL at that moment
    (usually before select_backend had a chance to set it, in which case it falls back to glfw).
    mujoco.Renderer looks the class up on that module at construction time, so re-running the
    module's selection with the decided MUJOCO_GL is enough.
    """
    gl_context = importlib.import_module("mujoco.rendering.classic.gl_context")
    expected = _CONTEXT_MODULES[backend]
    if getattr(getattr(gl_context, "GLContext", None), "__module__", None) == expected:
        return
    importlib.reload(gl_context)
    if getattr(getattr(gl_context, "GLContext", None), "__module__", None) != expected:
        cause = getattr(gl_context, "_import_error", None)
        raise RenderBackendError(
            f"mujoco could not load its {backend} GL context ({cause}); if OpenGL (PyOpenGL) was "
            "imported earlier with another platform, set MUJOCO_GL before importing mujoco, "
            f"dm_control or OpenGL; otherwise {_INSTALL_HINT}"
        )


# ---------------------------------------------------------------------------------------------
# Cameras


def _model_of(model: Any) -> mujoco.MjModel:
    # dm_control's Physics wraps the raw structs; `.model.ptr` is the mujoco.MjModel.
    ptr = getattr(getattr(model, "model", None), "ptr", None)
    model = ptr if ptr is not None else model
    if not isinstance(model, mujoco.MjModel):
        raise TypeError(f"expected a mujoco.MjModel or dm_control Physics, got {type(model)}")
    return model


def _data_of(data: Any) -> mujoco.MjData:
    ptr = getattr(getattr(data, "data", None), "ptr", None)
    data = ptr if ptr is not None else data
    if not isinstance(data, mujoco.MjData):
        raise TypeError(f"expected a mujoco.MjData or dm_control Physics, got {type(data)}")
    return data


class Renderer:
    """Offscreen camera renderer for one image size over one model.

    Wraps one `mujoco.Renderer` and switches it between colour, depth and segmentation, so the
    three images of a camera share a GL context. Every method returns a newly allocated array.

    Renderers hold a GL context and must be closed explicitly (`close()` or a `with` block); there
    is deliberately no `__del__`, since freeing GL objects from the garbage collector, at exit or
    on another thread, is what produces MuJoCo's exit-time tracebacks.

    The constructor calls `select_backend()`, so MUJOCO_GL is decided before the first context.

    Args:
        model: a `mujoco.MjModel`, or a dm_control `Physics` (its `model.ptr` is used).
        height: image height in pixels.
        width: image width in pixels.

    Raises:
        ValueError: the size is not positive or exceeds the model's offscreen buffer.
        RenderBackendError: no OpenGL backend works.
    """

    def __init__(self, model: Any, height: int, width: int) -> None:
        self._renderer: mujoco.Renderer | None = None
        self._model = _model_of(model)
        height, width = int(height), int(width)
        if height <= 0 or width <= 0:
            raise ValueError(f"image size must be positive, got height={height}, width={width}")
        buffer_width = self._model.vis.global_.offwidth
        buffer_height = self._model.vis.global_.offheight
        if width > buffer_width or height > buffer_height:
            raise ValueError(
                f"a {height}x{width} (height x width) image does not fit the model's offscreen "
                f"buffer of {buffer_height}x{buffer_width}; raise it in the MJCF with "
                f'<visual><global offwidth="{max(width, buffer_width)}" '
                f'offheight="{max(height, buffer_height)}"/></visual>'
            )
        backend = select_backend()
        _bind_mujoco_context(backend)
        self.backend = backend
        self.height = height
        self.width = width
        self._renderer = mujoco.Renderer(self._model, height=height, width=width)
        # Sensor rays (the altimeter's, range sensors') are debugging aids, not part of an image.
        self._options = mujoco.MjvOption()
        self._options.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        self._hidden_options: dict[tuple[int, ...], mujoco.MjvOption] = {}

    @property
    def model(self) -> mujoco.MjModel:
        """Returns the model this renderer draws."""
        return self._model

    def _camera_id(self, camera: str | int) -> int:
        if isinstance(camera, str):
            camera_id = mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            if camera_id < 0:
                known = [
                    mujoco.mj_id2name(self._model, mujoco.mjtObj.mjOBJ_CAMERA, i)
                    for i in range(self._model.ncam)
                ]
                raise ValueError(
                    f"unknown camera {camera!r}; known: {', '.join(map(str, known)) or 'none'}"
                )
            return camera_id
        camera_id = int(camera)
        if not -1 <= camera_id < self._model.ncam:
            raise ValueError(
                f"camera id {camera_id} out of range; expected -1 (free camera) to "
                f"{self._model.ncam - 1}"
            )
        return camera_id

    def _scene_option(self, hidden_groups: Sequence[int]) -> mujoco.MjvOption:
        hidden = tuple(sorted({int(group) for group in hidden_groups}))
        if not hidden:
            return self._options
        if hidden not in self._hidden_options:
            if not all(0 <= group < mujoco.mjNGROUP for group in hidden):
                raise ValueError(
                    f"geom groups must be 0-{mujoco.mjNGROUP - 1}, got {list(hidden_groups)}"
                )
            option = mujoco.MjvOption()
            option.flags[:] = self._options.flags
            option.geomgroup[list(hidden)] = 0
            self._hidden_options[hidden] = option
        return self._hidden_options[hidden]

    def _render(
        self,
        data: Any,
        camera: str | int | mujoco.MjvCamera,
        mode: str,
        shape: tuple[int, ...],
        dtype: type,
        hidden_groups: Sequence[int] = (),
    ) -> np.ndarray:
        if self._renderer is None:
            raise RuntimeError("this Renderer was closed; create a new one")
        renderer = self._renderer
        renderer.disable_depth_rendering()
        renderer.disable_segmentation_rendering()
        if mode == "depth":
            renderer.enable_depth_rendering()
        elif mode == "segmentation":
            renderer.enable_segmentation_rendering()
        renderer.update_scene(
            _data_of(data),
            camera=camera if isinstance(camera, mujoco.MjvCamera) else self._camera_id(camera),
            scene_option=self._scene_option(hidden_groups),
        )
        # Rendering into an array allocated here guarantees callers never share a buffer.
        return renderer.render(out=np.empty(shape, dtype=dtype))

    def rgb(
        self, data: Any, camera: str | int | mujoco.MjvCamera, hidden_groups: Sequence[int] = ()
    ) -> np.ndarray:
        """Returns the colour image, uint8 (height, width, 3).

        Args:
            data: a `mujoco.MjData` for this model, or a dm_control `Physics`.
            camera: a camera name, or its id (-1 is the free camera), or a `mujoco.MjvCamera`
                (e.g. from `look_at`).
            hidden_groups: geom groups left out of the image, e.g. the group of a vehicle's own
                airframe for an onboard camera (MuJoCo draws groups 0-2 by default).
        """
        shape = (self.height, self.width, 3)
        return self._render(data, camera, "rgb", shape, np.uint8, hidden_groups)

    def depth(
        self, data: Any, camera: str | int | mujoco.MjvCamera, hidden_groups: Sequence[int] = ()
    ) -> np.ndarray:
        """Returns the depth image in metres, float32 (height, width).

        Depth is the distance along the camera's optical axis (z-depth, not the length of the
        ray through the pixel). Pixels that see nothing read the far clipping distance,
        `model.vis.map.zfar * model.stat.extent`. `hidden_groups` as in `rgb`.
        """
        shape = (self.height, self.width)
        return self._render(data, camera, "depth", shape, np.float32, hidden_groups)

    def segmentation(
        self, data: Any, camera: str | int | mujoco.MjvCamera, hidden_groups: Sequence[int] = ()
    ) -> np.ndarray:
        """Returns int32 (height, width, 2): object id and `mujoco.mjtObj` type per pixel.

        Geoms read (geom id, mjOBJ_GEOM); pixels that see nothing read (-1, -1).
        `hidden_groups` as in `rgb`.
        """
        shape = (self.height, self.width, 2)
        return self._render(data, camera, "segmentation", shape, np.int32, hidden_groups)

    def close(self) -> None:
        """Frees the GL context; calling it again is harmless."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def look_at(
    lookat: Sequence[float], distance: float, azimuth: float, elevation: float
) -> mujoco.MjvCamera:
    """Returns a free camera looking at a world point, for framing moving things in videos.

    azimuth and elevation in degrees (MuJoCo's convention: azimuth 0 looks along +x, elevation
    -90 looks straight down); distance in metres from the point. Pass it as `camera`.
    """
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = lookat
    camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
    return camera


# ---------------------------------------------------------------------------------------------
# Images


@functools.cache
def _colormap_lut() -> np.ndarray:
    positions = np.linspace(0.0, 1.0, len(_INFERNO_ANCHORS))
    levels = np.linspace(0.0, 1.0, 256)
    lut = np.stack([np.interp(levels, positions, _INFERNO_ANCHORS[:, c]) for c in range(3)], -1)
    return np.round(lut * 255.0).astype(np.uint8)


def depth_to_rgb(depth: np.ndarray, near: float = 0.0, far: float | None = None) -> np.ndarray:
    """Returns a depth image in metres as uint8 (H, W, 3): near bright yellow, far black.

    The map is inferno (perceptually uniform, monotonic in lightness). Depths are clipped to
    [near, far]; non-finite pixels read as far. `far=None` uses the image's largest finite depth,
    which rescales every frame: pass a fixed `far` for videos.
    """
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2:
        raise ValueError(f"expected a (H, W) depth image, got shape {depth.shape}")
    finite = np.isfinite(depth)
    if far is None:
        far = float(depth[finite].max()) if finite.any() else near + 1.0
    if not far > near:
        raise ValueError(f"far ({far}) must exceed near ({near})")
    depth = np.where(finite, depth, far)
    closeness = 1.0 - (np.clip(depth, near, far) - near) / (far - near)
    return _colormap_lut()[np.round(closeness * 255.0).astype(np.intp)]


@functools.lru_cache(maxsize=64)
def _label_strip(label: str, width: int) -> np.ndarray:
    # Matplotlib's Agg canvas (no pyplot, no display) rasterizes the text; strips are cached
    # because a video labels every frame identically.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    figure = Figure(figsize=(width / dpi, _LABEL_STRIP_PX / dpi), dpi=dpi, facecolor="black")
    figure.text(0.5, 0.5, label, color="white", fontsize=_LABEL_FONT_PT, ha="center", va="center")
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    strip = np.asarray(canvas.buffer_rgba())[:_LABEL_STRIP_PX, :width, :3].copy()
    strip.flags.writeable = False
    return strip


def _check_rgb_image(image: np.ndarray, what: str) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(
            f"{what} must be uint8 (H, W, 3), got {image.dtype} {image.shape}; "
            "convert depth with depth_to_rgb() first"
        )
    return image


def panel(frames: Sequence[np.ndarray], labels: Sequence[str] | None = None) -> np.ndarray:
    """Returns equally tall RGB images side by side, with a thin white separator between them.

    Args:
        frames: uint8 (H, W, 3) images of one height (convert depth with `depth_to_rgb`).
        labels: optional caption per frame, drawn in a 16-pixel strip above it.
    """
    if not frames:
        raise ValueError("panel needs at least one frame")
    images = [_check_rgb_image(frame, f"frame {i}") for i, frame in enumerate(frames)]
    heights = {image.shape[0] for image in images}
    if len(heights) != 1:
        raise ValueError(f"panel frames must share one height, got {sorted(heights)}")
    if labels is not None:
        if len(labels) != len(images):
            raise ValueError(f"got {len(labels)} labels for {len(images)} frames")
        images = [
            np.concatenate([_label_strip(label, image.shape[1]), image], axis=0)
            for label, image in zip(labels, images, strict=True)
        ]
    separator = np.empty((images[0].shape[0], _PANEL_SEPARATOR_PX, 3), np.uint8)
    separator[:] = _PANEL_SEPARATOR_RGB
    tiles = [images[0]]
    for image in images[1:]:
        tiles += [separator, image]
    return np.concatenate(tiles, axis=1)


# ---------------------------------------------------------------------------------------------
# Overlays: what a detector and a geofence add to an onboard image


def camera_pose(model: Any, data: Any, camera: str | int) -> tuple[np.ndarray, np.ndarray, float]:
    """Returns a camera's world position (3,), orientation (3, 3) and vertical field of view.

    The orientation's columns are the camera's axes in the world frame: x right, y up, and z
    backwards (MuJoCo cameras look along their -z). The field of view is in radians. Reads
    `data.cam_xpos` / `cam_xmat`, so call after `mj_forward` (or a step).
    """
    model, data = _model_of(model), _data_of(data)
    camera_id = camera
    if isinstance(camera, str):
        camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if camera_id < 0:
            raise ValueError(f"unknown camera {camera!r}")
    camera_id = int(camera_id)
    position = data.cam_xpos[camera_id].copy()
    rotation = data.cam_xmat[camera_id].reshape(3, 3).copy()
    return position, rotation, float(np.radians(model.cam_fovy[camera_id]))


@functools.lru_cache(maxsize=16)
def _pixel_rays(height: int, width: int, fovy: float) -> np.ndarray:
    """Returns camera-frame rays (H, W, 3) through pixel centres, scaled to z = -1."""
    half_height = np.tan(fovy / 2.0)
    half_width = half_height * width / height
    x = ((np.arange(width) + 0.5) / width * 2.0 - 1.0) * half_width
    y = (1.0 - (np.arange(height) + 0.5) / height * 2.0) * half_height
    rays = np.empty((height, width, 3))
    rays[..., 0] = x[None, :]
    rays[..., 1] = y[:, None]
    rays[..., 2] = -1.0
    rays.flags.writeable = False
    return rays


def project_points(
    model: Any, data: Any, camera: str | int, height: int, width: int, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Returns where world points (P, 3) land in a camera's image, and their depth.

    Returns (pixels (P, 2) as fractional (row, column), with pixel centres at integer + 0.5;
    z-depth (P,) in metres along the optical axis, <= 0 for points behind the camera).
    """
    position, rotation, fovy = camera_pose(model, data, camera)
    local = (np.asarray(points, float).reshape(-1, 3) - position) @ rotation
    depth = -local[:, 2]
    half_height = np.tan(fovy / 2.0)
    half_width = half_height * width / height
    with np.errstate(divide="ignore", invalid="ignore"):
        column = (local[:, 0] / depth / half_width + 1.0) / 2.0 * width
        row = (1.0 - local[:, 1] / depth / half_height) / 2.0 * height
    return np.stack([row, column], axis=1), depth


@dataclasses.dataclass(frozen=True)
class DetectorNoise:
    """Errors of an imperfect object detector, applied to a box found in segmentation.

    miss_rate: probability (0-1) that a visible object is not detected at all.
    jitter: standard deviation of each box edge's error, as a fraction of the box's size along
        that edge's axis (0.1 moves edges by about a tenth of the box).
    """

    miss_rate: float = 0.0
    jitter: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.miss_rate <= 1.0:
            raise ValueError(f"miss_rate must be within [0, 1], got {self.miss_rate!r}")
        if not self.jitter >= 0.0:
            raise ValueError(f"jitter must be >= 0, got {self.jitter!r}")

    @property
    def active(self) -> bool:
        """Returns whether this detector makes any error at all."""
        return self.miss_rate > 0.0 or self.jitter > 0.0


# A detection box: (top, left, bottom, right) pixel indices, bottom and right exclusive.
Box = tuple[int, int, int, int]


def detection_box(
    segmentation: np.ndarray,
    geom_ids: Sequence[int],
    noise: DetectorNoise | None = None,
    random: Any = None,
    min_size: int = 1,
) -> Box | None:
    """Returns the bounding box of an object's pixels in a segmentation image, or None.

    Args:
        segmentation: int32 (H, W, 2) from `Renderer.segmentation`.
        geom_ids: the object's geoms; pixels showing any of them belong to the box.
        noise: detector errors (missed detections, jittered edges), drawn from `random`.
        random: a `numpy.random.RandomState` (or Generator); required when noise is active.
        min_size: boxes smaller than this (pixels) grow around their centre, so a distant
            object still gets a visible mark.

    Returns None when no pixel shows the object, or the detector missed it.
    """
    segmentation = np.asarray(segmentation)
    if segmentation.ndim != 3 or segmentation.shape[2] != 2:
        raise ValueError(f"expected a (H, W, 2) segmentation image, got {segmentation.shape}")
    height, width = segmentation.shape[:2]
    mask = np.isin(segmentation[..., 0], np.asarray(geom_ids)) & (
        segmentation[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)  # an int: enums compare slowly
    )
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    columns = np.flatnonzero(mask.any(axis=0))
    edges = np.array([rows[0], columns[0], rows[-1] + 1, columns[-1] + 1], float)
    if noise is not None and noise.active:
        if random is None:
            raise ValueError("detector noise needs a random number generator (random=...)")
        if random.uniform() < noise.miss_rate:
            return None
        if noise.jitter > 0.0:
            size = np.array([edges[2] - edges[0], edges[3] - edges[1]] * 2)
            edges = edges + random.normal(0.0, 1.0, 4) * noise.jitter * size
    sizes = [max(round(edges[a + 2] - edges[a]), min_size) for a in (0, 1)]
    top, left = (round((edges[a] + edges[a + 2] - sizes[a]) / 2.0) for a in (0, 1))
    bottom, right = top + sizes[0], left + sizes[1]
    top, bottom = max(top, 0), min(bottom, height)
    left, right = max(left, 0), min(right, width)
    if bottom <= top or right <= left:
        return None
    return int(top), int(left), int(bottom), int(right)


def dartboard_mask(box: Box, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Returns (box pixels, ring pixels) as boolean (H, W) masks of a dart-board in a box.

    The rings are ellipses inscribed in the box at 1/n, 2/n, ... 1 of its half-axes (n = 1 to
    3 as the box allows, one ring per 6 pixels of its smaller side), about a pixel wide, with a
    filled bullseye.
    """
    top, left, bottom, right = box
    inside = np.zeros((height, width), bool)
    inside[top:bottom, left:right] = True
    half_rows, half_columns = (bottom - top) / 2.0, (right - left) / 2.0
    y = np.arange(top, bottom)[:, None] + 0.5 - (top + half_rows)
    x = np.arange(left, right)[None, :] + 0.5 - (left + half_columns)
    radius = np.hypot(x / half_columns, y / half_rows)  # 1 on the inscribed ellipse
    # |grad radius| in 1/pixel, so |radius - r_k| / gradient is the pixel distance to ring k.
    gradient = np.hypot(x / half_columns**2, y / half_rows**2) / np.maximum(radius, 1e-9)
    gradient = np.maximum(gradient, 1.0 / max(half_rows, half_columns))
    count = int(np.clip(min(bottom - top, right - left) // 6, 1, 3))
    rings = radius < 0.5 / count
    for k in range(1, count + 1):
        rings |= np.abs(radius - k / count) / gradient < 0.5
    mask = np.zeros((height, width), bool)
    mask[top:bottom, left:right] = rings
    return inside, mask


def draw_detection(
    depth: np.ndarray, box: Box | None, fill: float, ring: float = 0.0
) -> np.ndarray:
    """Returns a copy of a depth image with a detection drawn in: the box filled, rings inside.

    The counter-drone paper's marking: the box reads `fill` (the far value, the paper's white)
    and its dart-board rings read `ring` (0 m, the paper's black circles). `box=None` returns an
    unmarked copy.
    """
    image = np.array(depth, copy=True)
    if box is None:
        return image
    inside, rings = dartboard_mask(box, *image.shape[:2])
    image[inside] = fill
    image[rings] = ring
    return image


def geofence_grid(
    model: Any,
    data: Any,
    camera: str | int,
    height: int,
    width: int,
    low: Sequence[float],
    high: Sequence[float],
    position: Sequence[float],
    reach: float = 1.0,
    spacing: float = 0.5,
    max_range: float = 6.0,
    thickness: tuple[float, float] = (0.012, 0.048),
) -> np.ndarray:
    """Returns the z-depth (H, W) float32 of a geofence grid in a camera image, inf elsewhere.

    The geofence is the box `low`-`high` (world frame, metres). Each face that `position` (the
    vehicle, inside the box) is closer to than `reach` is drawn as a grid of lines `spacing`
    apart on its plane, within `max_range` of the camera, like a net: each grid pixel holds the
    plane's depth there, so `np.minimum(depth, grid)` draws it into a depth image with correct
    occlusion. Lines are `thickness[0]` of the image height wide at `reach` and thicken to
    `thickness[1]` at the face: nothing is drawn farther than `reach` from every face. Where
    lines would crowd closer than 3 pixels (near the plane's horizon) they are left out.
    """
    low, high = np.asarray(low, float), np.asarray(high, float)
    position = np.asarray(position, float)
    origin, rotation, fovy = camera_pose(model, data, camera)
    rays = _pixel_rays(int(height), int(width), fovy) @ rotation.T  # world frame, z-depth 1
    ray_length = np.linalg.norm(rays, axis=-1)
    grid = np.full((height, width), np.inf, np.float32)
    margins = np.concatenate([position - low, high - position])
    for face in np.flatnonzero(margins < reach):
        axis, plane = face % 3, (low if face < 3 else high)[face % 3]
        closeness = float(np.clip(1.0 - margins[face] / reach, 0.0, 1.0))
        line_px = height * (thickness[0] + (thickness[1] - thickness[0]) * closeness)
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = (plane - origin[axis]) / rays[..., axis]
        visible = (depth > 0) & (depth * ray_length <= max_range)
        if not visible.any():
            continue
        hits = origin + np.where(visible, depth, np.nan)[..., None] * rays
        on_line = np.zeros((height, width), bool)
        for other in (a for a in range(3) if a != axis):
            coordinate = hits[..., other]
            inside = (coordinate >= low[other]) & (coordinate <= high[other])
            visible &= inside
            offset = (coordinate - low[other]) / spacing
            to_line = np.abs(offset - np.round(offset)) * spacing  # metres to the nearest line
            per_row, per_column = np.gradient(coordinate)
            footprint = np.abs(per_row) + np.abs(per_column)  # metres per pixel on the plane
            with np.errstate(invalid="ignore"):
                # Where lines would crowd closer than 3 pixels (towards the plane's horizon)
                # they are left out rather than merged into a solid band.
                on_line |= (to_line < 0.5 * line_px * footprint) & (footprint < spacing / 3.0)
        drawn = visible & on_line & (depth < grid)
        grid[drawn] = depth[drawn]
    return grid


def paint(image: np.ndarray, mask: np.ndarray, colour: Sequence[int]) -> np.ndarray:
    """Returns a copy of a uint8 (H, W, 3) image with the masked pixels set to `colour`."""
    image = np.array(_check_rgb_image(image, "image"), copy=True)
    image[np.asarray(mask, bool)] = np.asarray(colour, np.uint8)
    return image


def box_outline(box: Box, height: int, width: int, line: int = 1) -> np.ndarray:
    """Returns a boolean (H, W) mask of a box's border, `line` pixels wide, inside the box."""
    top, left, bottom, right = box
    mask = np.zeros((height, width), bool)
    mask[top:bottom, left:right] = True
    mask[top + line : bottom - line, left + line : right - line] = False
    return mask


def resize_nearest(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Returns an image (H, W, ...) resampled to (height, width) by nearest neighbour.

    For showing small observations (84x84) beside video frames, pixels kept sharp.
    """
    image = np.asarray(image)
    rows = (np.arange(height) * image.shape[0] // height).clip(0, image.shape[0] - 1)
    columns = (np.arange(width) * image.shape[1] // width).clip(0, image.shape[1] - 1)
    return image[rows][:, columns]


# ---------------------------------------------------------------------------------------------
# Files


@contextlib.contextmanager
def _atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yields a temporary path beside `path` that replaces `path` only if the block succeeds."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # Same folder, so the final rename is atomic; same suffix, so writers infer the format.
    handle, name = tempfile.mkstemp(
        dir=target.parent, prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}"
    )
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        os.replace(temporary, target)
    finally:
        temporary.unlink(missing_ok=True)


def _even(frame: np.ndarray) -> np.ndarray:
    # yuv420p subsamples chroma 2x2, so H.264 needs even sizes: repeat the last row/column.
    pad_rows, pad_cols = frame.shape[0] % 2, frame.shape[1] % 2
    if pad_rows or pad_cols:
        frame = np.pad(frame, ((0, pad_rows), (0, pad_cols), (0, 0)), mode="edge")
    return frame


def write_video(path: str | os.PathLike[str], frames: Iterable[np.ndarray], fps: float) -> Path:
    """Writes uint8 (H, W, 3) frames as an H.264 (yuv420p) MP4 and returns its path.

    Frames are streamed, so `frames` may be a generator. All frames must share one size; an odd
    height or width is padded by one repeated pixel row/column, since yuv420p needs even sizes.
    Parent folders are created. The video is written to a temporary file beside `path` and
    renamed at the end, so a crash never leaves a truncated file at `path`.
    """
    import imageio.v2 as imageio

    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    target = Path(path)
    with _atomic_path(target) as temporary:
        writer = None
        try:
            first_shape = None
            for i, frame in enumerate(frames):
                frame = _check_rgb_image(frame, f"video frame {i}")
                if first_shape is None:
                    first_shape = frame.shape
                    writer = imageio.get_writer(
                        temporary,
                        format="FFMPEG",
                        mode="I",
                        fps=fps,
                        codec="libx264",
                        pixelformat="yuv420p",
                        # Sizes are made even here; imageio would otherwise resize to 16-multiples.
                        macro_block_size=1,
                        ffmpeg_log_level="error",
                    )
                elif frame.shape != first_shape:
                    raise ValueError(
                        f"video frame {i} has shape {frame.shape}, frame 0 had {first_shape}"
                    )
                writer.append_data(_even(frame))
            if writer is None:
                raise ValueError(f"no frames to write to {target}")
        finally:
            if writer is not None:
                writer.close()
    return target


def write_png(path: str | os.PathLike[str], image: np.ndarray) -> Path:
    """Writes a uint8 (H, W, 3) image as PNG (atomically, like `write_video`); returns its path."""
    import imageio.v3 as iio

    image = _check_rgb_image(image, "image")
    target = Path(path)
    with _atomic_path(target) as temporary:
        iio.imwrite(temporary, image, extension=".png")
    return target
