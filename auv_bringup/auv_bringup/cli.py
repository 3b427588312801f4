"""auv-sim: run a scenario offline or over DDS, record it, and end with a short summary
(settle times, errors, forces, the bag and the command to analyse it); its JSON goes to
--summary FILE.json, and to stdout with --json. A --param for a node parameter wins over
the flags that set it.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import signal
import sys
from pathlib import Path
from typing import Any, Sequence

from auv_adaptive_control.adaptation import MODES as ADAPTATION_MODES
from auv_adaptive_control.controller_config import (
    CONTROLLER_PARAMETERS,
    GAMMA_CHOICES,
    MAX_SATURATION,
    SATURATION_PRESETS,
)
from auv_adaptive_control.laws import law_names
from auv_common.core.metrics import summarize
from auv_common.core.outputs import new_directory_problem, output_file_problem
from auv_common.core.timebase import to_ns
from auv_common.ros.ros_domain import domain_id_warning, resolve_domain_id
from auv_sim_plant.config import CLOCK_MODES, PLANT_PARAMETERS
from auv_sim_plant.dynamics6 import VEHICLES
from auv_sim_plant.vehicle import THRUSTER_CHOICES
from auv_trajectory.config import TRAJECTORY_PARAMETERS
from auv_trajectory.scenarios import get_scenario, scenario_names

from . import arguments, progress
from .arguments import (
    DefaultsHelpFormatter,
    OneLineParser,
    UsageError,  # noqa: F401 (config_from_argv raises it)
    node_parameter,
    number,
    numbers,
    spec_range,
)
from .processes import cpu_affinity, loop_batch, permitted_rt_priority
from .run_size import MAX_STEPS, run_size_problem
from .run_summary import summary_lines
from .scenario import GAINS, SIM_PLANTS, STARTS, SimConfig

# --noise POSE,TWIST: the std of x, y, z (m) and u, v, w (m/s); psi and r get 1/10 of it
NOISE_ANGLE_FACTOR = 0.1


def default_duration(scenario: str, trajectory: dict[str, Any], dt: float) -> float:
    """The scenario's own duration, or the end of its path rounded up to the dt grid (a
    scenario that has neither needs --duration)."""
    fixed = getattr(get_scenario(scenario), 'duration', None)
    if fixed is not None:
        return float(fixed)
    traj = TRAJECTORY_PARAMETERS.build_from({**trajectory, 'scenario': scenario}).trajectory
    if traj.end_time is None:
        raise ValueError(f'scenario {scenario!r} has no end and no duration of its own: '
                         'give --duration')
    dt_ns = to_ns(dt)
    if dt_ns <= 0:
        raise ValueError(f'dt must be > 0, got {dt}')
    return math.ceil(to_ns(traj.end_time) / dt_ns) * dt_ns / 1e9


# flags whose value is a comma-separated list that may start with a minus sign
LIST_FLAGS = ('--current', '--current-gm', '--noise', '--noise-pose', '--noise-twist',
              '--mismatch', '--saturation')


def attach_negative_values(argv: Sequence[str]) -> list[str]:
    """``--current -0.1,0,0`` as ``--current=-0.1,0,0`` (arguments.attach_negative_values
    for auv-sim's list flags)."""
    return arguments.attach_negative_values(argv, LIST_FLAGS)


def _saturation(text: str) -> dict[str, Any]:
    """--saturation: a preset name, or X,Y,Z,N (the custom preset), as controller
    parameters."""
    if text in SATURATION_PRESETS:
        return {'saturation_preset': text}
    return {'saturation_preset': 'custom',
            'saturation': numbers(4, low=0.0, high=MAX_SATURATION, low_open=True)(text)}


def _plant(name: str, **kwargs: Any):
    """argparse type of a flag that sets plant parameter ``name``: its declared range."""
    low, high = spec_range(PLANT_PARAMETERS, name)
    return number(low, high, **kwargs)


def _current_gm(text: str) -> list[float]:
    """--current-gm TAU,SIGMA: each in the range of its plant parameter."""
    values = numbers(2)(text)
    for label, name, unit, value in zip(('TAU', 'SIGMA'), ('current_gm_time_constant',
                                                           'current_gm_sigma'),
                                        ('s', 'm/s'), values):
        low, high = spec_range(PLANT_PARAMETERS, name)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f'{label} must be in [{low:g}, {high:g}] {unit}, '
                                             f'got {value:g}')
    return values


