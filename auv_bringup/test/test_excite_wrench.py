"""The excite trajectory asks the true (Table 1) vehicle for at most 70 % of the actuator
limits of the issue: 200 N surge and sway, 300 N heave, 50 N m yaw."""
import numpy as np

from auv_sim_plant.dynamics import PlantParams, inverse_dynamics
from auv_trajectory.trajectories import make_trajectory, sample

LIMITS = np.array([200.0, 200.0, 300.0, 50.0])


def test_excite_stays_within_70_percent_of_the_actuator_limits():
    p = make_trajectory(scenario='excite')
    plant = PlantParams(model='body')          # Table 1: M nu' + C(nu) nu + D(nu) nu
    taus = np.array([inverse_dynamics(s.eta, s.eta_dot, s.eta_ddot, plant)
                     for s in (sample(p, t) for t in np.arange(0.0, 2000.0, 0.05))])
    peak = np.max(np.abs(taus), axis=0)
    assert np.all(peak <= 0.7 * LIMITS), peak / LIMITS
    assert np.all(peak >= 0.05 * LIMITS), peak / LIMITS    # and it does use them
