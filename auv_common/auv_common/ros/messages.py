"""Copies between ROS messages and core types. Numbers only move; every conversion of
frames or angles is in ``frames`` (pure), which the offline run calls the same way."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from auv_common.core import frames
from auv_common.core.frames import OdometryFields
from auv_common.core.reference import ReferenceSample, ReferenceWindow
from auv_common.core.timebase import ns_to_stamp, stamp_to_ns
from auv_common.ros import cdr
from auv_common.ros.cdr import FIELDS, reference_arrays, split_fields

REFERENCE_JOINT = 'base_link'   # the one "joint" of a reference window: the vehicle body


def _xyz(vec, values) -> None:
    vec.x, vec.y, vec.z = values


def _xyzw(q, values) -> None:
    q.x, q.y, q.z, q.w = values


def _wire_odometry(eta: np.ndarray, nu: np.ndarray, frame_id: str, child_frame_id: str,
                   roll_pitch: Sequence[float] | None = None):
    """(position, orientation, linear, angular) to send for NED pose ``eta`` and FRD body
    twist ``nu``: REP-103 ENU / FLU unless the frame ids are *_ned / *_frd.
    ``roll_pitch`` (phi, theta, p, q) of a 6-DOF vehicle goes into the quaternion and the
    angular rate; without it the attitude is yaw only."""
    pos, quat, lin, ang = frames.odometry_fields(eta, nu)
    if roll_pitch is not None:
        phi, theta, p, q = roll_pitch
        quat, ang = frames.euler_to_quaternion(phi, theta, float(eta[3])), (p, q, ang[2])
    return frames.odometry_to_ned_frd(frame_id, child_frame_id, pos, quat, lin, ang)


def fill_odometry(msg: Odometry, t_ns: int, eta: np.ndarray, nu: np.ndarray) -> Odometry:
    """NED pose and FRD body twist into ``msg``, converted to REP-103 ENU / FLU when the
    frame ids the caller set on ``msg`` are not *_ned / *_frd (the inverse of
    :func:`odometry_fields_ned`)."""
    pos, quat, lin, ang = _wire_odometry(eta, nu, msg.header.frame_id, msg.child_frame_id)
    ns_to_stamp(t_ns, msg.header.stamp)
    _xyz(msg.pose.pose.position, pos)
    _xyzw(msg.pose.pose.orientation, quat)
    _xyz(msg.twist.twist.linear, lin)
    _xyz(msg.twist.twist.angular, ang)
    return msg


def odometry_bytes(t_ns: int, eta: np.ndarray, nu: np.ndarray, frame_id: str,
                   child_frame_id: str, roll_pitch: Sequence[float] | None = None) -> bytes:
    """:func:`fill_odometry`, serialised (zero covariances), for a raw publish."""
    pos, quat, lin, ang = _wire_odometry(eta, nu, frame_id, child_frame_id, roll_pitch)
    return cdr.odometry_bytes(t_ns, frame_id, child_frame_id, (*pos, *quat), (*lin, *ang))


def odometry_fields(msg: Odometry | bytes) -> OdometryFields:
    """The fields of an Odometry message or of its CDR bytes (ValueError if the bytes
    are not an Odometry)."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        stamp, frame_id, child, pose, twist = cdr.odometry_values(bytes(msg))
        return OdometryFields(stamp, frame_id, child, pose[:3], pose[3:], twist[:3], twist[3:])
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    return OdometryFields(stamp_to_ns(msg.header.stamp), msg.header.frame_id,
                          msg.child_frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w),
                          (lin.x, lin.y, lin.z), (ang.x, ang.y, ang.z))


def odometry_fields_ned(msg: Odometry | bytes | OdometryFields) -> tuple[tuple[float, ...], ...]:
    """(position, orientation, linear, angular) of ``msg`` in NED world / FRD body,
    converted from REP-103 ENU/FLU if its frame ids are not *_ned / *_frd."""
    f = msg if isinstance(msg, OdometryFields) else odometry_fields(msg)
    return frames.odometry_to_ned_frd(f.frame_id, f.child_frame_id, f.position, f.orientation,
                                      f.linear, f.angular)


def odometry_roll_pitch(msg: Odometry | bytes) -> tuple[float, float]:
    """Roll and pitch (rad) of the FRD body in NED that ``msg`` carries (zero for a
    yaw-only attitude), converted from ENU / FLU unless its world frame is *_ned."""
    return frames.quaternion_to_roll_pitch(*odometry_fields_ned(msg)[1])


def odometry_state(msg: Odometry | bytes) -> tuple[int, np.ndarray, np.ndarray]:
    """(t_ns, eta, eta') in the NED world frame (whatever convention ``msg`` is in)."""
    f = odometry_fields(msg)
    eta, eta_dot = frames.state_from_odometry(*odometry_fields_ned(f))
    return f.stamp_ns, eta, eta_dot