def _durations() -> str:
    """Each scenario's default duration, for --duration's help."""
    def one(name: str) -> str:
        fixed = getattr(get_scenario(name), 'duration', None)
        return f'{name} {fixed:g} s' if fixed is not None else f'{name} until its path ends'
    return ', '.join(one(name) for name in scenario_names())


def build_parser(raise_errors: bool = False) -> OneLineParser:
    """auv-sim's parser; a refusal is one line and exit status 2 (or, with
    ``raise_errors``, an arguments.UsageError)."""
    p = OneLineParser(prog='auv-sim', description=__doc__, raise_errors=raise_errors,
                      formatter_class=DefaultsHelpFormatter)
    run = p.add_argument_group('what to run')
    run.add_argument('--scenario', choices=scenario_names(), default='paper-circle',
                     help='the trajectory (docs/control.md)')
    run.add_argument('--plant', choices=SIM_PLANTS, default='paper',
                     help='paper: the paper\'s world-frame model; body: the 4-DOF body-frame '
                     'model; body6: the 6-DOF plant')
    run.add_argument('--law', choices=law_names(), default='paper', help='the control law')
    run.add_argument('--gamma', choices=GAMMA_CHOICES, default='default',
                     help='Gamma preset of the law. default: its own (the paper law: the '
                     'printed one; slotine-li: the recommended one); recommended: positive '
                     'definite; custom: the vector given by --param controller.gamma=[...]')
    run.add_argument('--alpha0',
                     type=number(*spec_range(CONTROLLER_PARAMETERS, 'alpha0_fraction')),
                     default=0.5, metavar='FRACTION',
                     help='initial estimate as a fraction of the true parameters')
    run.add_argument('--start', choices=STARTS, default='origin',
                     help='origin: at rest at eta = 0; reference: at rest at eta_d(0)')
    run.add_argument('--duration', type=_plant('duration', low_open=True, unit='s'),
                     metavar='SECONDS',
                     help=f'simulated time, s (default: the scenario\'s: {_durations()}); '
                     f'at most {MAX_STEPS:,} steps of --dt')
    run.add_argument('--dt', type=_plant('dt', unit='s'), default=0.01, metavar='SECONDS',
                     help='plant step and sample time, s')
    run.add_argument('--blend-time',
                     type=number(*spec_range(TRAJECTORY_PARAMETERS, 'blend_time'), unit='s'),
                     default=None, metavar='SECONDS',
                     help='quintic blend-in of the reference from the start pose, s (0: off; '
                     'default: 30 s for slotine-li and computed-torque starting away from '
                     'the reference, else off)')
    run.add_argument('--param', type=node_parameter, action='append', default=[],
                     metavar='NODE.NAME=V',
                     help='a node parameter (trajectory, plant or controller), e.g. '
                     'plant.current=[0.1,0,0]; repeatable; wins over the flags')
    dist = p.add_argument_group('disturbances (plant; all off by default)')
    dist.add_argument('--current', type=numbers(3), metavar='VX,VY,VZ',
                      help='ocean current, world frame NED, m/s (body plant only); the mean '
                      'of the Gauss-Markov current if --current-gm is given')
    dist.add_argument('--current-gm', type=_current_gm, metavar='TAU,SIGMA',
                      help='first-order Gauss-Markov current: time constant (s) and '
                      'stationary std per axis (m/s)')
    dist.add_argument('--noise', type=numbers(2, low=0.0), metavar='POSE_STD,TWIST_STD',
                      help='white noise on the odometry: std of x, y, z (m) and of u, v, w '
                      '(m/s); psi and r get a tenth of it (rad, rad/s)')
    dist.add_argument('--noise-pose', type=numbers(4, low=0.0), metavar='X,Y,Z,PSI',
                      help='pose noise std per axis (m, rad); overrides --noise\'s pose part')
    dist.add_argument('--noise-twist', type=numbers(4, low=0.0), metavar='U,V,W,R',
                      help='twist noise std per axis (m/s, rad/s); overrides --noise\'s '
                      'twist part')
    dist.add_argument('--mismatch', type=numbers(1, 12, low=0.0, low_open=True),
                      metavar='F|F1,...,F12',
                      help='true plant = nominal x factors on mass (4), linear (4) and '
                      'quadratic damping (4); one number scales all 12')
    dist.add_argument('--seed', type=_plant('seed', integer=True), default=0, metavar='N',
                      help='seed of the current process and the noise')
    ctrl = p.add_argument_group('controller robustness')
    ctrl.add_argument('--saturation', type=_saturation, metavar='paper|vehicle|X,Y,Z,N',
                      help='body-frame wrench limits (N, N m, each > 0): a preset, or custom '
                      'values (default: paper, the paper\'s forces unclipped)')
    ctrl.add_argument('--adaptation', choices=ADAPTATION_MODES, default='none',
                      help='robust modification of the adaptation (none: the paper\'s law as '
                      'printed; the controller node\'s own default is projection)')
    veh = p.add_argument_group('vehicle, thrusters and sensor rates (off by default)')
    veh.add_argument('--vehicle', choices=tuple(VEHICLES), default='paper',
                     help='the 6-DOF plant\'s vehicle (with --plant body6)')
    veh.add_argument('--thrusters', choices=THRUSTER_CHOICES, default='none',
                     help='allocation to this layout and the thruster model in the loop '
                     '(over DDS in lockstep the plant allocates each stamped command; in '
                     'real time allocator_node does; the plant\'s thruster model either way)')
    veh.add_argument('--odom-rate', type=_plant('odom_rate', unit='Hz'), default=0.0,
                     metavar='HZ', help='odometry rate the controller gets, Hz (0: every '
                     'plant step)')
    veh.add_argument('--odom-delay', type=_plant('odom_delay', unit='s'), default=0.0,
                     metavar='SECONDS',
                     help='odometry delay, s (a whole number of plant steps)')
    veh.add_argument('--control-rate',
                     type=number(*spec_range(CONTROLLER_PARAMETERS, 'control_rate'), unit='Hz'),
                     default=0.0, metavar='HZ',
                     help='the controller at its own rate, Hz: commands from the newest '
                     'odometry state predicted to their time (0: each sample answered when '
                     'it arrives; offline a whole number of plant steps; over DDS --clock '
                     'realtime)')
    veh.add_argument('--gains', choices=GAINS, default='default',
                     help='auto: K_D and Lambda by the gain rule for the control rate (or '
                     'the odometry rate when none is given) and the odometry delay left '
                     'after prediction (docs/sensor-rates.md)')
    how = p.add_argument_group('how to run it')
    how.add_argument('--transport', choices=('offline', 'dds'), default='offline',
                     help='offline: one process, no DDS; dds: the nodes as processes over '
                     'DDS, recorded to a bag')
    how.add_argument('--engine', choices=('auto', 'general', 'lean'), default='auto',
                     help='offline: accepted for scripts that pass it; every name runs the '
                     'one offline loop (the ControllerCore as the node runs it, every law)')
    how.add_argument('--clock', choices=CLOCK_MODES, default='lockstep',
                     help='dds: lockstep (the plant steps when the command of the step has '
                     'arrived: the offline numbers) or realtime (the plant steps on the wall '
                     'clock)')
    how.add_argument('--loop-reliability', choices=('auto', 'reliable', 'best_effort'),
                     default='auto',
                     help='dds: what the loop subscriptions of the plant request (the '
                     'controller\'s inputs are best effort always, the recorder\'s reliable; '
                     'publishers stay reliable). auto: best_effort in lockstep (the '
                     'faster; the plant resends what the loop loses), reliable in realtime')
    how.add_argument('--timeout', type=number(0.0, low_open=True, unit='s'), metavar='SECONDS',
                     help='dds: wall-clock limit of the run, s (default: from the run\'s '
                     'length)')
    procs = p.add_argument_group('DDS processes')
    procs.add_argument('--domain-id', type=int, default=None, metavar='N',
                       help='ROS_DOMAIN_ID of the DDS run, 0-232 (default: $ROS_DOMAIN_ID or '
                       '0; 102-214 may collide with Linux ephemeral ports)')
    procs.add_argument('--discovery-range', default='LOCALHOST',
                       choices=('LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT', 'OFF'),
                       help='ROS_AUTOMATIC_DISCOVERY_RANGE of the node processes')
    procs.add_argument('--cpu-affinity', default='auto',
                       metavar='auto|pair|off|NODE=CPU[+CPU],...',
                       help='CPUs of the node processes (Linux). pair: with 2 or more CPUs, '
                       'plant and controller share one, trajectory and recorder the others; '
                       'auto: pair in lockstep, off in realtime; off: the scheduler places '
                       'them; or explicit, e.g. plant=0,controller=0,recorder=1')
    procs.add_argument('--rt-priority', default='auto', metavar='auto|off|1-99',
                       help='SCHED_FIFO priority of plant and controller (Linux; needs root, '
                       'CAP_SYS_NICE or an rtprio limit). auto: 40 in realtime where '
                       'permitted (else a note and normal scheduling), SCHED_BATCH in '
                       'lockstep (a wake-up does not preempt: each finishes its turn); off: '
                       'normal scheduling; a number: that priority, or an error if not '
                       'permitted')
    out = p.add_argument_group('output')
    out.add_argument('--bag', type=Path, metavar='DIR',
                     help='bag directory, new or empty (dds default: bags/<scenario>-<UTC '
                     'time>; offline: a bag of the run is written only when given)')
    out.add_argument('--no-bag', action='store_true', help='dds: keep no bag')
    out.add_argument('--summary', type=Path, metavar='FILE.json',
                     help='write the summary JSON here')
    out.add_argument('--json', action='store_true',
                     help='print the summary JSON instead of the short summary')
    out.add_argument('--quiet', action='store_true',
                     help='print nothing but errors: no summary, no progress line (shown on '
                     'a terminal only)')
    return p


