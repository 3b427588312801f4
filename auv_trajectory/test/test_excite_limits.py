"""The excite scenario scaled to a vehicle's limits (excite_within_limits): the reference,
its ramp included, stays within max_speed, max_acceleration, max_yaw_rate and
max_yaw_acceleration at every instant, comes near the binding limit, and keeps the
shape of the design; left off, the design is unchanged."""
from __future__ import annotations

import numpy as np
import pytest

from auv_trajectory.excite import Excite
from auv_trajectory.trajectories import make_trajectory, sample

LIMITS = {'max_speed': 0.4, 'max_acceleration': 0.15, 'max_yaw_rate': 0.3,
          'max_yaw_acceleration': 0.2}


def _peaks(trajectory, duration: float = 900.0, dt: float = 0.1) -> np.ndarray:
    rows = [sample(trajectory, t) for t in np.arange(0.0, duration, dt)]
    return np.array([[np.linalg.norm(r.eta_dot[:3]), np.linalg.norm(r.eta_ddot[:3]),
                      abs(r.eta_dot[3]), abs(r.eta_ddot[3])] for r in rows]).max(axis=0)


@pytest.mark.parametrize('limits', [LIMITS, {**LIMITS, 'max_speed': 0.05},
                                    {**LIMITS, 'max_yaw_acceleration': 2.0}])
def test_within_limits_never_exceeds_them_and_comes_near(limits: dict) -> None:
    scaled = make_trajectory(scenario='excite', excite_within_limits=True, **limits)
    peaks = _peaks(scaled)
    bounds = np.array([limits[k] for k in ('max_speed', 'max_acceleration', 'max_yaw_rate',
                                           'max_yaw_acceleration')])
    assert np.all(peaks <= bounds * (1.0 + 1e-9)), (peaks, bounds)
    # the binding limit of the translation and of the yaw: reached to within the slack
    # of adding every component's peak (they never all peak at once)
    assert max(peaks[0] / bounds[0], peaks[1] / bounds[1]) > 0.4
    assert max(peaks[2] / bounds[2], peaks[3] / bounds[3]) > 0.4


def test_within_limits_keeps_the_shape_of_the_design() -> None:
    design = Excite(amplitude=(1.0, 0.5, 2.0, 1.0))
    scaled = design.within(*LIMITS.values())
    ratios = np.array(scaled.amplitude[:3]) / np.array(design.amplitude[:3])
    assert np.allclose(ratios, ratios[0]) and scaled.frequency == design.frequency
    assert scaled.peak_rates()[1] == pytest.approx(LIMITS['max_acceleration']) or \
        scaled.peak_rates()[0] == pytest.approx(LIMITS['max_speed'])


def test_left_off_the_design_is_unchanged() -> None:
    assert make_trajectory(scenario='excite', **LIMITS).path == Excite()
    assert make_trajectory(scenario='excite', excite_within_limits=True).path != Excite()
