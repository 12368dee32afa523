"""ship_landing: the deck-tracking PID landing controllers, one per task.

A baseline is a policy (mjland.policies): `reset(env, seed)` at each episode start, then
`__call__(observation) -> action`. The PIDs read the vehicle's mass and rotor limit from the
env's physics (privileged) once per episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjland.sim import rotations
from mjland.tasks.ship_landing import scenery
from mjland.tasks.ship_landing.config import (
    GEAR_DEPTH,
    VISION_CAMERA,
    VISION_FAR,
    VISION_PERIOD,
    VISION_SIZE,
)
from mjland.tasks.ship_landing.worlds import MAX_RATES, observe_full

_GRAVITY = 9.81  # (m/s^2)


class _DeckTrackingPID:
    """What both quadrotor PIDs share: the vehicle's parameters and the deck's heave acceleration.

    The acceleration is the heave rate differentiated step to step and low-passed, fed forward
    so the vehicle moves with the deck. Privileged: mass and rotor limit read from the model.
    """

    _DECK_FILTER = 0.2  # (-) low-pass weight of the differentiated deck acceleration per step

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the controller's state."""
        airframe = env.physics.airframe()
        self._mass, self._max_thrust = airframe.mass, airframe.max_thrust
        self._dt = float(env.control_timestep())
        self._previous_deck_rate: float | None = None
        self._deck_acceleration = 0.0

    def _track_deck(self, deck_rate: float) -> float:
        """Returns the filtered deck heave acceleration (m/s^2) after this step's heave rate."""
        if self._previous_deck_rate is not None:
            raw = (deck_rate - self._previous_deck_rate) / self._dt
            self._deck_acceleration += self._DECK_FILTER * (raw - self._deck_acceleration)
        self._previous_deck_rate = deck_rate
        return self._deck_acceleration


class VerticalLandingPID(_DeckTrackingPID):
    """Deck-tracking PID descent for ship_landing/vertical.

    Outer loop: a descent-rate schedule relative to the deck, fast high up and slowing to a
    gentle touchdown (0.35 m/s plus 0.3 /s per metre of clearance, capped at 3 m/s).
    Inner loop: PID on the relative vertical velocity, with the deck's heave acceleration
    (differentiated from its heave rate) and gravity fed forward through the vehicle's mass
    (privileged: read from the model).
    """

    name = "pid"
    _TOUCHDOWN_RATE = 0.35  # (m/s) descent rate relative to the deck at zero clearance
    _RATE_PER_METRE = 0.3  # (1/s) extra descent rate per metre of clearance
    _MAX_RATE = 3.0  # (m/s) fastest commanded descent
    _KP = 4.0  # (1/s) acceleration per m/s of velocity error
    _KI = 1.0  # (1/s^2)
    _KD = 0.05  # (-)
    _ROTORS = 4

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the controller's state."""
        super().reset(env, seed)
        self._integral = 0.0
        self._previous_error: float | None = None

    def __call__(self, observation: dict) -> np.ndarray:
        height = max(float(observation["relative_height"][0]), 0.0)
        velocity = float(observation["relative_velocity"][0])
        deck_acceleration = self._track_deck(float(observation["deck_heave"][1]))
        target = -min(self._TOUCHDOWN_RATE + self._RATE_PER_METRE * height, self._MAX_RATE)
        error = target - velocity
        self._integral = float(np.clip(self._integral + error * self._dt, -2.0, 2.0))
        derivative = (
            0.0 if self._previous_error is None else (error - self._previous_error) / self._dt
        )
        self._previous_error = error
        acceleration = (
            self._KP * error + self._KI * self._integral + self._KD * derivative
        ) + deck_acceleration
        thrust = self._mass * (_GRAVITY + acceleration) / self._ROTORS
        collective = 2.0 * thrust / self._max_thrust - 1.0
        return np.array([np.clip(collective, -1.0, 1.0)])


