"""Tests for mjland.render: backend selection, camera images, panels and video files."""

import os

import mujoco
import numpy as np
import pytest

from mjland import render
from mjland.render import backend

try:
    BACKEND = render.select_backend()
except render.RenderBackendError as error:
    pytest.skip(f"no offscreen OpenGL backend: {error}", allow_module_level=True)

WALL_DISTANCE = 3.0  # (Metres) camera to the wall's front face, along the optical axis.
OFFSCREEN = (480, 640)  # (Pixels) height, width of the model's offscreen buffer.

# The camera sits 1 m up looking along +x (xyaxes: image right = -y, image up = +z), so its
# optical axis is perpendicular to the wall's front face at x = 3.0.
SCENE_XML = f"""
<mujoco model="render_test">
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="{OFFSCREEN[1]}" offheight="{OFFSCREEN[0]}"/>
  </visual>
  <worldbody>
    <light name="top" pos="0 0 5"/>
    <geom name="floor" type="plane" size="10 10 0.1" rgba="0.5 0.5 0.5 1"/>
    <geom name="wall" type="box" pos="{WALL_DISTANCE + 0.1} 0 1" size="0.1 5 5" rgba="1 0 0 1"/>
    <body name="ball" pos="1.5 0 1">
      <freejoint/>
      <geom name="ball" type="sphere" size="0.1" rgba="0 0 1 1"/>
    </body>
    <camera name="eye" pos="0 0 1" xyaxes="0 -1 0 0 0 1"/>
  </worldbody>
</mujoco>
"""
SIZES = [(84, 84), (144, 256), (33, 47)]


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(SCENE_XML)


@pytest.fixture
def data(model):
    data = mujoco.MjData(model)
    # Move the ball off the optical axis so the image centre sees the wall.
    data.qpos[:3] = [1.5, 2.5, 1.0]
    mujoco.mj_forward(model, data)
    return data


@pytest.fixture
def renderer(model):
    with render.Renderer(model, 144, 256) as renderer:
        yield renderer


@pytest.fixture
def clean_backend_env(monkeypatch):
    """Unsets the GL variables and the probe cache, so select_backend starts from scratch."""
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setattr(backend, "_probe_results", {})
    monkeypatch.setattr(backend, "_preselected", None)
    return monkeypatch


