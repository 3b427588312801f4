"""prediction.py: the newest state predicted to the time of a command."""
import math

import pytest

from auv_adaptive_control.prediction import NominalModel, StatePredictor, advance_pose
from auv_common.core.frames import rotate_to_world, wrap_angle

MODEL = NominalModel((100.0, 109.0, 125.0, 28.8), (10.0, 0.0, 10.0, 1.8),
                     (222.15, 400.18, 225.76, 11.78))
S = 1_000_000_000


def circle(eta0, u, v, w, r, t):
    """The pose at ``t`` of a constant body twist with r != 0: a circle in x-y (the
    body velocity turns with psi)."""
    psi0, psi = eta0[3], eta0[3] + r * t
    x = eta0[0] + (u * (math.sin(psi) - math.sin(psi0)) + v * (math.cos(psi) - math.cos(psi0))) / r
    y = eta0[1] + (-u * (math.cos(psi) - math.cos(psi0)) + v * (math.sin(psi) - math.sin(psi0))) / r
    return [x, y, eta0[2] + w * t, wrap_angle(psi)]


@pytest.mark.parametrize('r', [0.5, -1.3, 1e-7, 3.0])
def test_constant_twist_pose_is_exact_whatever_the_yaw_rate(r):
    eta0, (u, v, w) = [1.0, -2.0, 3.0, 0.7], (1.2, -0.4, 0.1)
    for t in (0.01, 0.3, 2.0):
        got = advance_pose(eta0, (u, v, w, r), t)
        want = circle(eta0, u, v, w, r, t)
        assert got == pytest.approx(want, abs=1e-9 if abs(r) > 1e-6 else 1e-6)
    # exact, so splitting the horizon changes nothing
    half = advance_pose(advance_pose(eta0, (u, v, w, r), 0.4), (u, v, w, r), 0.6)
    assert half == pytest.approx(advance_pose(eta0, (u, v, w, r), 1.0), abs=1e-12)


def test_straight_line_without_yaw_rate():
    eta0 = [0.0, 0.0, 0.0, math.pi / 2]             # heading east (NED: +y)
    assert advance_pose(eta0, (2.0, 0.0, -0.5, 0.0), 1.5) == pytest.approx(
        [0.0, 3.0, -0.75, math.pi / 2], abs=1e-12)


def balancing_wrench(nu):
    """The body wrench that holds the twist ``nu`` against damping and Coriolis."""
    m, dl, dq = MODEL.mass, MODEL.damping_linear, MODEL.damping_quadratic
    u, v, _, r = nu
    coriolis = (-m[1] * v * r, m[0] * u * r, 0.0, (m[1] - m[0]) * u * v)
    return [coriolis[i] + (dl[i] + dq[i] * abs(nu[i])) * nu[i] for i in range(4)]


def test_a_held_twist_is_predicted_exactly_with_yaw_rotation():
    nu = (0.8, 0.2, -0.1, 0.4)
    eta0 = [5.0, -1.0, 2.0, -2.9]
    eta_dot0 = rotate_to_world(eta0[3], nu)
    p = StatePredictor(MODEL, max_prediction=0.5)
    p.record_command(0, balancing_wrench(nu))
    p.set_sample(S, eta0, eta_dot0)
    eta, eta_dot = p.predict(S + 300_000_000)
    assert eta == pytest.approx(circle(eta0, nu[0], nu[1], nu[2], nu[3], 0.3), abs=1e-9)
    assert eta_dot == pytest.approx(rotate_to_world(eta[3], nu), abs=1e-9)


def test_the_twist_follows_the_commanded_wrench_through_the_model():
    m, d = MODEL.mass[0], MODEL.damping_linear[0]
    model = NominalModel(MODEL.mass, MODEL.damping_linear, (0.0,) * 4)
    p = StatePredictor(model, max_prediction=0.5)
    p.set_sample(0, [0.0] * 4, [0.0] * 4)
    p.record_command(100_000_000, [50.0, 0.0, 0.0, 0.0])   # from 0.1 s on
    eta, eta_dot = p.predict(400_000_000)
    t = 0.3                                               # under the wrench
    u = 50.0 / d * (1.0 - math.exp(-d * t / m))
    x = 50.0 / d * (t - m / d * (1.0 - math.exp(-d * t / m)))
    assert eta_dot[0] == pytest.approx(u, rel=1e-3) and eta[0] == pytest.approx(x, rel=1e-2)
    assert eta_dot[1:] == [0.0, 0.0, 0.0]


def test_the_command_in_force_at_the_stamp_counts_and_zero_before_any():
    p = StatePredictor(MODEL, max_prediction=0.5)
    p.set_sample(S, [0.0] * 4, [0.0] * 4)
    assert p.predict(S + S // 10) == ([0.0] * 4, [0.0] * 4)      # nothing commanded
    p.record_command(S - 1, [100.0, 0.0, 0.0, 0.0])             # in force at the stamp
    p.set_sample(S, [0.0] * 4, [0.0] * 4)
    assert p.predict(S + S // 10)[1][0] > 0.0


def test_the_horizon_is_bounded_and_never_negative():
    p = StatePredictor(MODEL, max_prediction=0.2)
    assert p.predict(S) is None                                # no state yet
    p.set_sample(S, [0.0, 0.0, 0.0, 0.0], rotate_to_world(0.0, (1.0, 0.0, 0.0, 0.0)))
    p.record_command(S, balancing_wrench((1.0, 0.0, 0.0, 0.0)))
    assert p.horizon_s(S + 2 * S) == 0.2
    assert p.predict(S + 2 * S) == p.predict(S + S // 5)
    assert p.predict(S + 2 * S)[0][0] == pytest.approx(0.2, abs=1e-12)
    assert p.horizon_s(S - 1000) == 0.0                       # stamped ahead of the clock
    assert p.predict(S - 1000)[0] == [0.0, 0.0, 0.0, 0.0]


def test_damping_keeps_the_prediction_finite_under_any_wrench():
    p = StatePredictor(MODEL, max_prediction=2.0)
    p.set_sample(0, [0.0] * 4, [0.0] * 4)
    p.record_command(0, [1e6, -1e6, 1e6, 1e6])
    eta, eta_dot = p.predict(2 * S)
    assert all(map(math.isfinite, eta + eta_dot))
