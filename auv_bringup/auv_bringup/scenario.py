"""A simulation run described once (scenario, plant, law, start, ...), turned into the
parameters of the three nodes. The DDS run hands these to the node processes; the
offline run builds the cores from the very same dicts, so both run one configuration.
"""
from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field
from typing import Any

from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_adaptive_control.laws import get_law
from auv_common.core.validation import choice, finite_scalar, finite_vector
from auv_common.ros.topics import LOOP_RELIABILITY
from auv_sim_plant.config import CLOCK_MODES, PLANT_PARAMETERS, true_plant  # noqa: F401 (re-exported)
from auv_sim_plant.disturbances import NO_MISMATCH, mismatch_factors
from auv_sim_plant.dynamics import PLANT_MODELS
from auv_sim_plant.dynamics6 import VEHICLES
from auv_sim_plant.sampling import sampling_steps, steps_of
from auv_sim_plant.vehicle import THRUSTER_CHOICES
from auv_trajectory.config import TRAJECTORY_PARAMETERS
from auv_trajectory.scenarios import scenario_names
from auv_trajectory.trajectories import sample

STARTS = ('origin', 'reference')
DEFAULT_BLEND_TIME = 30.0      # s, see SimConfig.blend_time
NODES = ('trajectory', 'plant', 'controller')
# the controller's presets of the paper reproduction (its node defaults are the vehicle's)
PAPER_REPRODUCTION = {'saturation_preset': 'paper', 'adaptation': 'none'}
# the plants of a run: the plant node's models, and the 6-DOF body plant (offline only)
SIM_PLANTS = (*PLANT_MODELS, 'body6')
GAINS = ('default', 'auto')


