"""ControllerCore.step_values (the controller node's float path) gives exactly the numbers
of ControllerCore.step (the array path the offline run uses): the same wrench and the
same estimate, bit for bit, sample after sample, for every law and option."""
import math

import numpy as np
import pytest

from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_adaptive_control.controller_core import ControllerCore
from auv_adaptive_control.reference import ReferenceSample

DT_NS = 10_000_000

CONFIGS = {
    'paper law, world force rotated to the body': {'law': 'paper'},
    'paper law, recommended Gamma, world force': {'law': 'paper', 'gamma_preset': 'recommended',
                                                  'inertial_to_body': False},
    'paper law with saturation': {'law': 'paper', 'saturation': [200.0, 200.0, 0.0, 50.0]},
    'paper law with projection': {'law': 'paper', 'adaptation': 'projection'},
    'slotine-li': {'law': 'slotine-li'},
    'pd': {'law': 'pd'},
}


def _samples(n: int, seed: int = 3):
    """States and references of a vehicle loosely tracking a turning path, with yaw
    errors across +-pi so the wrap is exercised."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        t = k * DT_NS / 1e9
        eta_d = [3.0 * math.sin(0.2 * t), 2.0 * t, 1.0, math.pi * math.sin(0.5 * t)]
        ref = ([*eta_d], [0.6 * math.cos(0.2 * t), 2.0, 0.0, 0.5 * math.pi * math.cos(0.5 * t)],
               [-0.12 * math.sin(0.2 * t), 0.0, 0.0, -0.25 * math.pi * math.sin(0.5 * t)])
        eta = [e + 0.5 * w for e, w in zip(eta_d, rng.standard_normal(4).tolist())]
        eta_dot = rng.standard_normal(4).tolist()
        yield k * DT_NS, eta, eta_dot, ref


@pytest.mark.parametrize('name', CONFIGS)
def test_step_values_is_step_bit_for_bit(name):
    config = CONTROLLER_PARAMETERS.build_from(CONFIGS[name])
    on_arrays, on_floats = ControllerCore(config), ControllerCore(config)
    for t_ns, eta, eta_dot, ref in _samples(400):
        expected = on_arrays.step(t_ns, np.array(eta), np.array(eta_dot),
                                  ReferenceSample(*(np.array(v) for v in ref)))
        got = on_floats.step_values(t_ns, eta, eta_dot, ref)
        assert isinstance(got, list) and all(type(v) is float for v in got)
        assert got == expected.tolist(), f'{name} at {t_ns} ns'
        assert on_floats.theta_hat.tolist() == on_arrays.theta_hat.tolist()
    assert on_floats.saturated.tolist() == on_arrays.saturated.tolist()


def test_the_float_path_is_taken_where_it_applies():
    """Only the paper law with unmodified adaptation and no saturation has a float form;
    reconfiguring switches path without losing the estimate's history."""
    paper = CONTROLLER_PARAMETERS.build_from({'law': 'paper'})
    saturated = CONTROLLER_PARAMETERS.build_from({'law': 'paper',
                                                  'saturation': [1e6, 1e6, 1e6, 1e6]})
    core, reference = ControllerCore(paper), ControllerCore(paper)
    assert core._scalar and not ControllerCore(saturated)._scalar
    assert not ControllerCore(CONTROLLER_PARAMETERS.build_from({'law': 'slotine-li'}))._scalar
    for k, (t_ns, eta, eta_dot, ref) in enumerate(_samples(60)):
        if k == 20:
            core.reconfigure(saturated)          # limits never reached: same numbers
            reference.reconfigure(saturated)
        if k == 40:
            core.reconfigure(paper)
            reference.reconfigure(paper)
        got = core.step_values(t_ns, eta, eta_dot, ref)
        expected = reference.step(t_ns, np.array(eta), np.array(eta_dot),
                                  ReferenceSample(*(np.array(v) for v in ref)))
        assert got == expected.tolist()
    assert core._scalar
