"""The law registry: every registered law satisfies the protocol the node, the gain rule,
auv-sim and the batch rely on, and the controller's choices are the registry's."""
import numpy as np
import pytest

from auv_adaptive_control.controller_config import (
    CONTROLLER_PARAMETERS,
    GAMMA_CHOICES,
    nominal_theta,
)
from auv_adaptive_control.gain_rule import loop_gains
from auv_adaptive_control.laws import (
    LawGains,
    all_laws,
    get_law,
    law_names,
    register_law,
    registered,
)
from auv_adaptive_control.laws.base import AdaptiveController
from auv_common.core.reference import ReferenceSample
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS

SPECS = {s.name: s for s in CONTROLLER_PARAMETERS.specs}


def test_the_builtin_laws_in_the_order_of_the_choices():
    # the built-in laws first; a law added beside them comes after
    assert law_names()[:4] == ('paper', 'slotine-li', 'pd', 'computed-torque')
    assert tuple(SPECS['law'].choices) == law_names()
    for law in all_laws():
        assert f'{law.name} ({law.summary})' in SPECS['law'].description
    # every law's presets once, 'default' first and 'custom' (the gamma parameter) last
    presets = {p for law in all_laws() for p in law.gamma_presets}
    assert GAMMA_CHOICES[0] == 'default' and GAMMA_CHOICES[-1] == 'custom'
    assert len(set(GAMMA_CHOICES)) == len(GAMMA_CHOICES)
    assert set(GAMMA_CHOICES) == presets | {'default', 'custom'}
    assert {'paper', 'recommended'} <= presets


@pytest.mark.parametrize('name', law_names())
def test_every_law_builds_what_it_declares(name):
    law = get_law(name)
    theta = law.theta_of(MASS, DAMPING_LINEAR, DAMPING_QUADRATIC)
    assert len(theta) == len(law.param_names)
    config = CONTROLLER_PARAMETERS.build_from({'law': name})
    params = config.law
    assert config.law_name == name and tuple(params.names) == law.param_names
    assert params.frame == law.frame
    assert len(params.gamma) in (0, len(law.param_names)) and len(params.theta0) == len(theta)
    np.testing.assert_allclose(params.theta0, 0.5 * np.array(
        nominal_theta(name, CONTROLLER_PARAMETERS.defaults())))
    ref = ReferenceSample(np.array([1.0, 2.0, 3.0, 0.5]), np.array([0.1, 0.2, 0.0, 0.01]),
                          np.zeros(4))
    out = AdaptiveController(params).update(0, np.zeros(4), np.zeros(4), ref)
    assert out.tau.shape == (4,) and out.theta_rate.shape == (len(theta),)
    kp, kv = loop_gains(name, 10.0, 2.0, 100.0)
    assert (kp, kv) == (20.0, 10.0 + (200.0 if law.momentum_feedback else 0.0))


def test_float_path_is_the_array_path():
    law = get_law('paper')
    assert law.float_path and law.vectorised
    params = CONTROLLER_PARAMETERS.build_from({'law': 'paper'}).law
    eta, eta_dot = [0.3, -0.2, 1.0, 0.4], [0.1, 0.0, -0.1, 0.02]
    ref = ([1.0, 2.0, 3.0, 0.5], [0.1, 0.2, 0.0, 0.01], [0.01, -0.02, 0.0, 0.0])
    tau, rate = params.values(eta, eta_dot, *ref, list(params.theta0))
    out = params.evaluate(np.array(eta), np.array(eta_dot),
                          ReferenceSample(*(np.array(v) for v in ref)), np.array(params.theta0))
    assert tau == out.tau.tolist() and rate == out.theta_rate.tolist()
    assert len(params.parameter_rows) == len(law.param_names)


def test_gamma_presets_come_from_the_law():
    build = CONTROLLER_PARAMETERS.build_from
    assert build({'law': 'paper', 'gamma_preset': 'recommended'}).law.gamma == \
        get_law('paper').gamma_presets['recommended']
    assert build({'law': 'computed-torque', 'gamma_preset': 'custom'}).law.gamma == (0.0,) * 12
    assert build({'law': 'pd', 'gamma_preset': 'paper'}).law.gamma == ()
    with pytest.raises(ValueError, match="gamma_preset 'paper' does not exist for law "
                                         "'slotine-li'; use recommended, default or custom"):
        build({'law': 'slotine-li', 'gamma_preset': 'paper'})


def test_an_unknown_law_is_refused_naming_the_choices():
    with pytest.raises(ValueError, match='law must be one of paper, slotine-li, pd, '
                                         "computed-torque; got 'lqr'"):
        get_law('lqr')
    with pytest.raises(ValueError, match='law must be one of'):
        loop_gains('lqr', 1.0, 1.0, 1.0)


def test_a_second_law_of_a_known_name_is_refused():
    class Impostor:
        name = 'paper'
        frame = 'world'
    with pytest.raises(ValueError, match="law 'paper' is registered already"):
        register_law(Impostor())          # type: ignore[arg-type]
    assert registered()['paper'] is get_law('paper')


def test_a_new_law_module_is_one_registration(monkeypatch):
    """What a new law needs: register it, and the registry, the build chain and the
    gain rule know it (a module in laws/ registers itself when the registry loads)."""
    paper = get_law('paper')

    class Doubled(type(paper)):
        name = 'paper-doubled'
        summary = 'the paper law with twice the gains'

        def build(self, gains: LawGains):
            return super().build(LawGains(tuple(2 * k for k in gains.k_d), gains.lam,
                                          gains.gamma, gains.theta0))

    monkeypatch.setitem(registered(), 'paper-doubled', Doubled())
    assert 'paper-doubled' in law_names()
    config = CONTROLLER_PARAMETERS.build_from({'law': 'paper-doubled'})
    assert config.law.k_d == tuple(2 * k for k in SPECS['k_d'].default)
    assert loop_gains('paper-doubled', 1.0, 1.0, 1.0) == loop_gains('paper', 1.0, 1.0, 1.0)