def _disturbances(args: argparse.Namespace) -> dict[str, Any]:
    """SimConfig fields of the disturbance flags that were given."""
    out: dict[str, Any] = {'seed': args.seed}
    if args.current is not None:
        out['current'] = tuple(args.current)
    if args.current_gm is not None:
        out['current_gm_time_constant'], out['current_gm_sigma'] = args.current_gm
    if args.noise is not None:
        pose, twist = args.noise
        out['noise_pose_std'] = (pose, pose, pose, NOISE_ANGLE_FACTOR * pose)
        out['noise_twist_std'] = (twist, twist, twist, NOISE_ANGLE_FACTOR * twist)
    if args.noise_pose is not None:
        out['noise_pose_std'] = tuple(args.noise_pose)
    if args.noise_twist is not None:
        out['noise_twist_std'] = tuple(args.noise_twist)
    if args.mismatch is not None:
        out['mismatch'] = tuple(args.mismatch * 12 if len(args.mismatch) == 1 else args.mismatch)
    return out


def loop_reliability(requested: str, clock: str) -> str:
    """--loop-reliability: 'auto' is best_effort in lockstep (measured 1.1-1.7x the steps
    per second of reliable: no acknowledgements for the writers to handle on the loop's
    CPU; a sample the loop loses is resent by the plant; the recorder subscribes
    reliably in any case, dds_run), reliable in real time (nothing resends there)."""
    if requested != 'auto':
        return requested
    return 'best_effort' if clock == 'lockstep' else 'reliable'