class FullLandingPID(_DeckTrackingPID):
    """Cascaded PID landing for ship_landing/full, over the task's body-rate loop.

    Position -> velocity -> acceleration loops (with integrators that absorb the mean wind)
    track the deck centre horizontally and the deck's heave vertically; the acceleration
    demand becomes a thrust vector, hence a roll/pitch attitude (yaw held at the ship's
    heading), and attitude errors become the rate commands. The descent follows the same
    schedule as VerticalLandingPID, but waits at 3 m while the vehicle is more than 0.6 m off
    the deck centre, and at 1.2 m while the deck is tilted more than 4 deg, so it touches
    down on a deck close to level. Privileged: the vehicle's mass.
    """

    name = "pid"
    _TOUCHDOWN_RATE = 0.35  # (m/s) descent relative to the deck at zero clearance
    _RATE_PER_METRE = 0.3  # (1/s)
    _MAX_RATE = 2.5  # (m/s)
    _HOLD_HEIGHT = 3.0  # (m) clearance held until the vehicle is over the deck centre
    _OVER_DECK = 0.6  # (m) horizontal error below which the descent continues
    _WAIT_HEIGHT = 1.2  # (m) clearance held while the deck is tilted
    _LEVEL_DECK = np.radians(4.0)  # (rad) deck tilt below which the final descent goes
    _KP_XY = 0.8  # (1/s) velocity demand per metre of horizontal error
    _MAX_VXY = 2.0  # (m/s)
    _KV_XY = 2.5  # (1/s) acceleration per m/s of velocity error
    _KI_XY = 0.6  # (1/s^2)
    _KV_Z = 4.0  # (1/s)
    _KI_Z = 1.0  # (1/s^2)
    _KP_HOLD = 1.0  # (1/s) climb rate per metre below a hold height
    _KP_ATTITUDE = 6.0  # (1/s) rate command per radian of attitude error
    _KP_YAW = 2.0  # (1/s)
    _MAX_TILT = np.radians(25.0)  # (rad)

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the integrators."""
        super().reset(env, seed)
        self._integral = np.zeros(3)

    def _vertical_target(self, clearance: float, offset: float, deck_tilt: float) -> float:
        descent = -min(self._TOUCHDOWN_RATE + self._RATE_PER_METRE * clearance, self._MAX_RATE)
        if offset > self._OVER_DECK and clearance < self._HOLD_HEIGHT:
            return max(descent, self._KP_HOLD * (self._HOLD_HEIGHT - clearance))
        if deck_tilt > self._LEVEL_DECK and clearance < self._WAIT_HEIGHT:
            return max(descent, self._KP_HOLD * (self._WAIT_HEIGHT - clearance))
        return descent

    def __call__(self, observation: dict) -> np.ndarray:
        position = np.asarray(observation["relative_position"], float)
        velocity = np.asarray(observation["relative_velocity"], float)
        roll, pitch, yaw = np.asarray(observation["attitude"], float)
        deck_roll, deck_pitch = np.asarray(observation["deck_attitude"], float)
        deck_acceleration = self._track_deck(float(observation["deck_heave"][1]))

        offset = float(np.hypot(position[0], position[1]))
        clearance = max(float(position[2]) - GEAR_DEPTH, 0.0)
        deck_tilt = float(np.hypot(deck_roll, deck_pitch))
        target = np.zeros(3)
        target[:2] = np.clip(-self._KP_XY * position[:2], -self._MAX_VXY, self._MAX_VXY)
        target[2] = self._vertical_target(clearance, offset, deck_tilt)
        error = target - velocity
        self._integral = np.clip(self._integral + error * self._dt, -3.0, 3.0)
        gains = np.array([self._KV_XY, self._KV_XY, self._KV_Z])
        integral_gains = np.array([self._KI_XY, self._KI_XY, self._KI_Z])
        acceleration = gains * error + integral_gains * self._integral
        acceleration[2] += deck_acceleration

        # Thrust direction -> roll/pitch in the yaw-aligned frame (Z-Y-X Euler angles).
        force = self._mass * (acceleration + np.array([0.0, 0.0, _GRAVITY]))
        force[2] = max(force[2], 0.2 * self._mass * _GRAVITY)
        cos_yaw, sin_yaw = np.cos(yaw), np.sin(yaw)
        forward = cos_yaw * force[0] + sin_yaw * force[1]
        left = -sin_yaw * force[0] + cos_yaw * force[1]
        roll_target = np.clip(
            np.arcsin(np.clip(-left / np.linalg.norm(force), -1, 1)),
            -self._MAX_TILT,
            self._MAX_TILT,
        )
        pitch_target = np.clip(np.arctan2(forward, force[2]), -self._MAX_TILT, self._MAX_TILT)
        rates = np.array(
            [
                self._KP_ATTITUDE * (roll_target - roll),
                self._KP_ATTITUDE * (pitch_target - pitch),
                -self._KP_YAW * yaw,
            ]
        )
        tilt = max(np.cos(roll) * np.cos(pitch), 0.5)
        thrust = force[2] / tilt / 4.0
        action = np.concatenate([[2.0 * thrust / self._max_thrust - 1.0], rates / MAX_RATES])
        return np.clip(action, -1.0, 1.0)


class DeckFinder:
    """Finds the helideck in the belly camera's depth image: the classical pipeline of the
    `vision` baseline.

    Each pixel is back-projected through the pinhole camera and turned level with the
    vehicle's attitude, giving points relative to the vehicle in world axes (`points`). The
    flight deck is the lowest flat patch standing clear of the sea (the lowest surface seen),
    with a plane fitted through it; the ship's layout does the rest: the helideck centre
    lies `setback` aft of the hangar's face (where the patch meets the higher hangar, the
    ship's bow along +x), `stern` forward of the stern (where the patch ends over the sea)
    and midway between the deck's edges (where the patch meets the lower sea on both
    sides). Returns the deck centre relative to the vehicle for the axes whose edges are in
    view, NaN for the others, and the deck's tilt from a plane fitted to the patch.
    """

    _PATCH = 0.4  # (m) height band around the deck's height that counts as the deck
    _NEAR = 0.15  # (m) nearer pixels are the vehicle's own legs
    _STEP = 2.0  # (m) height step to the hangar (up) or the sea (down) that marks an edge
    _MIN_PIXELS = 30  # (-) a smaller patch is no deck
    _MIDDLE = 2.5  # (m) half-width of the patch's middle, within the hangar's width
    _SEA_CLEARANCE = 4.0  # (m) how far above the lowest surface seen the deck stands, at least
    _RING_PIXELS = 12  # (-) yellow pixels that make a ring worth fitting
    _RING_RADIUS = 1.5  # (m) the touchdown ring's (models/ship_deck: 1.35-1.6 m)

    def __init__(self, size: tuple[int, int], fovy_deg: float, offset_z: float, far: float) -> None:
        height, width = size
        self._far = far - 1e-3  # pixels at the clip saw nothing
        focal = (height / 2.0) / np.tan(np.radians(fovy_deg) / 2.0)
        rows, columns = np.mgrid[0:height, 0:width]
        # camera frame: x right, y up, looking along -z; the belly camera's x is body -y, its
        # y body +x, so a point at depth d is at body (y d, -x d, -d)
        self._right = ((columns + 0.5 - width / 2.0) / focal).ravel()
        self._up = ((height / 2.0 - rows - 0.5) / focal).ravel()
        self._offset_z = offset_z

    def points(self, depth: np.ndarray, attitude: np.ndarray) -> np.ndarray:
        """Returns every pixel's point (3, H*W) relative to the vehicle, world axes."""
        d = np.asarray(depth, float).ravel()
        body = np.stack([self._up * d, -self._right * d, -d + self._offset_z])
        rotation = rotations.euler_matrix(np.asarray(attitude, float)[None])[0]
        return rotation @ body

    def marking(self, depth: np.ndarray, rgb: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Returns the helideck's centre (2,) relative to the vehicle from its yellow
        touchdown ring in the colour image (a circle fitted to the ring's points, so part of
        the ring is enough), or NaN (2,) when too little of the ring is in view. `points`:
        the image's, from `points`."""
        colour = np.asarray(rgb, int).reshape(-1, 3)
        d = np.asarray(depth, float).ravel()
        red, green, blue = colour.T
        ring = (red > 150) & (green > 110) & (blue < 90) & (d > self._NEAR) & (d < self._far)
        if ring.sum() < self._RING_PIXELS:
            return np.full(2, np.nan)
        x, y = points[0][ring], points[1][ring]
        # Kasa's fit: x^2 + y^2 = 2 cx x + 2 cy y + k, linear in (cx, cy, k)
        design = np.stack([2.0 * x, 2.0 * y, np.ones_like(x)], axis=1)
        (cx, cy, k), *_ = np.linalg.lstsq(design, x**2 + y**2, rcond=None)
        radius = np.sqrt(max(k + cx**2 + cy**2, 0.0))
        if abs(radius - self._RING_RADIUS) > 0.5:  # not the ring
            return np.full(2, np.nan)
        return np.array([cx, cy])

    def find(self, depth: np.ndarray, points: np.ndarray, setback: float, stern: float) -> tuple:
        """Returns (deck centre (3,) relative to the vehicle, its horizontal axes NaN where
        not seen; deck tilt in rad), or (NaN (3,), NaN) without a deck in view, from one depth
        image and its `points`. The centre's z is the deck plane's height under the vehicle."""
        unknown = (np.full(3, np.nan), np.nan)
        d = np.asarray(depth, float).ravel()
        valid = (d > self._NEAR) & (d < self._far)
        if valid.sum() < self._MIN_PIXELS:
            return unknown
        x, y, z = points
        # The deck: the lowest surface standing clear of the sea (the lowest one seen), or
        # the lowest one when no sea is in view; then the plane through it.
        heights = z[valid]
        sea = float(np.percentile(heights, 2))
        clear = valid & (z > sea + self._SEA_CLEARANCE)
        candidates = z[clear] if clear.sum() >= self._MIN_PIXELS else heights
        counts, edges = np.histogram(
            candidates, bins=np.arange(candidates.min(), candidates.max() + 0.5, 0.5)
        )
        full = np.flatnonzero(counts >= self._MIN_PIXELS)
        if not full.size:
            return unknown
        first = edges[full[0]]
        patch = valid & (z >= first - self._PATCH) & (z < first + 0.5 + self._PATCH)
        for _ in range(2):  # the plane z = a x + b y + c through the patch, then the patch
            design = np.stack([x[patch], y[patch], np.ones(patch.sum())], axis=1)
            (a, b, c), *_ = np.linalg.lstsq(design, z[patch], rcond=None)
            patch = valid & (np.abs(z - (a * x + b * y + c)) < self._PATCH)
            if patch.sum() < self._MIN_PIXELS:
                return unknown
        centre = np.array([np.nan, np.nan, c])
        above = z - (a * x + b * y + c)
        ys = y[patch]
        middle_y = float(np.median(ys))
        # the hangar's face: the forward end of the patch's middle (the deck runs on past the
        # hangar's sides), where the hangar rises beyond it
        middle = np.abs(y - middle_y) < self._MIDDLE
        along = []
        if (patch & middle).any():
            face = float(np.percentile(x[patch & middle], 99))
            hangar = valid & middle & (above > self._STEP) & (x > face - 0.5) & (x < face + 3.0)
            if hangar.sum() >= 3:
                along.append(face - setback)
            # the stern: the aft end of the patch's middle, where the sea lies beyond it
            end = float(np.percentile(x[patch & middle], 1))
            sea = valid & middle & (above < -self._STEP) & (x < end + 0.5) & (x > end - 3.0)
            if sea.sum() >= 3:
                along.append(end + stern)
        if along:
            centre[0] = float(np.mean(along))
        low, high = np.percentile(ys, [1, 99])
        lower = valid & (above < -self._STEP)
        if (lower & (y < low)).sum() >= 3 and (lower & (y > high)).sum() >= 3:  # both edges
            centre[1] = (low + high) / 2.0
        return centre, float(np.arctan(np.hypot(a, b)))


class VisionLandingPID(FullLandingPID):
    """ship_landing/vision's baseline: DeckFinder on each new depth frame, then the full
    task's cascaded PID on the estimates.

    The deck centre's horizontal position comes from the image where the deck's edges are in
    view and is held where they are not (low over the deck, which fills the view); the
    horizontal velocity is the estimate's change between frames, low-passed, carrying the
    estimate on (decaying) while it is held. The helideck's touchdown ring in the colour
    image, where enough of it is in view, gives both horizontal axes. Height and its rate come
    from the altimeter while it agrees with the image's deck (and below 2 m, where the deck is
    too close for the image), else from the image; the deck's tilt from the image; there is
    no heave feed-forward (no ship telemetry).
    Privileged: the vehicle's mass and the ship's layout (the hangar's setback, the stern).
    """

    _VELOCITY_FILTER = 0.5  # (-) low-pass weight of each new velocity estimate
    _HELD_DECAY = 0.97  # (-) per step, of a held axis's velocity estimate
    _HEIGHT_FILTER = 0.3  # (-) low-pass weight of each step's climb rate
    _AGREE = 0.5  # (m) altimeter and image heights closer than this: the altimeter is on the deck
    _MAX_CLIMB = 10.0  # (m/s) faster apparent climb rates are jumps between surfaces
    _LOW = 2.0  # (m) below this altimeter height the image's deck is too close to fit
    # gentler than the full task's PID, so the deck's edges stay in the camera's view
    _MAX_TILT = np.radians(12.0)  # (rad)
    _MAX_VXY = 1.0  # (m/s)

    def reset(self, env: Any, seed: int | None) -> None:
        """Clears the estimator and reads the camera and the ship's layout from the model."""
        super().reset(env, seed)
        model = env.physics.model
        camera = model.camera(VISION_CAMERA)
        self._finder = DeckFinder(
            VISION_SIZE, float(camera.fovy[0]), float(camera.pos[2]), VISION_FAR
        )
        self._setback = scenery.hangar_block(model).aft_face
        self._stern = -scenery.stern(model)
        self._frame: np.ndarray | None = None
        self._position = np.zeros(3)  # until the image says otherwise: over the deck
        self._velocity = np.zeros(3)
        self._seen = np.zeros(2, bool)
        self._deck_tilt = 0.0
        self._previous_height: float | None = None
        self._image_height: float | None = None

    def _estimate(self, observation: dict) -> dict:
        depth = observation["depth"]
        if self._frame is None or not np.array_equal(depth, self._frame):
            self._frame = np.array(depth, copy=True)
            points = self._finder.points(depth, observation["attitude"])
            centre, tilt = self._finder.find(depth, points, self._setback, self._stern)
            ring = self._finder.marking(depth, observation["rgb"], points)
            if not np.isnan(ring).any():  # the marking, where it is in view, comes first
                centre[:2] = ring
            # the vehicle's height over the deck plane, this frame's (None: no deck found)
            self._image_height = None if np.isnan(centre[2]) else -float(centre[2])
            for axis in (0, 1):
                fresh = -centre[axis]  # the vehicle relative to the deck centre
                if np.isnan(fresh):
                    self._seen[axis] = False
                    continue
                if self._seen[axis]:
                    rate = (fresh - self._position[axis]) / VISION_PERIOD
                    self._velocity[axis] += self._VELOCITY_FILTER * (rate - self._velocity[axis])
                self._position[axis], self._seen[axis] = fresh, True
            if not np.isnan(tilt):
                self._deck_tilt = tilt
        for axis in (0, 1):
            if not self._seen[axis]:  # dead reckoning on the last velocity estimate
                self._position[axis] += self._velocity[axis] * self._dt
                self._velocity[axis] *= self._HELD_DECAY
        # Height: the altimeter's, every step, while it agrees with the image's deck (over
        # the deck); else the image's. Its rate, low-passed, is the vertical velocity.
        height = float(observation["relative_height"][0]) + GEAR_DEPTH
        image = self._image_height
        low = height < self._LOW  # the deck fills the view: the altimeter alone
        if image is not None and not low and abs(height - image) > self._AGREE:
            height = image
        if self._previous_height is not None:
            rate = (height - self._previous_height) / self._dt
            if abs(rate) < self._MAX_CLIMB:  # a jump is the altimeter changing surface
                self._velocity[2] += self._HEIGHT_FILTER * (rate - self._velocity[2])
        self._previous_height = height
        position = np.array([self._position[0], self._position[1], height])
        return {
            "relative_position": position,
            "relative_velocity": self._velocity.copy(),
            "attitude": observation["attitude"],
            "deck_attitude": np.array([self._deck_tilt, 0.0]),
            "deck_heave": np.zeros(2),
        }

    def __call__(self, observation: dict) -> np.ndarray:
        return super().__call__(self._estimate(observation))


class TeacherLandingPID(FullLandingPID):
    """ship_landing/vision's teacher: the full task's cascaded PID on the true relative state,
    read from the env's physics (privileged: what the camera and IMU do not give), within the
    vision baseline's gentler tilt and speed limits, so that the deck stays in the belly
    camera's view along its flights.

    Not a baseline (it sees what the task hides): it labels the states a vision policy visits
    with the actions to imitate (DAgger: `demonstrations.dagger_rounds` of the DDPG recipes).
    It ignores the observation it is given and needs a dm_control env (`env.physics`).
    """

    name = "teacher"
    _MAX_TILT = VisionLandingPID._MAX_TILT
    _MAX_VXY = VisionLandingPID._MAX_VXY

    def reset(self, env: Any, seed: int | None) -> None:
        """Keeps the env whose physics it reads, and clears the PID's state."""
        super().reset(env, seed)
        self._physics = env.physics
        self._rotor_act = env.physics.airframe().rotor_act

    def privileged(self) -> dict[str, np.ndarray]:
        """Returns the `full` task's observation of the env's state now."""
        thrust = self._physics.data.act[None, self._rotor_act]
        full = observe_full(self._physics.sensors(), thrust, self._max_thrust)
        return {key: value[0] for key, value in full.items()}

    def __call__(self, observation: dict) -> np.ndarray:
        return super().__call__(self.privileged())
