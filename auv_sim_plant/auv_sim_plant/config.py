"""Parameters of plant_node and the validated config they build (pure)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.thrusters import ThrusterLayout, layout
from auv_common.core.timebase import seconds, to_ns
from auv_common.core.validation import choice, finite_scalar, finite_vector
from auv_common.ros import topics
from auv_common.ros.topics import LOOP_RELIABILITY

from .disturbances import (
    MAX_SEED,
    NO_MISMATCH,
    DisturbanceParams,
    Disturbances,
    apply_mismatch,
    mismatch_factors,
)
from .dynamics import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS, PLANT_MODELS, PlantParams
from .dynamics6 import VEHICLES
from .sampling import MAX_DELAY_S, sampling_steps
from .thruster_model import MAX_TIME_CONSTANT, ThrusterPlantParams
from .vehicle import four_dof_view

# body6: the 6-DOF vehicle ``vehicle``; the 4-DOF parameters are then its view
NODE_PLANT_MODELS = (*PLANT_MODELS, 'body6')
MAX_TRAIL_LENGTH = 100000

CLOCK_MODES = ('lockstep', 'realtime')
FRAME_CONVENTIONS = ('ned', 'enu')


@dataclass(frozen=True)
class PlantNodeConfig:
    """Everything plant_node needs, validated.

    ``plant`` is the NOMINAL vehicle (the parameters as given); the one integrated is
    :func:`true_plant`, the nominal one scaled by ``mismatch``.
    """

    plant: PlantParams
    dt_ns: int
    clock_mode: str
    initial_pose: tuple[float, ...]
    initial_twist: tuple[float, ...]
    duration_ns: int                 # 0: run until stopped
    min_odom_subscribers: int
    resend_period: float
    command_timeout: float
    disturbances: DisturbanceParams = DisturbanceParams()
    mismatch: tuple[float, ...] = NO_MISMATCH
    max_wrench: float = 1e5          # a command component beyond this is refused
    frame_convention: str = 'ned'    # odometry in odom_ned/base_link_frd, or ENU/FLU
    clock_every: int = 1             # /clock with every this many steps (and every resend)
    loop_reliability: str = 'reliable'   # what the cmd_wrench subscription requests
    vehicle: str | None = None       # the 6-DOF vehicle integrated (model body6), or None
    odom_every: int = 1              # odometry with every this many steps (sampling.py)
    odom_delay_steps: int = 0        # ... reaching the subscribers this many steps late
    trail_length: int = 0            # poses kept on odom/trail; 0: no trail
    recorder_lag_limit: int = 0      # lockstep: odometry samples the recorder may lag
    recorder_timeout: float = 5.0    # wall s without its progress before the plant goes on
    # allocation and the thruster model between the command and the vehicle; None: the
    # wrench is applied exactly
    thrusters: tuple[ThrusterLayout, ThrusterPlantParams] | None = None

    @property
    def steps(self) -> int | None:
        """Number of steps of a finite run (t_N = duration), None if unbounded."""
        return self.duration_ns // self.dt_ns if self.duration_ns else None

    def initial_eta_nu(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.initial_pose), np.array(self.initial_twist)


def _build(v: Mapping[str, Any]) -> PlantNodeConfig:
    model = choice('model', v['model'], NODE_PLANT_MODELS)
    vehicle = choice('vehicle', v['vehicle'], tuple(VEHICLES)) if model == 'body6' else None
    # the 6-DOF vehicle's own x, y, z, yaw view replaces the 4-DOF parameters
    four = (four_dof_view(VEHICLES[vehicle]) if vehicle else
            {k: v[k] for k in ('mass', 'damping_linear', 'damping_quadratic')})
    plant = PlantParams(model='body' if vehicle else model, mass=tuple(four['mass']),
                        damping_linear=tuple(four['damping_linear']),
                        damping_quadratic=tuple(four['damping_quadratic']),
                        current=tuple(v['current']))
    dt_ns = to_ns(finite_scalar('dt', v['dt'], low=0.0, high=1.0, low_open=True))
    if dt_ns <= 0:
        raise ValueError(f'dt must be at least 1 ns, got {v["dt"]}')
    duration_ns = to_ns(finite_scalar('duration', v['duration'], low=0.0))
    if duration_ns % dt_ns:
        raise ValueError(f'duration ({v["duration"]} s) must be a whole number of steps '
                         f'dt ({v["dt"]} s)')
    lag_limit = int(v['recorder_lag_limit'])
    if lag_limit and lag_limit < 2 * topics.RECORDER_PROGRESS_EVERY:
        raise ValueError(f'recorder_lag_limit must be 0 (no wait) or at least '
                         f'{2 * topics.RECORDER_PROGRESS_EVERY} (the recorder reports every '
                         f'{topics.RECORDER_PROGRESS_EVERY} samples), got {lag_limit}')
    if int(v['min_odom_subscribers']) < 0:
        raise ValueError(f'min_odom_subscribers must be >= 0, got {v["min_odom_subscribers"]}')
    disturbances = DisturbanceParams(
        current_gm_time_constant=v['current_gm_time_constant'],
        current_gm_sigma=v['current_gm_sigma'], noise_pose_std=tuple(v['noise_pose_std']),
        noise_twist_std=tuple(v['noise_twist_std']), seed=v['seed'])
    if plant.model == 'paper' and disturbances.gauss_markov:
        raise ValueError('current_gm_sigma must be 0 for the paper model, which has no '
                         f'relative velocity; got {disturbances.current_gm_sigma}')
    if vehicle:
        still = {'current': any(plant.current), 'current_gm_sigma': disturbances.gauss_markov,
                 'mismatch': tuple(v['mismatch']) != NO_MISMATCH}
        if any(still.values()):
            raise ValueError('the 6-DOF plant (model body6) runs without current and '
                             'mismatch; got ' + ', '.join(k for k, on in still.items() if on))
    if vehicle and seconds(dt_ns) > VEHICLES[vehicle].hold_max_dt:
        raise ValueError(f'dt ({v["dt"]} s) is too long for the attitude hold of vehicle '
                         f'{vehicle}, sampled once per step: at most '
                         f'{VEHICLES[vehicle].hold_max_dt:.3g} s')
    odom_every, odom_delay_steps = sampling_steps(v['odom_rate'], v['odom_delay'],
                                                  seconds(dt_ns))
    return PlantNodeConfig(
        thrusters=_thrusters(v), vehicle=vehicle, odom_every=odom_every,
        odom_delay_steps=odom_delay_steps,
        trail_length=int(finite_scalar('trail_length', v['trail_length'], low=0,
                                       high=MAX_TRAIL_LENGTH)),
        plant=plant, dt_ns=dt_ns, clock_mode=choice('clock_mode', v['clock_mode'], CLOCK_MODES),
        initial_pose=finite_vector('initial_pose', v['initial_pose'], 4),
        initial_twist=finite_vector('initial_twist', v['initial_twist'], 4),
        duration_ns=duration_ns, min_odom_subscribers=int(v['min_odom_subscribers']),
        resend_period=finite_scalar('resend_period', v['resend_period'], low=0.0,
                                    low_open=True),
        command_timeout=finite_scalar('command_timeout', v['command_timeout'], low=0.0,
                                      low_open=True),
        disturbances=disturbances, mismatch=mismatch_factors(v['mismatch']),
        max_wrench=finite_scalar('max_wrench', v['max_wrench'], low=0.0, low_open=True),
        frame_convention=choice('frame_convention', v['frame_convention'], FRAME_CONVENTIONS),
        clock_every=int(v['clock_every']), recorder_lag_limit=lag_limit,
        recorder_timeout=finite_scalar('recorder_timeout', v['recorder_timeout'], low=0.0,
                                       low_open=True),
        loop_reliability=choice('loop_reliability', v['loop_reliability'], LOOP_RELIABILITY))


def _thrusters(v: Mapping[str, Any]) -> tuple[ThrusterLayout, ThrusterPlantParams] | None:
    """The layout of ``thrusters`` (a preset or a file) and its imperfections, or None."""
    if not v['thrusters']:
        return None
    lay = layout(v['thrusters'])
    failed = []
    for item in filter(None, (part.strip() for part in v['failed_thrusters'].split(','))):
        if item not in lay.names:
            raise ValueError(f'failed_thrusters: {item!r} is not a thruster of the layout '
                             f'({", ".join(lay.names)})')
        failed.append(lay.names.index(item))
    params = ThrusterPlantParams(time_constant=v['thruster_time_constant'],
                                 failed=tuple(failed))
    return lay, params


def true_plant(cfg: PlantNodeConfig) -> PlantParams:
    """The vehicle actually simulated: the nominal plant scaled by the mismatch factors."""
    return apply_mismatch(cfg.plant, cfg.mismatch)


def make_disturbances(cfg: PlantNodeConfig) -> Disturbances:
    """A fresh disturbance state (current process, noise generator) for one run."""
    return Disturbances(cfg.disturbances, cfg.plant.current, seconds(cfg.dt_ns))


PLANT_PARAMETERS: NodeParameters[PlantNodeConfig] = NodeParameters(
    node_name='plant',
    specs=(
        ParamSpec('model', 'paper', 'paper: decoupled world-frame model of the paper; body: '
                  'J(psi), Coriolis, damping on the current-relative velocity of the 4-DOF '
                  'model; body6: the 6-DOF vehicle `vehicle` (Fossen, restoring forces; roll '
                  'and pitch left to its own stability; mass and damping are then its '
                  'x, y, z, yaw view)', read_only=True, choices=NODE_PLANT_MODELS),
        ParamSpec('vehicle', 'paper', 'the 6-DOF vehicle of model body6', read_only=True,
                  choices=tuple(VEHICLES)),
        ParamSpec('odom_rate', 0.0, 'odometry rate, Hz; 0: with every integration step. '
                  '1/odom_rate must be a whole number of steps dt', read_only=True,
                  low=0.0, high=10000.0),
        ParamSpec('odom_delay', 0.0, 'odometry delay, s: a sample is published this long '
                  'after the state it measures (stamped with that state\'s time); a whole '
                  'number of steps dt', read_only=True, low=0.0, high=MAX_DELAY_S),
        ParamSpec('trail_length', 0, 'poses of the vehicle\'s trail on odom/trail '
                  '(nav_msgs/Path, one pose per odometry sample, oldest dropped); 0: no '
                  'trail', read_only=True, low=0, high=MAX_TRAIL_LENGTH),
        ParamSpec('thrusters', '', 'thruster layout (a preset: bluerov2-heavy, vectored4, or a '
                  'layout YAML file): the wrench goes through allocation and the thruster '
                  'model instead of being applied exactly. realtime: the plant takes '
                  'thrusters/setpoints (allocator_node); lockstep: it allocates each '
                  'stamped cmd_wrench itself (the allocator\'s core) and publishes what '
                  'allocator_node would; empty: the wrench is applied exactly',
                  read_only=True),
        ParamSpec('thruster_time_constant', 0.0, 'first-order lag of each thruster\'s thrust, '
                  's; 0: none', read_only=True, low=0.0, high=MAX_TIME_CONSTANT),
        ParamSpec('failed_thrusters', '', 'names (comma-separated, as in the layout) of '
                  'thrusters that give no thrust whatever they are told: a failure as a '
                  'disturbance; empty: none', read_only=True),
        ParamSpec('mass', list(MASS), 'm11, m22, m33 (kg), m44 (kg m^2), added mass included'),
        ParamSpec('damping_linear', list(DAMPING_LINEAR), 'linear damping Xu, Yv, Zw, Nr'),
        ParamSpec('damping_quadratic', list(DAMPING_QUADRATIC),
                  'quadratic damping Xuu, Yvv, Zww, Nrr'),
        ParamSpec('current', [0.0, 0.0, 0.0], 'ocean current, world frame (NED), m/s; body '
                  'model only; the mean of the Gauss-Markov current if that is on'),
        ParamSpec('current_gm_time_constant', 0.0, 'time constant T of the first-order '
                  'Gauss-Markov current around current, s; 0: constant current',
                  read_only=True, low=0.0, high=1e6),
        ParamSpec('current_gm_sigma', 0.0, 'stationary standard deviation of the '
                  'Gauss-Markov current per world axis, m/s (needs T > 0; body model only)',
                  read_only=True, low=0.0, high=10.0),
        ParamSpec('noise_pose_std', [0.0, 0.0, 0.0, 0.0], 'std of the white noise on the '
                  'published pose x, y, z (m), psi (rad); 0: none', read_only=True),
        ParamSpec('noise_twist_std', [0.0, 0.0, 0.0, 0.0], 'std of the white noise on the '
                  'published body twist u, v, w (m/s), r (rad/s); 0: none', read_only=True),
        ParamSpec('seed', 0, 'seed of the current process and the measurement noise '
                  '(separate streams)', read_only=True, low=0, high=MAX_SEED),
        ParamSpec('mismatch', list(NO_MISMATCH), 'scale factors (> 0) of the true plant on '
                  'mass (4), damping_linear (4), damping_quadratic (4); the controller is '
                  'told the unscaled (nominal) ones'),
        ParamSpec('dt', 0.01, 'integration step (fixed-step RK4), s', read_only=True,
                  low=1e-4, high=1.0),
        ParamSpec('clock_mode', 'lockstep', 'lockstep: step when the command for the current '
                  'step has arrived; realtime: step on the wall clock with the latest command',
                  read_only=True, choices=CLOCK_MODES),
        ParamSpec('initial_pose', [0.0, 0.0, 0.0, 0.0], 'start pose [x, y, z, psi], m and rad',
                  read_only=True),
        ParamSpec('initial_twist', [0.0, 0.0, 0.0, 0.0], 'start body twist [u, v, w, r]',
                  read_only=True),
        ParamSpec('duration', 0.0, 'simulated seconds after which the node exits; 0: never',
                  read_only=True, low=0.0, high=1e7),
        ParamSpec('min_odom_subscribers', 1, 'subscribers on odom (controller, recorder) to '
                  'wait for before the first step, so no sample is lost to discovery',
                  read_only=True, low=0, high=100),
        ParamSpec('recorder_lag_limit', 0, 'lockstep: odometry samples the recorder may be '
                  'behind (by its recorder/progress reports) before the plant waits for it, '
                  'so a run faster than its recording slows down instead of losing samples '
                  'from the bag; 0: never wait', read_only=True, low=0, high=100000),
        ParamSpec('recorder_timeout', 5.0, 'lockstep, recorder_lag_limit > 0: wall seconds '
                  'without a progress report while waiting, after which the plant steps on '
                  'without the recorder (and logs an error once)', read_only=True,
                  low=1e-3, high=600.0),
        ParamSpec('resend_period', 0.25, 'wall seconds without the command for the current '
                  'state (lockstep) or without a first command (realtime, before the clock '
                  'starts) after which the current clock and odometry are sent again',
                  low=1e-3, high=60.0),
        ParamSpec('command_timeout', 0.5, 'realtime: a command older than this (wall s) is '
                  'replaced by zero wrench', low=1e-3, high=60.0),
        ParamSpec('max_wrench', 1e5, 'a command with a force (N) or moment (N m) component '
                  'beyond this in magnitude is refused as absurd: zero wrench is applied '
                  'instead and it is counted', low=1e-3, high=1e9),
        ParamSpec('frame_convention', 'ned', 'odometry frames: ned (odom_ned / base_link_frd, '
                  'marine) or enu (odom / base_link, REP-103 ENU / FLU, as many vehicle '
                  'drivers publish); commands are read in the convention of their frame_id',
                  read_only=True, choices=FRAME_CONVENTIONS),
        # Every /clock message costs a publish here and a Python callback in every node
        # that uses sim time (their TimeSource) plus a bag write: /clock with every step
        # is a third of the loop's messages. The nodes need sim time only for staleness
        # and watchdog checks (timeouts of 0.1 s and more) and for the trajectory node's
        # window timing: it publishes a new window when its clock comes within half a
        # window of the current one's end, so the window still covers every odometry stamp
        # until the next /clock if clock_every <= horizon_steps / 4 (12 with the default
        # 50). An odometry stamp up to clock_every steps ahead of a node's clock is normal.
        ParamSpec('clock_every', 5, '/clock goes out with every clock_every-th step (and '
                  'with every resend); 1: every step. Keep it at most the trajectory node\'s '
                  'horizon_steps / 4', read_only=True, low=1, high=100),
        ParamSpec('loop_reliability', 'reliable', 'reliability the cmd_wrench subscription '
                  'requests: reliable, or best_effort (less CPU at high rates, no '
                  'retransmission; a lost command in lockstep costs one resend_period)',
                  read_only=True, choices=LOOP_RELIABILITY),
    ),
    build=_build,
)
