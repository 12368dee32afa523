"""Headless rendering: GL backend choice, the offscreen Renderer, image primitives, video files.

Nothing here knows a task: tasks draw their own overlays (intercept's detection box and
geofence grid) with these primitives.
"""

from mjland.render.backend import RenderBackendError, preselect_backend, select_backend

# mujoco and dm_control bind a GL backend when imported: name a headless one before anything
# imports them (no context is created; a machine without any is fine until something renders).
preselect_backend()

from mjland.render.images import (  # noqa: E402 - after the GL choice
    LABEL_STRIP_PX,
    PANEL_SEPARATOR_PX,
    Box,
    box_outline,
    depth_to_rgb,
    paint,
    panel,
    resize_nearest,
)
from mjland.render.renderer import Renderer, camera_pose, look_at, project_points  # noqa: E402
from mjland.render.video import write_png, write_video  # noqa: E402

__all__ = [
    "LABEL_STRIP_PX",
    "PANEL_SEPARATOR_PX",
    "Box",
    "RenderBackendError",
    "Renderer",
    "box_outline",
    "camera_pose",
    "depth_to_rgb",
    "look_at",
    "paint",
    "panel",
    "preselect_backend",
    "project_points",
    "resize_nearest",
    "select_backend",
    "write_png",
    "write_video",
]
