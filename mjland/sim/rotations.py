"""Quaternion helpers over arrays with a leading world axis N; quaternions are (w, x, y, z).

Euler angles are Z-Y-X (yaw, then pitch, then roll, intrinsic): the aerospace convention the
tasks report attitude in.
"""

from __future__ import annotations

import numpy as np


def norm(vectors: np.ndarray, axis: int = -1, keepdims: bool = False) -> np.ndarray:
    """Returns the Euclidean norms of real vectors along `axis`: np.linalg.norm's arithmetic
    (the square root of add.reduce over the squares, the same bits), without the checks and
    dispatch that cost more than the arithmetic on one world's vectors."""
    return np.sqrt(np.add.reduce(vectors * vectors, axis=axis, keepdims=keepdims))


def euler_angles(quat: np.ndarray) -> np.ndarray:
    """Returns Z-Y-X Euler angles (roll, pitch, yaw) (N, 3) of quaternions (N, 4)."""
    return np.stack(roll_pitch_yaw(quat), axis=1)


def roll_pitch_yaw(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns the Z-Y-X roll, pitch and yaw (each (N,), rad) of quaternions (N, 4)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.minimum(np.maximum(2 * (w * y - z * x), -1.0), 1.0))  # np.clip's
    return roll, pitch, yaw(quat)


def yaw(quat: np.ndarray) -> np.ndarray:
    """Returns the Z-Y-X yaw (N,) in rad of quaternions (N, 4): the heading from +x."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def z_axis(quat: np.ndarray) -> np.ndarray:
    """Returns the world-frame direction (N, 3) of the body z axis of quaternions (N, 4)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    axis = np.empty((len(quat), 3))
    axis[:, 0] = 2 * (x * z + w * y)
    axis[:, 1] = 2 * (y * z - w * x)
    axis[:, 2] = 1 - 2 * (x * x + y * y)
    return axis


def rotation_matrix(quat: np.ndarray) -> np.ndarray:
    """Returns body-to-world rotation matrices (N, 3, 3) of quaternions (N, 4)."""
    w, x, y, z = np.asarray(quat, float).T
    matrix = np.empty((len(w), 3, 3))
    matrix[:, 0, 0] = 1 - 2 * (y * y + z * z)
    matrix[:, 0, 1] = 2 * (x * y - w * z)
    matrix[:, 0, 2] = 2 * (x * z + w * y)
    matrix[:, 1, 0] = 2 * (x * y + w * z)
    matrix[:, 1, 1] = 1 - 2 * (x * x + z * z)
    matrix[:, 1, 2] = 2 * (y * z - w * x)
    matrix[:, 2, 0] = 2 * (x * z - w * y)
    matrix[:, 2, 1] = 2 * (y * z + w * x)
    matrix[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return matrix


def euler_matrix(euler: np.ndarray) -> np.ndarray:
    """Returns body-to-world rotation matrices (N, 3, 3) of Z-Y-X Euler angles (roll, pitch,
    yaw) (N, 3): Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = np.asarray(euler, float).T
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    matrix = np.empty((len(roll), 3, 3))
    matrix[:, 0, 0] = cy * cp
    matrix[:, 0, 1] = cy * sp * sr - sy * cr
    matrix[:, 0, 2] = cy * sp * cr + sy * sr
    matrix[:, 1, 0] = sy * cp
    matrix[:, 1, 1] = sy * sp * sr + cy * cr
    matrix[:, 1, 2] = sy * sp * cr - cy * sr
    matrix[:, 2, 0] = -sp
    matrix[:, 2, 1] = cp * sr
    matrix[:, 2, 2] = cp * cr
    return matrix


def from_euler(euler: np.ndarray) -> np.ndarray:
    """Returns quaternions (N, 4) of Z-Y-X Euler angles (roll, pitch, yaw) (N, 3)."""
    half = 0.5 * np.asarray(euler, float)
    cr, cp, cy = np.cos(half).T
    sr, sp, sy = np.sin(half).T
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )
