"""The Slotine-Li law on the simulated body-frame plant: its Lyapunov function never
increases in the nominal case (the plant is the controller's own model, Table 1)."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_adaptive_control.laws.base import AdaptiveController
from auv_adaptive_control.laws.slotine_li import SlotineLiParams, reference_velocities
from auv_common.core.frames import body_to_world, world_to_body
from auv_common.core.reference import ReferenceSample
from auv_sim_plant.dynamics import PlantParams, rk4_step

PLANT = PlantParams(model='body')
THETA = np.array(SlotineLiParams.theta_of(PLANT.mass, PLANT.damping_linear,
                                          PLANT.damping_quadratic))
M = np.array(PLANT.mass)


def lyapunov(params, theta_hat, eta, eta_dot, ref):
    s, *_ = reference_velocities(eta, eta_dot, ref, np.asarray(params.lam))
    s_b = world_to_body(eta[3], s)
    err = theta_hat - THETA
    g = np.asarray(params.gamma)
    return 0.5 * s_b @ (M * s_b) + 0.5 * np.sum(err[g > 0] ** 2 / g[g > 0])


@settings(max_examples=15, deadline=None)
@given(k_d=st.lists(st.floats(5, 60), min_size=4, max_size=4),
       lam=st.lists(st.floats(0.5, 5), min_size=4, max_size=4),
       gamma=st.floats(1.0, 100.0),
       start=st.lists(st.floats(-0.5, 0.5), min_size=8, max_size=8),
       frac=st.floats(0.3, 1.5))
def test_lyapunov_function_never_increases_in_the_nominal_case(k_d, lam, gamma, start, frac):
    params = SlotineLiParams(k_d=tuple(k_d), lam=tuple(lam), gamma=(gamma,) * 12,
                             theta0=tuple(frac * THETA))
    ctrl = AdaptiveController(params)
    dt_ns, dt = 1_000_000, 1e-3
    x = np.array(start)

    def ref(t):
        return ReferenceSample(
            np.array([math.sin(0.3 * t), math.cos(0.2 * t), 0.1 * t, 0.2 * t]),
            np.array([0.3 * math.cos(0.3 * t), -0.2 * math.sin(0.2 * t), 0.1, 0.2]),
            np.array([-0.09 * math.sin(0.3 * t), -0.04 * math.cos(0.2 * t), 0, 0]))
    v_prev = v0 = None
    for k in range(1500):
        t = k * dt
        eta, nu = x[:4], x[4:]
        eta_dot = body_to_world(eta[3], nu)
        out = ctrl.update(k * dt_ns, eta, eta_dot, ref(t))
        v = lyapunov(params, ctrl.theta_hat, eta, eta_dot, ref(t))
        if v_prev is None:
            v0 = v
        else:
            # V' = -s^T (K_D + D) s <= 0 in continuous time; the zero-order hold and the
            # Euler update add O(dt^2) per step (measured: 10x smaller dt, ~100x smaller);
            # seen up to ~100 dt^2 V(0), bounded here at 1000 dt^2 V(0)
            assert v <= v_prev + 1000 * dt ** 2 * v0 + 1e-12, (k, v, v_prev)
        v_prev = v
        x = rk4_step(x, out.tau, PLANT, dt)
    assert v_prev <= v0
