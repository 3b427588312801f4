"""Every frame conversion of the project: yaw <-> quaternion, J(psi), world <-> body.

Conventions (marine, as in the paper and Fossen): world frame ``odom_ned`` (x north,
y east, z down), body frame ``base_link_frd`` (x forward, y right, z down). The
laws are 4-DOF: they use the heading psi (the ZYX yaw, a rotation about the down z
axis) and take roll and pitch as zero; the controller refuses odometry and references
whose roll or pitch is beyond its bound (input_checks). Odometry carries the pose in
the world frame and the twist in the body frame (REP-105). Nothing else in the project
converts frames.
"""
from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Iterable, NamedTuple

import numpy as np

WORLD_FRAME = 'odom_ned'
BODY_FRAME = 'base_link_frd'


def wrap_angle(angle: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# The functions that take ``xp`` evaluate elementwise on numpy arrays with
# xp=ARRAY_MATH (one entry per run of a batch); the default, math, is for floats.
# (np.arctan2: numpy 1.x, Jazzy's own, has no np.atan2.)
ARRAY_MATH = SimpleNamespace(sin=np.sin, cos=np.cos, atan2=np.arctan2, asin=np.arcsin)


def yaw_to_quaternion(psi: float, xp=math) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``psi`` about the z axis."""
    half = 0.5 * psi
    return (0.0, 0.0, xp.sin(half), xp.cos(half))


def quaternion_to_yaw(x: float, y: float, z: float, w: float, xp=math) -> float:
    """Yaw of a quaternion (x, y, z, w), wrapped to [-pi, pi].

    Uses the full ZYX formula, so a quaternion with small roll and pitch still gives
    its heading; the quaternion need not be normalised.
    """
    return xp.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rotation_j(psi: float) -> np.ndarray:
    """J(psi) of the 4-DOF model: body velocity nu -> world rate eta'."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0, 0.0],
                     [s, c, 0.0, 0.0],
                     [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def rotate_to_world(psi, vec, xp=math) -> tuple:
    """J(psi) vec, entry by entry, for a 4-vector [x, y, z, yaw]."""
    return cs_to_world(xp.cos(psi), xp.sin(psi), vec)


def rotate_to_body(psi, vec, xp=math) -> tuple:
    """J(psi)^T vec, entry by entry, for a 4-vector [x, y, z, yaw]."""
    return cs_to_body(xp.cos(psi), xp.sin(psi), vec)


def cs_to_world(c, s, vec) -> tuple:
    """:func:`rotate_to_world` from c = cos(psi), s = sin(psi): for a caller that turns
    several vectors by one angle (the batch, where cos of 1000 angles costs ten
    additions)."""
    return (c * vec[0] - s * vec[1], s * vec[0] + c * vec[1], vec[2], vec[3])


def cs_to_body(c, s, vec) -> tuple:
    """:func:`rotate_to_body` from c = cos(psi), s = sin(psi)."""
    return (c * vec[0] + s * vec[1], -s * vec[0] + c * vec[1], vec[2], vec[3])


def body_to_world(psi: float, vec: np.ndarray) -> np.ndarray:
    """J(psi) @ vec for a 4-vector [x, y, z, yaw] (velocity, force, ...)."""
    return np.array(rotate_to_world(psi, vec))


def world_to_body(psi: float, vec: np.ndarray) -> np.ndarray:
    """J(psi)^T @ vec for a 4-vector [x, y, z, yaw]."""
    return np.array(rotate_to_body(psi, vec))


def odometry_fields(eta: np.ndarray, nu: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """The numbers an Odometry message carries for pose ``eta`` and body twist ``nu``.

    Returns (position xyz, orientation xyzw, linear xyz, angular xyz).
    """
    return ((float(eta[0]), float(eta[1]), float(eta[2])),
            yaw_to_quaternion(float(eta[3])),
            (float(nu[0]), float(nu[1]), float(nu[2])),
            (0.0, 0.0, float(nu[3])))


def state_from_odometry(position, orientation, linear, angular) -> tuple[np.ndarray, np.ndarray]:
    """(eta, eta') in the world frame from Odometry numbers (pose world, twist body).

    The inverse of :func:`odometry_fields` followed by J(psi): node and offline run
    both call it, so they see bit-identical states.
    """
    eta, eta_dot = state_values_from_odometry(position, orientation, linear, angular)
    return np.array(eta, dtype=float), np.array(eta_dot, dtype=float)


def state_values_from_odometry(position, orientation, linear, angular
                               ) -> tuple[list[float], tuple[float, ...]]:
    """:func:`state_from_odometry` as floats (eta as a list, eta' as a tuple)."""
    psi = quaternion_to_yaw(*orientation)
    eta = [float(position[0]), float(position[1]), float(position[2]), psi]
    nu = (float(linear[0]), float(linear[1]), float(linear[2]), float(angular[2]))
    return eta, rotate_to_world(psi, nu)


def _floats(a) -> Iterable[float]:
    # tolist(): one call for the floats of an array, not one numpy scalar each
    return a.tolist() if isinstance(a, np.ndarray) else map(float, a)


def reference_fields(eta_d: np.ndarray, eta_d_dot: np.ndarray,
                     eta_d_ddot: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """Numbers of one reference point: (translation, rotation xyzw, velocity linear,
    velocity angular, acceleration linear, acceleration angular), all world frame."""
    x, y, z, psi = _floats(eta_d)
    u, v, w, r = _floats(eta_d_dot)
    du, dv, dw, dr = _floats(eta_d_ddot)
    return ((x, y, z), yaw_to_quaternion(psi), (u, v, w), (0.0, 0.0, r), (du, dv, dw),
            (0.0, 0.0, dr))


def reference_lists_from_fields(translation, rotation, lin_vel, ang_vel, lin_acc,
                                ang_acc) -> tuple[list[float], list[float], list[float]]:
    """(eta_d, eta_d', eta_d'') as lists of floats from the numbers of
    :func:`reference_fields`."""
    return ([float(translation[0]), float(translation[1]), float(translation[2]),
             quaternion_to_yaw(*rotation)],
            [float(lin_vel[0]), float(lin_vel[1]), float(lin_vel[2]), float(ang_vel[2])],
            [float(lin_acc[0]), float(lin_acc[1]), float(lin_acc[2]), float(ang_acc[2])])


def reference_lists_received(eta_d, eta_d_dot, eta_d_ddot
                             ) -> tuple[list[float], list[float], list[float]]:
    """``reference_lists_from_fields(*reference_fields(eta_d, eta_d_dot, eta_d_ddot))``
    for float sequences, the same numbers at a third of the cost: what the controller
    reads from the reference message of that point (only the yaw changes, through its
    quaternion). The offline run samples its reference through this at every step."""
    x, y, z, psi = eta_d
    return ([x, y, z, quaternion_to_yaw(*yaw_to_quaternion(psi))], list(eta_d_dot),
            list(eta_d_ddot))


def reference_arrays_received(eta_d: np.ndarray, eta_d_dot: np.ndarray,
                              eta_d_ddot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`reference_lists_received` of every row of three (N, 4) arrays at once
    (numpy's sine, cosine and arctangent in place of math's), as three (N, 4) arrays."""
    psi = quaternion_to_yaw(*yaw_to_quaternion(eta_d[:, 3], ARRAY_MATH), ARRAY_MATH)
    return np.column_stack((eta_d[:, :3], psi)), eta_d_dot, eta_d_ddot


def reference_from_fields(translation, rotation, lin_vel, ang_vel, lin_acc,
                          ang_acc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(eta_d, eta_d', eta_d'') from the numbers of :func:`reference_fields`."""
    return tuple(np.array(v) for v in reference_lists_from_fields(
        translation, rotation, lin_vel, ang_vel, lin_acc, ang_acc))


# --- ROS (REP-103) ENU/FLU at the boundary ------------------------------------------
# A frame id ending in _ned (world) or _frd (body) is in the marine convention this
# project computes in; any other is taken as REP-103 (ENU world, FLU body) and
# converted here, on the way in and on the way out, for odometry and references alike.
# An attitude is the body's in the world frame's own convention (FRD in NED, FLU in
# ENU); a twist is in its child frame's. Each map is its own inverse, and works entry
# by entry on floats or on numpy columns (a whole reference window at once).

def is_ned(world_frame_id: str) -> bool:
    return world_frame_id.endswith('_ned')


def is_frd(body_frame_id: str) -> bool:
    return body_frame_id.endswith('_frd')


def enu_to_ned(vec) -> tuple:
    """A world-frame vector ENU <-> NED: x_n = y_e, y_n = x_e, z_n = -z_e."""
    return (vec[1], vec[0], -vec[2])


def flu_to_frd(linear, angular) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Body vectors FLU <-> FRD (a rotation by pi about x: y and z change sign)."""
    return ((linear[0], -linear[1], -linear[2]), (angular[0], -angular[1], -angular[2]))


def _quaternion_product(a, b) -> tuple:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


_NED_TO_ENU = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)     # pi about (1, 1, 0)
_FRD_TO_FLU = (1.0, 0.0, 0.0, 0.0)                           # pi about x


def ned_frd_to_enu_flu_quaternion(q) -> tuple:
    """Attitude of an FRD body in NED as the FLU body's in ENU, and back (any roll and
    pitch; a yaw-only psi becomes pi/2 - psi)."""
    return _quaternion_product(_quaternion_product(_NED_TO_ENU, q), _FRD_TO_FLU)


def enu_to_ned_pose(position, orientation) -> tuple[tuple, tuple]:
    """An ENU position and ENU/FLU attitude as NED and NED/FRD (and back)."""
    return enu_to_ned(position), ned_frd_to_enu_flu_quaternion(orientation)


def ned_to_enu_pose(position, orientation) -> tuple[tuple, tuple]:
    """Inverse of :func:`enu_to_ned_pose` (the map is its own inverse)."""
    return enu_to_ned_pose(position, orientation)


class OdometryFields(NamedTuple):
    """What an Odometry carries for the loop, in the convention of its frame ids."""

    stamp_ns: int
    frame_id: str
    child_frame_id: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]      # x, y, z, w
    linear: tuple[float, float, float]
    angular: tuple[float, float, float]


def odometry_to_ned_frd(frame_id: str, child_frame_id: str, position, orientation, linear,
                        angular) -> tuple[tuple, tuple, tuple, tuple]:
    """(position, orientation, linear, angular) of an Odometry in NED world / FRD body,
    from the convention its frame ids say (and back, with the same ids)."""
    if not is_ned(frame_id):
        position, orientation = enu_to_ned_pose(position, orientation)
    if not is_frd(child_frame_id):
        linear, angular = flu_to_frd(linear, angular)
    return position, orientation, linear, angular


def reference_to_ned(frame_id: str, translation, rotation, lin_vel, ang_vel, lin_acc,
                     ang_acc) -> tuple[tuple, ...]:
    """The numbers of a reference point (:func:`reference_fields`, world frame) in NED
    from the convention ``frame_id`` says (and back, with the same id): the pose as an
    odometry pose, every rate and acceleration as a world vector."""
    if is_ned(frame_id):
        return translation, rotation, lin_vel, ang_vel, lin_acc, ang_acc
    return (enu_to_ned(translation), ned_frd_to_enu_flu_quaternion(rotation),
            *(enu_to_ned(v) for v in (lin_vel, ang_vel, lin_acc, ang_acc)))


def euler_to_quaternion(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of ZYX Euler angles (roll ``phi``, pitch ``theta``, yaw
    ``psi``); roll = pitch = 0 gives :func:`yaw_to_quaternion` exactly."""
    if phi == 0.0 and theta == 0.0:
        return yaw_to_quaternion(psi)
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quaternion_to_roll_pitch(x, y, z, w, xp=math) -> tuple:
    """Roll and pitch (ZYX Euler angles) of a unit quaternion (x, y, z, w). A pitch
    beyond 90 degrees reads as roll pi with a pitch below 90, and its heading as turned
    by pi: only the bound on roll and pitch makes the heading meaningful."""
    phi = xp.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sin_theta = 2.0 * (w * y - z * x)
    sin_theta = (np.clip(sin_theta, -1.0, 1.0) if isinstance(sin_theta, np.ndarray)
                 else max(-1.0, min(1.0, sin_theta)))
    return phi, xp.asin(sin_theta)