def _wire_reference(s: ReferenceSample, frame_id: str) -> tuple[tuple[float, ...], ...]:
    """The numbers to send for the NED sample ``s``: REP-103 ENU unless ``frame_id`` is
    an *_ned frame."""
    return frames.reference_to_ned(frame_id, *frames.reference_fields(s.eta, s.eta_dot,
                                                                      s.eta_ddot))


def reference_bytes(t0_ns: int, dt_ns: int, samples: Sequence[ReferenceSample],
                    frame_id: str) -> bytes:
    """:func:`reference_message`, serialised (for a raw publish, ~10x cheaper)."""
    return cdr.reference_bytes(t0_ns, dt_ns, [_wire_reference(s, frame_id) for s in samples],
                               frame_id, REFERENCE_JOINT)


def reference_message(t0_ns: int, dt_ns: int, samples: Sequence[ReferenceSample],
                      frame_id: str) -> MultiDOFJointTrajectory:
    """A window of the NED reference samples at t0 + i dt (time_from_start = i dt), in
    REP-103 ENU unless ``frame_id`` is an *_ned frame (the inverse of
    :func:`reference_window`)."""
    msg = MultiDOFJointTrajectory()
    ns_to_stamp(t0_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.joint_names = [REFERENCE_JOINT]
    points = []
    for i, s in enumerate(samples):
        tr, rot, lv, av, la, aa = _wire_reference(s, frame_id)
        transform, vel, acc = Transform(), Twist(), Twist()
        _xyz(transform.translation, tr)
        _xyzw(transform.rotation, rot)
        _xyz(vel.linear, lv)
        _xyz(vel.angular, av)
        _xyz(acc.linear, la)
        _xyz(acc.angular, aa)
        point = MultiDOFJointTrajectoryPoint(transforms=[transform], velocities=[vel],
                                             accelerations=[acc])
        ns_to_stamp(i * dt_ns, point.time_from_start)
        points.append(point)
    msg.points = points
    return msg


def reference_window(msg: MultiDOFJointTrajectory | bytes) -> ReferenceWindow:
    """The samples of a reference message, or of its CDR bytes (a raw subscription,
    parsed by cdr.py), in NED: converted from REP-103 ENU unless the frame id is an *_ned
    frame; ValueError if it is not a valid window (a point without transform, velocity or
    acceleration, a rotation that is not a unit quaternion, a non-finite number, times
    not increasing). Whether its values are plausible is the controller's to check
    (auv_common.core.input_checks, on ``window.fields``)."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        data = bytes(msg)
        t0, fields = reference_arrays(data)
        reader = cdr.CdrReader(data)
        reader.time()
        frame_id = reader.string()
    else:
        t0, fields = stamp_to_ns(msg.header.stamp), _message_arrays(msg)
        frame_id = msg.header.frame_id
    norm = np.sqrt(np.sum(fields['rotation'] ** 2, axis=1))
    bad = ~(np.abs(norm - 1.0) <= 1e-3)                 # also catches NaN
    if bad.any():
        raise ValueError(f'reference rotation quaternion norm {norm[bad][0]:.6g} is not 1')
    if not all(np.isfinite(fields[name]).all() for name in FIELDS):
        raise ValueError('non-finite value in a reference point')
    if not frames.is_ned(frame_id):
        converted = frames.reference_to_ned(frame_id, *(tuple(fields[name].T)
                                                        for name in FIELDS))
        fields = {**fields, **{name: np.column_stack(columns)
                               for name, columns in zip(FIELDS, converted)}}
    times = tuple(t0 + int(t) for t in fields['time_from_start'])
    return ReferenceWindow(times, _WindowSamples(fields), frame_id, fields)


class _WindowSamples(Sequence[ReferenceSample]):
    """The samples of a window, each made when it is looked up (the controller uses one
    or two of a window's 50 per odometry sample) by frames.reference_lists_from_fields,
    as for every other reference."""

    def __init__(self, fields: dict[str, np.ndarray]) -> None:
        self._rows = [fields[name].tolist() for name in FIELDS]

    def __len__(self) -> int:
        return len(self._rows[0])

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        eta, eta_dot, eta_ddot = self.values(i)
        return ReferenceSample(np.array(eta), np.array(eta_dot), np.array(eta_ddot))

    def values(self, i: int) -> tuple[list[float], list[float], list[float]]:
        """Sample i as float lists (ReferenceWindow.values_at)."""
        rows = self._rows
        return frames.reference_lists_from_fields(rows[0][i], rows[1][i], rows[2][i],
                                                  rows[3][i], rows[4][i], rows[5][i])


def _message_arrays(msg: MultiDOFJointTrajectory) -> dict[str, np.ndarray]:
    """The fields of a deserialized window, as cdr.reference_arrays gives them."""
    rows, times = [], []
    for point in msg.points:
        if not (point.transforms and point.velocities and point.accelerations):
            raise ValueError('reference point needs a transform, a velocity and an '
                             'acceleration')
        tr, vel, acc = point.transforms[0], point.velocities[0], point.accelerations[0]
        rows.append((tr.translation.x, tr.translation.y, tr.translation.z,
                     tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w,
                     vel.linear.x, vel.linear.y, vel.linear.z,
                     vel.angular.x, vel.angular.y, vel.angular.z,
                     acc.linear.x, acc.linear.y, acc.linear.z,
                     acc.angular.x, acc.angular.y, acc.angular.z))
        times.append(stamp_to_ns(point.time_from_start))
    return split_fields(np.array(rows, dtype=float).reshape(-1, 19),
                        np.array(times, dtype=np.int64))


def fill_pose(msg: PoseStamped, t_ns: int, eta: np.ndarray) -> PoseStamped:
    ns_to_stamp(t_ns, msg.header.stamp)
    tr, rot, *_ = frames.reference_fields(eta, np.zeros(4), np.zeros(4))
    _xyz(msg.pose.position, tr)
    _xyzw(msg.pose.orientation, rot)
    return msg


def _wire_wrench(tau_body: np.ndarray, frame_id: str):
    """(force, torque) to send for FRD body [X, Y, Z, N] (roll and pitch moments zero):
    FLU unless ``frame_id`` is an *_frd frame."""
    force = (float(tau_body[0]), float(tau_body[1]), float(tau_body[2]))
    torque = (0.0, 0.0, float(tau_body[3]))
    if not frames.is_frd(frame_id):
        force, torque = frames.flu_to_frd(force, torque)
    return force, torque


def fill_wrench(msg: WrenchStamped, t_ns: int, tau_body: np.ndarray) -> WrenchStamped:
    """FRD body [X, Y, Z, N] into a wrench, converted to FLU if ``msg.header.frame_id``
    (set by the caller) is not an *_frd frame."""
    ns_to_stamp(t_ns, msg.header.stamp)
    force, torque = _wire_wrench(tau_body, msg.header.frame_id)
    _xyz(msg.wrench.force, force)
    _xyz(msg.wrench.torque, torque)
    return msg


def wrench_bytes(t_ns: int, tau_body: np.ndarray, frame_id: str) -> bytes:
    """:func:`fill_wrench`, serialised, for a raw publish."""
    return cdr.wrench_bytes(t_ns, frame_id, *_wire_wrench(tau_body, frame_id))


def wrench_fields(msg: WrenchStamped | bytes) -> tuple[int, str, list[float]]:
    """(t_ns, frame_id, FRD body [X, Y, Z, N] as floats) of a wrench message or of its
    CDR bytes (ValueError if the bytes are not a WrenchStamped), in an FRD or (else)
    FLU frame."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        t_ns, frame_id, force, torque = cdr.wrench_values(bytes(msg))
    else:
        f, m = msg.wrench.force, msg.wrench.torque
        t_ns, frame_id = stamp_to_ns(msg.header.stamp), msg.header.frame_id
        force, torque = (f.x, f.y, f.z), (m.x, m.y, m.z)
    if not frames.is_frd(frame_id):
        force, torque = frames.flu_to_frd(force, torque)
    return t_ns, frame_id, [float(force[0]), float(force[1]), float(force[2]),
                            float(torque[2])]


def wrench_vector(msg: WrenchStamped | bytes) -> tuple[int, np.ndarray]:
    """(t_ns, FRD body [X, Y, Z, N]) of a wrench in an FRD or (else) FLU frame."""
    t_ns, _, tau = wrench_fields(msg)
    return t_ns, np.array(tau)


def alpha_hat_message(names: Sequence[str], values: np.ndarray) -> Float64MultiArray:
    """The estimate, its parameter names in the layout's one dimension label
    (comma-separated), so a tool with only the bag knows what each number is."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=','.join(names), size=len(names),
                                          stride=len(names))]
    msg.data = [float(v) for v in values]
    return msg


def alpha_hat_bytes(label: str, values: np.ndarray) -> bytes:
    """:func:`alpha_hat_message`, serialised; ``label`` is the names joined by commas."""
    return cdr.float64_multi_array_bytes(label, [float(v) for v in values])


def alpha_hat_names(msg: Float64MultiArray) -> list[str]:
    return msg.layout.dim[0].label.split(',') if msg.layout.dim else []


def wrench6_of(msg: WrenchStamped) -> np.ndarray:
    """The FRD body wrench [X, Y, Z, K, M, N] of a message in an FRD or (else) FLU frame."""
    f, m = msg.wrench.force, msg.wrench.torque
    force, torque = (f.x, f.y, f.z), (m.x, m.y, m.z)
    if not frames.is_frd(msg.header.frame_id):
        force, torque = frames.flu_to_frd(force, torque)
    return np.array([*force, *torque], dtype=float)


def fill_wrench6(msg: WrenchStamped, wrench6: np.ndarray) -> WrenchStamped:
    """FRD [X, Y, Z, K, M, N] into ``msg``, in the convention of its frame_id."""
    force, torque = tuple(map(float, wrench6[:3])), tuple(map(float, wrench6[3:]))
    if not frames.is_frd(msg.header.frame_id):
        force, torque = frames.flu_to_frd(force, torque)
    (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) = force
    (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = torque
    return msg