def loop_rt_priority(parser: argparse.ArgumentParser, spec: str, clock: str) -> int | None:
    """--rt-priority as a priority or None; a refusal is an error when a number was
    asked for, a note on stderr under auto (the run goes on with normal scheduling)."""
    try:
        priority, refusal = permitted_rt_priority(spec, clock)
    except ValueError as exc:
        parser.error(f'--rt-priority: {exc}')
    if refusal is None:
        return priority
    if spec != 'auto':
        parser.error(f'--rt-priority: {refusal}')
    print(f'auv-sim: note: plant and controller run without real-time priority: {refusal}',
          file=sys.stderr)
    return None


def config_from_args(args: argparse.Namespace) -> SimConfig:
    overrides: dict[str, dict[str, Any]] = {}
    if args.saturation is not None:
        overrides.setdefault('controller', {}).update(args.saturation)
    if args.adaptation != 'none':
        overrides.setdefault('controller', {})['adaptation'] = args.adaptation
    for node, name, value in args.param:
        overrides.setdefault(node, {})[name] = value
    duration = (args.duration if args.duration is not None else
                default_duration(args.scenario, overrides.get('trajectory', {}), args.dt))
    return SimConfig(scenario=args.scenario, plant=args.plant, law=args.law, gamma=args.gamma,
                     alpha0=args.alpha0, start=args.start, duration=duration, dt=args.dt,
                     clock=args.clock, blend_time=args.blend_time, overrides=overrides,
                     loop_reliability=loop_reliability(args.loop_reliability, args.clock),
                     vehicle=args.vehicle, thrusters=args.thrusters, odom_rate=args.odom_rate,
                     odom_delay=args.odom_delay, gains=args.gains,
                     control_rate=args.control_rate, **_disturbances(args))