def test_wall_depth_reads_its_distance_at_image_centre(renderer, data):
    depth = renderer.depth(data, "eye")
    centre = depth[renderer.height // 2, renderer.width // 2]
    assert centre == pytest.approx(WALL_DISTANCE, rel=0.02)


def test_depth_is_along_the_optical_axis_not_the_ray(renderer, data):
    # A plane perpendicular to the axis has one z-depth everywhere, while ray lengths grow
    # towards the edges; the wall fills the row through the image centre.
    row = renderer.depth(data, "eye")[renderer.height // 2]
    np.testing.assert_allclose(row, WALL_DISTANCE, rtol=0.02)


def test_segmentation_labels_the_wall_geom_at_image_centre(renderer, model, data):
    segmentation = renderer.segmentation(data, "eye")
    wall = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall")
    centre = segmentation[renderer.height // 2, renderer.width // 2]
    assert tuple(centre) == (wall, mujoco.mjtObj.mjOBJ_GEOM)


def test_rgb_shows_the_red_wall_at_image_centre(renderer, data):
    red, green, blue = renderer.rgb(data, "eye")[renderer.height // 2, renderer.width // 2]
    assert red > 2 * max(green, blue)


@pytest.mark.parametrize(("height", "width"), SIZES)
def test_images_have_height_width_order_dtype_and_finite_values(model, data, height, width):
    with render.Renderer(model, height, width) as renderer:
        rgb = renderer.rgb(data, "eye")
        depth = renderer.depth(data, "eye")
        segmentation = renderer.segmentation(data, "eye")
    assert (rgb.shape, rgb.dtype) == ((height, width, 3), np.uint8)
    assert (depth.shape, depth.dtype) == ((height, width), np.float32)
    assert (segmentation.shape, segmentation.dtype) == ((height, width, 2), np.int32)
    assert np.isfinite(depth).all()
    assert (depth > 0).all()


@pytest.mark.parametrize("mode", ["rgb", "depth", "segmentation"])
def test_same_state_renders_identical_images(renderer, data, mode):
    first = getattr(renderer, mode)(data, "eye")
    # Another mode in between must not leak state into the next image.
    getattr(renderer, "depth" if mode == "rgb" else "rgb")(data, "eye")
    second = getattr(renderer, mode)(data, "eye")
    np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize("mode", ["rgb", "depth", "segmentation"])
def test_returned_arrays_are_fresh(renderer, data, mode):
    first = getattr(renderer, mode)(data, "eye")
    expected = first.copy()
    first[...] = 0
    second = getattr(renderer, mode)(data, "eye")
    assert second is not first
    np.testing.assert_array_equal(second, expected)


def test_camera_by_id_matches_camera_by_name(renderer, model, data):
    camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "eye")
    np.testing.assert_array_equal(renderer.rgb(data, camera_id), renderer.rgb(data, "eye"))


def test_unknown_camera_names_the_known_ones(renderer, data):
    with pytest.raises(ValueError, match="unknown camera 'nose'; known: eye"):
        renderer.rgb(data, "nose")


def test_images_follow_the_state(renderer, model, data):
    before = renderer.depth(data, "eye")
    data.qpos[:3] = [1.5, 0.0, 1.0]  # the ball onto the optical axis, in front of the wall
    mujoco.mj_forward(model, data)
    after = renderer.depth(data, "eye")
    centre = (renderer.height // 2, renderer.width // 2)
    assert after[centre] == pytest.approx(1.5 - 0.1, rel=0.02)
    assert before[centre] == pytest.approx(WALL_DISTANCE, rel=0.02)


@pytest.mark.parametrize(
    ("height", "width"), [(OFFSCREEN[0], OFFSCREEN[1] + 1), (OFFSCREEN[0] + 1, OFFSCREEN[1])]
)
def test_oversize_request_names_the_offscreen_buffer_setting(model, height, width):
    with pytest.raises(ValueError, match="offwidth") as raised:
        render.Renderer(model, height, width)
    assert "offheight" in str(raised.value)


def test_dm_control_physics_renders_like_raw_mujoco(model, data):
    from dm_control import mujoco as dm_mujoco

    physics = dm_mujoco.Physics.from_xml_string(SCENE_XML)
    try:
        physics.data.qpos[:] = data.qpos
        physics.forward()
        with (
            render.Renderer(physics, 84, 84) as from_physics,
            render.Renderer(model, 84, 84) as from_raw,
        ):
            np.testing.assert_array_equal(
                from_physics.depth(physics, "eye"), from_raw.depth(data, "eye")
            )
    finally:
        physics.free()


def test_closed_renderer_refuses_to_render(model, data):
    renderer = render.Renderer(model, 84, 84)
    renderer.close()
    renderer.close()
    with pytest.raises(RuntimeError, match="closed"):
        renderer.rgb(data, "eye")


def test_depth_to_rgb_is_bright_near_and_dark_far():
    depth = np.linspace(0.5, 10.0, 64, dtype=np.float32).reshape(8, 8)
    image = render.depth_to_rgb(depth, near=0.0, far=10.0)
    assert (image.shape, image.dtype) == ((8, 8, 3), np.uint8)
    brightness = image.astype(int).sum(axis=-1).ravel()
    assert (np.diff(brightness) <= 0).all()
    assert brightness[0] > 600 and brightness[-1] < 30


def test_depth_to_rgb_reads_non_finite_depth_as_far():
    image = render.depth_to_rgb(np.array([[np.inf, np.nan, 5.0]]), far=5.0)
    np.testing.assert_array_equal(image[0, 0], image[0, 2])
    np.testing.assert_array_equal(image[0, 1], image[0, 2])


def test_panel_places_frames_side_by_side_with_separators(renderer, data):
    rgb = renderer.rgb(data, "eye")
    depth = render.depth_to_rgb(renderer.depth(data, "eye"), far=10.0)
    tiled = render.panel([rgb, depth])
    assert tiled.shape == (rgb.shape[0], 2 * rgb.shape[1] + render.PANEL_SEPARATOR_PX, 3)
    np.testing.assert_array_equal(tiled[:, : rgb.shape[1]], rgb)
    np.testing.assert_array_equal(tiled[:, -rgb.shape[1] :], depth)


def test_panel_labels_add_a_strip_above_each_frame():
    frames = [np.zeros((40, 60, 3), np.uint8), np.zeros((40, 30, 3), np.uint8)]
    tiled = render.panel(frames, labels=["rgb", "depth"])
    assert tiled.shape == (40 + render.LABEL_STRIP_PX, 90 + render.PANEL_SEPARATOR_PX, 3)
    assert tiled[: render.LABEL_STRIP_PX, :60].max() > 128  # some white text was drawn


def test_panel_rejects_unequal_heights_and_raw_depth():
    with pytest.raises(ValueError, match="one height"):
        render.panel([np.zeros((4, 4, 3), np.uint8), np.zeros((5, 4, 3), np.uint8)])
    with pytest.raises(ValueError, match="depth_to_rgb"):
        render.panel([np.zeros((4, 4), np.float32)])


def _moving_frames(count, height, width):
    for i in range(count):
        frame = np.zeros((height, width, 3), np.uint8)
        frame[:, : (i + 1) * width // count] = 255
        yield frame


@pytest.mark.parametrize(("height", "width"), [(48, 64), (33, 47)])
def test_write_video_writes_a_readable_mp4_and_no_temp_file(tmp_path, height, width):
    import imageio.v2 as imageio

    path = tmp_path / "nested" / "clip.mp4"
    written = render.write_video(path, _moving_frames(12, height, width), fps=20)
    assert written == path
    with imageio.get_reader(path, format="FFMPEG") as reader:
        frames = list(reader.iter_data())
    assert len(frames) == 12
    # Odd sizes are padded by one pixel so yuv420p can encode them.
    assert frames[0].shape == (height + height % 2, width + width % 2, 3)
    assert sorted(p.name for p in path.parent.iterdir()) == ["clip.mp4"]


def test_write_video_leaves_nothing_behind_when_frames_fail(tmp_path):
    def broken_frames():
        yield from _moving_frames(3, 32, 32)
        raise RuntimeError("simulation diverged")

    path = tmp_path / "clip.mp4"
    with pytest.raises(RuntimeError, match="diverged"):
        render.write_video(path, broken_frames(), fps=10)
    assert list(tmp_path.iterdir()) == []


def test_write_video_rejects_frames_of_changing_size(tmp_path):
    frames = [np.zeros((32, 32, 3), np.uint8), np.zeros((32, 34, 3), np.uint8)]
    with pytest.raises(ValueError, match="frame 1"):
        render.write_video(tmp_path / "clip.mp4", frames, fps=10)
    assert list(tmp_path.iterdir()) == []


def test_write_png_round_trips_an_image(tmp_path):
    import imageio.v3 as iio

    image = np.random.default_rng(0).integers(0, 256, (21, 34, 3), dtype=np.uint8)
    path = render.write_png(tmp_path / "stills" / "frame.png", image)
    np.testing.assert_array_equal(iio.imread(path), image)
    assert sorted(p.name for p in path.parent.iterdir()) == ["frame.png"]


def test_select_backend_respects_a_preset_mujoco_gl(clean_backend_env):
    clean_backend_env.setenv("MUJOCO_GL", "glfw")
    clean_backend_env.setattr(backend, "_PROBES", {})  # a preset value must not be second-guessed
    assert render.select_backend() == "glfw"


def test_select_backend_checks_a_preset_headless_backend(clean_backend_env):
    clean_backend_env.setenv("MUJOCO_GL", "OSMesa")
    clean_backend_env.setattr(backend, "_PROBES", {"osmesa": lambda: "libOSMesa.so.8 not found"})
    with pytest.raises(render.RenderBackendError, match="libosmesa6"):
        render.select_backend()


def test_select_backend_rejects_an_unknown_mujoco_gl(clean_backend_env):
    clean_backend_env.setenv("MUJOCO_GL", "vulkan")
    with pytest.raises(render.RenderBackendError, match="egl, osmesa, glfw"):
        render.select_backend()


def test_select_backend_prefers_egl_then_osmesa(clean_backend_env):
    clean_backend_env.setattr(
        backend, "_PROBES", {"egl": lambda: "no EGL devices", "osmesa": lambda: None}
    )
    assert render.select_backend() == "osmesa"
    assert os.environ["MUJOCO_GL"] == os.environ["PYOPENGL_PLATFORM"] == "osmesa"


def test_select_backend_names_the_packages_when_nothing_works(clean_backend_env):
    clean_backend_env.setattr(
        backend, "_PROBES", {"egl": lambda: "libEGL.so.1 not found", "osmesa": lambda: "missing"}
    )
    with pytest.raises(render.RenderBackendError) as raised:
        render.select_backend()
    message = str(raised.value)
    assert "libegl1 libegl-mesa0 libgl1-mesa-dri" in message
    assert "libosmesa6" in message


def test_select_backend_refuses_a_conflicting_pyopengl_platform(clean_backend_env):
    clean_backend_env.setenv("MUJOCO_GL", "egl")
    clean_backend_env.setenv("PYOPENGL_PLATFORM", "osmesa")
    clean_backend_env.setattr(backend, "_PROBES", {"egl": lambda: None})
    with pytest.raises(render.RenderBackendError, match="PYOPENGL_PLATFORM"):
        render.select_backend()


def test_preselect_backend_leaves_a_users_choice_alone(clean_backend_env):
    clean_backend_env.setenv("MUJOCO_GL", "osmesa")
    render.preselect_backend()
    assert os.environ["MUJOCO_GL"] == "osmesa" and backend._preselected is None


def test_preselected_backend_still_falls_back_when_it_fails(clean_backend_env):
    clean_backend_env.setattr(backend, "_load_library", lambda names: object())
    render.preselect_backend()
    assert os.environ["MUJOCO_GL"] == "egl"
    clean_backend_env.setattr(
        backend, "_PROBES", {"egl": lambda: "no EGL devices", "osmesa": lambda: None}
    )
    assert render.select_backend() == "osmesa"


def test_select_backend_probes_once(clean_backend_env):
    calls = []
    clean_backend_env.setattr(backend, "_PROBES", {"egl": lambda: calls.append("egl")})
    for _ in range(3):
        clean_backend_env.delenv("MUJOCO_GL", raising=False)
        assert render.select_backend() == "egl"
    assert calls == ["egl"]
