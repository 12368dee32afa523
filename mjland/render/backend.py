"""Offscreen OpenGL for MuJoCo: which backend (EGL, OSMesa) renders, chosen and checked once.

MUJOCO_GL is respected when set; otherwise EGL is used when a device display initializes, else
OSMesa, with an error naming the Debian packages to install when neither works. Probes load
the GL libraries with ctypes in-process and run once per process.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Sequence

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


def bind_mujoco_context(backend: str) -> None:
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