class RefusedArgv(ValueError):
    """An auv-sim command line that auv-sim refuses, with the message it would print."""


def refusing_parser() -> argparse.ArgumentParser:
    """:func:`build_parser` whose errors raise :class:`RefusedArgv` instead of printing
    the usage and exiting (for a caller that checks many command lines)."""
    parser = build_parser()

    def refuse(message: str) -> None:
        raise RefusedArgv(message)
    parser.error = refuse                       # type: ignore[method-assign]
    return parser


def offline_config(argv: Sequence[str],
                   parser: argparse.ArgumentParser | None = None) -> SimConfig:
    """The configuration ``auv-sim ARGV`` runs offline, or :class:`RefusedArgv` with
    auv-sim's own message for what it refuses (its parser, then the configuration's
    checks); ``parser``: one from :func:`refusing_parser`, to reuse."""
    args = (parser or refusing_parser()).parse_args(attach_negative_values(list(argv)))
    if args.transport != 'offline':
        raise RefusedArgv(f'--transport {args.transport}: expected an offline run')
    try:
        return config_from_args(args)
    except ValueError as exc:
        raise RefusedArgv(str(exc)) from None


def default_bag_dir(scenario: str) -> Path:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    return Path('bags') / f'{scenario}-{stamp}'


class StopRun(BaseException):
    """SIGINT or SIGTERM during a DDS run: the nodes are stopped, then auv-sim exits."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _stop_on_signal(signum: int, _frame: Any) -> None:
    for s in (signal.SIGINT, signal.SIGTERM):      # a second one waits for the stop
        signal.signal(s, signal.SIG_IGN)
    raise StopRun(signum)


def _run_dds(parser: argparse.ArgumentParser, args: argparse.Namespace, config: SimConfig,
             bag: Path | None) -> tuple[int, dict[str, Any] | None]:
    """The DDS run of ``config``: (exit status, summary or None if there is none)."""
    from .dds_run import run_dds
    try:
        domain = resolve_domain_id(args.domain_id)
    except ValueError as exc:
        parser.error(str(exc))
    warning = domain_id_warning(domain)
    if warning:
        print(f'auv-sim: warning: {warning}', file=sys.stderr)
    try:
        cpus = cpu_affinity(args.cpu_affinity, clock=config.clock)
    except ValueError as exc:
        parser.error(f'--cpu-affinity: {exc}')
    priority = loop_rt_priority(parser, args.rt_priority, config.clock)
    batch = priority is None and loop_batch(args.rt_priority, config.clock)
    if bag is not None and args.bag is None:
        bag.parent.mkdir(exist_ok=True)         # the default's bags/ beside the user
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _stop_on_signal)
    shown = None
    try:
        if progress.wanted(args.quiet):
            shown = progress.SimProgress(domain, config.duration, config.dt)
        result = run_dds(config, bag, domain_id=domain, discovery_range=args.discovery_range,
                         timeout=args.timeout, cpus=cpus, rt_priority=priority,
                         batch=batch,
                         progress=shown.poll if shown is not None else None)
    except StopRun as stop:
        if shown is not None:
            shown.close()
        print(f'auv-sim: stopped by {stop}; the nodes are stopped; {_bag_state(bag)}',
              file=sys.stderr)
        return 128 + stop.signum, None
    if shown is not None:
        shown.close()
    if not result.ok or result.log is None:
        print(f'auv-sim: DDS run {result.status}; exit codes {result.exit_codes}',
              file=sys.stderr)
        for name, tail in result.logs.items():
            if tail.strip():
                print(f'--- {name} (last lines) ---\n{tail}', file=sys.stderr)
        return 1, None
    summary = summarize(result.log)
    summary['run'] = {'wall_time_s': result.wall_time_s,
                      'steps_per_s': summary['samples'] / result.wall_time_s,
                      'summary_s': result.summary_s,
                      'bag': str(result.bag_dir) if result.bag_dir else None,
                      'rt_priority': priority, 'sched_batch': batch,
                      'cpus': {name: sorted(c) for name, c in cpus.items()}}
    return 0, summary


def _run_offline(parser: argparse.ArgumentParser, args: argparse.Namespace,
                 config: SimConfig, bag: Path | None) -> tuple[int, dict[str, Any] | None]:
    """The offline run of ``config`` (its bag written to ``bag`` if given): (exit
    status, summary or None)."""
    from .offline import SimulationDiverged, run_offline
    try:
        log = run_offline(config, engine=args.engine)
    except SimulationDiverged as exc:
        print(f'auv-sim: {exc}', file=sys.stderr)
        return 1, None
    except ValueError as exc:               # a configuration the run refuses
        parser.error(arguments.with_flag(str(exc), args.param))
    summary = summarize(log)
    if bag is not None:
        from .offline_bag import write_offline_bag
        write_offline_bag(config, log, bag)
        summary.setdefault('run', {})['bag'] = str(bag)
    return 0, summary


def _bag_state(bag: Path | None) -> str:
    if bag is None:
        return 'no bag kept (--no-bag)'
    if (bag / 'metadata.yaml').is_file():
        return f'bag (closed) in {bag}'
    if bag.exists():
        return f'bag in {bag} is incomplete: run auv-bag repair {bag}'
    return 'no bag was written'


def checked_run(parser: OneLineParser,
                argv: Sequence[str]) -> tuple[argparse.Namespace, SimConfig, Path | None]:
    """The arguments, the configuration and the bag directory (None: no bag) of a run,
    every argument checked before any work: a value out of its range, a run too large
    for this machine (steps, memory, disk), an output path that cannot be written are
    refused through ``parser.error``, in one line naming the flag."""
    args = parser.parse_args(attach_negative_values(list(argv)))
    if args.bag is not None and args.no_bag:
        parser.error('--bag and --no-bag: give one of them')
    try:
        config = config_from_args(args)
    except ValueError as exc:
        parser.error(arguments.with_flag(str(exc), args.param))
    if args.transport != 'offline' and config.offline_only:
        flags = ', '.join(arguments.FLAG_OF_NAME.get(n, n) for n in config.offline_only)
        parser.error(f'{flags}: offline only in lockstep (--transport offline, or --clock '
                     'realtime)')
    problem = output_file_problem(args.summary)
    if problem:
        parser.error(f'--summary: {problem}')
    if args.transport == 'offline' or args.no_bag:
        bag = args.bag
    else:
        bag = args.bag or default_bag_dir(config.scenario)
    if bag is not None and args.bag is None and not bag.parent.exists():
        problem = new_directory_problem(bag.parent)    # made for the default
    else:
        problem = new_directory_problem(bag)
    if problem:
        parser.error(f'--bag: {problem}')
    problem = run_size_problem(config.duration, config.dt, bag)
    if problem:
        parser.error(problem)
    return args, config, bag


def config_from_argv(argv: Sequence[str]) -> SimConfig:
    """The configuration auv-sim would run for ``argv``, every argument checked as
    auv-sim checks it (arguments.UsageError with its one-line refusal)."""
    return checked_run(build_parser(raise_errors=True), argv)[1]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``auv-sim``: 0, 1 (the run failed), 2 (usage), 128 + signal number
    when stopped by SIGINT (130) or SIGTERM (143), without a traceback."""
    try:
        return _main(argv)
    except KeyboardInterrupt:           # before a DDS run's own handlers (offline runs)
        print('auv-sim: stopped by SIGINT', file=sys.stderr)
        return 128 + signal.SIGINT
    except StopRun as stop:             # after the nodes were stopped
        print(f'auv-sim: stopped by {stop}', file=sys.stderr)
        return 128 + stop.signum


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args, config, bag = checked_run(parser, sys.argv[1:] if argv is None else argv)
    run = _run_offline if args.transport == 'offline' else _run_dds
    status, summary = run(parser, args, config, bag)
    if summary is None:
        return status
    summary['config'] = {**config.as_dict(), 'transport': args.transport}
    text = json.dumps(summary, indent=2)
    if args.summary:
        args.summary.write_text(text + '\n')
    if args.json:
        print(text)
    elif not args.quiet:
        note = ('--no-bag' if args.no_bag else
                'an offline run writes one with --bag DIR')
        print('\n'.join(summary_lines(summary, bag, args.summary, note)))
    return status


if __name__ == '__main__':
    sys.exit(main())
