"""The laws' parameter vectors and the controller's defaults derive from Table 1
(auv_common.core.vehicle_parameters), in each law's order."""
from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_adaptive_control.laws.paper import PAPER_PARAM_NAMES, PaperLawParams
from auv_adaptive_control.laws.slotine_li import SLOTINE_LI_PARAM_NAMES, SlotineLiParams
from auv_common.core import vehicle_parameters as vp


def test_the_laws_parameter_vectors_are_table_1_in_their_order():
    alpha = dict(zip(PAPER_PARAM_NAMES, vp.PAPER_ALPHA))
    theta = dict(zip(SLOTINE_LI_PARAM_NAMES, vp.PAPER_BODY_THETA))
    for i, axis in enumerate('1234'):
        assert alpha[f'm{axis}{axis}'] == theta[f'm{axis}{axis}'] == vp.MASS[i]
        assert alpha[f'd{axis}{axis}'] == vp.DAMPING_QUADRATIC[i]
    assert [theta[n] for n in ('Xu', 'Yv', 'Zw', 'Nr')] == list(vp.DAMPING_LINEAR)
    assert [theta[n] for n in ('Xuu', 'Yvv', 'Zww', 'Nrr')] == list(vp.DAMPING_QUADRATIC)
    assert len(vp.PAPER_ALPHA) == 8 and len(vp.PAPER_BODY_THETA) == 12


def test_defaults_start_from_half_of_table_1():
    assert PaperLawParams().alpha0 == tuple(0.5 * a for a in vp.PAPER_ALPHA)
    assert SlotineLiParams().theta0 == tuple(0.5 * a for a in vp.PAPER_BODY_THETA)
    defaults = CONTROLLER_PARAMETERS.defaults()
    assert defaults['nominal_mass'] == list(vp.MASS)
    assert defaults['nominal_damping_linear'] == list(vp.DAMPING_LINEAR)
    assert defaults['nominal_damping_quadratic'] == list(vp.DAMPING_QUADRATIC)