@dataclass(frozen=True)
class SimConfig:
    scenario: str = 'paper-circle'
    plant: str = 'paper'
    law: str = 'paper'
    gamma: str = 'default'
    alpha0: float = 0.5
    start: str = 'origin'
    duration: float = 700.0
    dt: float = 0.01
    clock: str = 'lockstep'
    # None: the default, a 30 s blend-in when a body-frame law (slotine-li,
    # computed-torque) starts away from the reference (its large Lambda turns a start
    # error into huge reference velocities, docs/control.md 4); 0 otherwise
    blend_time: float | None = None
    # disturbances (plant parameters of the same names; all off by default)
    current: tuple[float, ...] = (0.0, 0.0, 0.0)        # world (NED), m/s: mean current
    current_gm_time_constant: float = 0.0               # s; 0: constant current
    current_gm_sigma: float = 0.0                       # m/s per axis
    noise_pose_std: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    noise_twist_std: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    mismatch: tuple[float, ...] = NO_MISMATCH           # true = nominal x factor
    seed: int = 0
    # what the loop's subscriptions request (plant, recorder; qos.subscription; the
    # controller's inputs are best effort always)
    loop_reliability: str = 'reliable'
    # extra node parameters: {'plant': {'current': [...]}, ...}
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    # vehicles as people run them (all off by default): the 6-DOF plant's vehicle,
    # thrusters in the loop (over DDS in lockstep the plant allocates, in real time
    # allocator_node does), odometry at a sensor's
    # rate (Hz, 0: every step) and delay (s), and the controller's gains (auto: the gain
    # rule for that rate and delay)
    vehicle: str = 'paper'
    thrusters: str = 'none'
    odom_rate: float = 0.0
    odom_delay: float = 0.0
    gains: str = 'default'
    # the controller at its own rate (Hz, controller parameter control_rate; 0: it
    # answers each odometry sample); offline a whole number of plant steps
    control_rate: float = 0.0

    def __post_init__(self) -> None:
        choice('scenario', self.scenario, scenario_names())
        choice('plant', self.plant, SIM_PLANTS)
        choice('vehicle', self.vehicle, tuple(VEHICLES))
        choice('thrusters', self.thrusters, THRUSTER_CHOICES)
        choice('gains', self.gains, GAINS)
        sampling_steps(self.odom_rate, self.odom_delay, self.dt)
        finite_scalar('control_rate', self.control_rate, low=0.0, high=1.0 / self.dt)
        if self.control_rate:
            steps_of('the control period 1/control_rate', 1.0 / self.control_rate, self.dt)
        if self.vehicle != 'paper' and self.plant != 'body6':
            raise ValueError(f'vehicle {self.vehicle!r} needs the 6-DOF plant (plant body6)')
        choice('start', self.start, STARTS)
        choice('clock', self.clock, CLOCK_MODES)
        choice('loop_reliability', self.loop_reliability, LOOP_RELIABILITY)
        finite_scalar('alpha0', self.alpha0, low=0.0)
        finite_scalar('duration', self.duration, low=0.0, low_open=True)
        finite_scalar('dt', self.dt, low=0.0, low_open=True)
        if self.blend_time is not None:
            finite_scalar('blend_time', self.blend_time, low=0.0)
        for name, size in (('current', 3), ('noise_pose_std', 4), ('noise_twist_std', 4)):
            object.__setattr__(self, name, finite_vector(name, getattr(self, name), size))
        object.__setattr__(self, 'mismatch', mismatch_factors(self.mismatch))
        if self.plant == 'body6':
            still = {'current': any(self.current), 'current_gm_sigma': self.current_gm_sigma,
                     'mismatch': self.mismatch != NO_MISMATCH}
            if any(still.values()):
                raise ValueError('the 6-DOF plant runs without current and mismatch; got '
                                 + ', '.join(k for k, v in still.items() if v))
        for node in self.overrides:
            choice('override node', node, NODES)
        # a copy, so that the caller's dict changing later cannot change this configuration
        object.__setattr__(self, 'overrides', copy.deepcopy(self.overrides))
        # every node refuses what it would refuse at start; the cores are frozen, so
        # they are kept (a batch of a thousand runs would build each twice)
        object.__setattr__(self, '_cores', self.parameters_and_cores()[1])

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def vehicle_options(self) -> list[str]:
        """The vehicle, thruster and sensor-rate options set (empty by default)."""
        return [name for name, on in (('plant body6', self.plant == 'body6'),
                                      ('thrusters', self.thrusters != 'none'),
                                      ('odom_rate', self.odom_rate > 0.0),
                                      ('odom_delay', self.odom_delay > 0.0),
                                      ('control_rate', self.cores()[2].control_rate > 0.0))
                if on]

    @property
    def offline_only(self) -> list[str]:
        """The options set that only the offline run simulates (empty by default), in
        lockstep: a control rate, whose commands carry their own time, not the stamp of
        the sample a lockstep step waits for."""
        if self.clock != 'lockstep':
            return []
        return ['control_rate'] if self.cores()[2].control_rate > 0.0 else []

    @property
    def effective_blend_time(self) -> float:
        if self.blend_time is not None:
            return float(self.blend_time)
        away = self.start != 'reference'
        return DEFAULT_BLEND_TIME if away and get_law(self.law).frame == 'body' else 0.0

    def node_parameters(self) -> dict[str, dict[str, Any]]:
        """Parameter values of each node (only those that differ from defaults + all
        that the configuration sets), validated by each node's own spec."""
        return self.parameters_and_cores()[0]

    def cores(self) -> tuple[Any, Any, Any]:
        """The validated configs (trajectory, plant, controller) the nodes build from
        :meth:`node_parameters`."""
        return self._cores

    def parameters_and_cores(self) -> tuple[dict[str, dict[str, Any]], tuple[Any, Any, Any]]:
        """(:meth:`node_parameters`, :meth:`cores`), built once."""
        traj = {'scenario': self.scenario, 'dt': self.dt, 'blend_time': self.effective_blend_time,
                **self.overrides.get('trajectory', {})}
        path_start = TRAJECTORY_PARAMETERS.build_from({**traj, 'blend_time': 0.0})
        pose0 = ([0.0, 0.0, 0.0, 0.0] if self.start == 'origin'
                 else [float(v) for v in sample(path_start.trajectory, 0.0).eta])
        traj.setdefault('blend_from', pose0)
        qos = ({} if self.loop_reliability == 'reliable'
               else {'loop_reliability': self.loop_reliability})
        # the 6-DOF plant: the plant node's parameters are its 4-DOF view (what the
        # controller is told); the offline run integrates the 6-DOF vehicle itself
        six = ({'model': 'body6', 'vehicle': self.vehicle} if self.plant == 'body6'
               else {'model': self.plant})
        six.update({k: v for k, v in (('odom_rate', self.odom_rate),
                                      ('odom_delay', self.odom_delay)) if v})
        if self.thrusters != 'none':
            six['thrusters'] = self.thrusters
        plant = {**six, 'dt': self.dt, 'duration': self.duration,
                 'clock_mode': self.clock, 'initial_pose': pose0, **qos,
                 **self._disturbance_parameters(), **self.overrides.get('plant', {})}
        plant_core = PLANT_PARAMETERS.build_from(plant)
        plant_cfg = plant_core.plant
        # a simulation starts commanding at once (autostart) and reproduces the paper
        # unless told otherwise: its limits (no clipping) and its law as printed
        given = self.overrides.get('controller', {})
        presets = {**PAPER_REPRODUCTION,      # limits given: they are the custom preset
                   **({'saturation_preset': 'custom'} if 'saturation' in given else {})}
        controller = {'autostart': True, **presets,
                      'law': self.law, 'gamma_preset': self.gamma,
                      'alpha0_fraction': self.alpha0,
                      'nominal_mass': list(plant_cfg.mass),
                      'nominal_damping_linear': list(plant_cfg.damping_linear),
                      'nominal_damping_quadratic': list(plant_cfg.damping_quadratic),
                      **given}
        if self.control_rate:
            controller['control_rate'] = self.control_rate
        if self.gains == 'auto':        # the controller applies the gain rule itself
            controller.update({'gain_preset': 'auto',
                               'expected_odom_rate': self.odom_rate or 1.0 / self.dt,
                               'expected_odom_delay': self.odom_delay})
        params = {'trajectory': traj, 'plant': plant, 'controller': controller}
        cores = (TRAJECTORY_PARAMETERS.build_from(traj), plant_core,
                 CONTROLLER_PARAMETERS.build_from(controller))
        return params, cores

    def _disturbance_parameters(self) -> dict[str, Any]:
        """The plant parameters of the disturbances that are not at their defaults (so a
        configuration without disturbances gives the node parameters it always gave)."""
        values = {'current': list(self.current),
                  'current_gm_time_constant': self.current_gm_time_constant,
                  'current_gm_sigma': self.current_gm_sigma,
                  'noise_pose_std': list(self.noise_pose_std),
                  'noise_twist_std': list(self.noise_twist_std),
                  'mismatch': list(self.mismatch), 'seed': self.seed}
        defaults = PLANT_PARAMETERS.defaults()
        return {k: v for k, v in values.items() if v != defaults[k]}


def true_parameters(law: str, plant) -> list[float]:
    """The parameter vector of ``law`` for a vehicle with ``plant``'s parameters."""
    return get_law(law).theta_of(plant.mass, plant.damping_linear, plant.damping_quadratic)


def parameter_names(law: str) -> tuple[str, ...]:
    return get_law(law).param_names
