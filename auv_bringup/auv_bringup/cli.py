"""auv-sim: run a scenario offline or over DDS, record it, print and save its summary.

Disturbances (all off by default, all seeded by --seed): --current (mean ocean current),
--current-gm (Gauss-Markov current around it), --noise / --noise-pose / --noise-twist
(white noise on the published odometry), --mismatch (true plant = nominal x factors).
Controller robustness: --saturation, --adaptation. A --param for the same node parameter
wins over these flags.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import re
import signal
import sys
from pathlib import Path
from typing import Any, Sequence

from auv_adaptive_control.adaptation import MODES as ADAPTATION_MODES
from auv_adaptive_control.controller_config import GAMMA_CHOICES, SATURATION_PRESETS
from auv_adaptive_control.laws import law_names
from auv_common.core.metrics import summarize
from auv_common.core.outputs import missing_parent
from auv_common.core.timebase import to_ns
from auv_common.ros.ros_domain import domain_id_warning, resolve_domain_id
from auv_sim_plant.config import CLOCK_MODES
from auv_sim_plant.dynamics6 import VEHICLES
from auv_sim_plant.vehicle import THRUSTER_CHOICES
from auv_trajectory.config import TRAJECTORY_PARAMETERS
from auv_trajectory.scenarios import get_scenario, scenario_names

from . import progress
from .processes import cpu_affinity, loop_batch, permitted_rt_priority
from .scenario import GAINS, NODES, SIM_PLANTS, STARTS, SimConfig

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
    """``--current -0.1,0,0`` as ``--current=-0.1,0,0``: argparse would take a value that
    starts with a minus and is not a plain number for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in LIST_FLAGS and i + 1 < len(argv) and re.match(r'-\.?\d', argv[i + 1]):
            out.append(f'{argv[i]}={argv[i + 1]}')
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def _floats(*sizes: int):
    """argparse type: comma-separated numbers, as many as one of ``sizes``."""
    def parse(text: str) -> list[float]:
        try:
            values = [float(v) for v in text.split(',')]
        except ValueError:
            values = []
        if len(values) not in sizes or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(
                f'expected {" or ".join(map(str, sizes))} comma-separated finite numbers, '
                f'got {text!r}')
        return values
    return parse


def _saturation(text: str) -> dict[str, Any]:
    """--saturation: a preset name, or X,Y,Z,N (the custom preset), as controller
    parameters."""
    if text in SATURATION_PRESETS:
        return {'saturation_preset': text}
    return {'saturation_preset': 'custom', 'saturation': _floats(4)(text)}


def _param(text: str) -> tuple[str, str, Any]:
    """'node.name=value' with value parsed as JSON (numbers, lists, true/false) or text."""
    try:
        key, raw = text.split('=', 1)
        node, name = key.split('.', 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected NODE.NAME=VALUE, got {text!r}') from None
    if node not in NODES:
        raise argparse.ArgumentTypeError(f'node must be one of {", ".join(NODES)}: {text!r}')
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return node, name, value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='auv-sim', description=__doc__)
    p.add_argument('--scenario', choices=scenario_names(), default='paper-circle')
    p.add_argument('--plant', choices=SIM_PLANTS, default='paper',
                   help='body6: the 6-DOF plant')
    p.add_argument('--law', choices=law_names(), default='paper')
    p.add_argument('--gamma', choices=GAMMA_CHOICES, default='default',
                   help='Gamma preset of the law (default: its own; for the paper law the '
                   'printed one, for slotine-li the recommended one; recommended: positive '
                   'definite; custom: the vector given by --param controller.gamma=[...])')
    p.add_argument('--alpha0', type=float, default=0.5, metavar='FRACTION',
                   help='initial estimate as a fraction of the true parameters')
    p.add_argument('--start', choices=STARTS, default='origin',
                   help='origin: at rest at eta = 0; reference: at rest at eta_d(0)')
    p.add_argument('--duration', type=float, metavar='SECONDS',
                   help='simulated time (default: the paper\'s, 700 s circle, 1500 s spiral; '
                   'helix 700 s, excite 600 s, waypoints and lawnmower: until the path ends)')
    p.add_argument('--dt', type=float, default=0.01, help='plant step and sample time, s')
    p.add_argument('--blend-time', type=float, default=None, metavar='SECONDS',
                   help='quintic blend-in of the reference from the start pose (0: off; '
                   'default: 30 s for slotine-li and computed-torque starting away from '
                   'the reference, else off)')
    dist = p.add_argument_group('disturbances (plant; all off by default)')
    dist.add_argument('--current', type=_floats(3), metavar='VX,VY,VZ',
                      help='ocean current, world frame NED, m/s (body plant only); the mean '
                      'of the Gauss-Markov current if --current-gm is given')
    dist.add_argument('--current-gm', type=_floats(2), metavar='TAU,SIGMA',
                      help='first-order Gauss-Markov current: time constant (s) and '
                      'stationary std per axis (m/s)')
    dist.add_argument('--noise', type=_floats(2), metavar='POSE_STD,TWIST_STD',
                      help='white noise on the odometry: std of x, y, z (m) and of u, v, w '
                      '(m/s); psi and r get a tenth of it (rad, rad/s)')
    dist.add_argument('--noise-pose', type=_floats(4), metavar='X,Y,Z,PSI',
                      help='pose noise std per axis (m, rad); overrides --noise\'s pose part')
    dist.add_argument('--noise-twist', type=_floats(4), metavar='U,V,W,R',
                      help='twist noise std per axis (m/s, rad/s); overrides --noise\'s '
                      'twist part')
    dist.add_argument('--mismatch', type=_floats(1, 12), metavar='F|F1,...,F12',
                      help='true plant = nominal x factors on mass (4), linear (4) and '
                      'quadratic damping (4); one number scales all 12')
    dist.add_argument('--seed', type=int, default=0,
                      help='seed of the current process and the noise (default 0)')
    ctrl = p.add_argument_group('controller robustness')
    ctrl.add_argument('--saturation', type=_saturation, metavar='paper|vehicle|X,Y,Z,N',
                      help='body-frame wrench limits (N, N m, each > 0): a preset, or custom '
                      'values (default: paper, the paper\'s forces unclipped)')
    ctrl.add_argument('--adaptation', choices=ADAPTATION_MODES, default='none',
                      help='robust modification of the adaptation (default: none, the '
                      'paper\'s law as printed; the controller node\'s own default is '
                      'projection)')
    veh = p.add_argument_group('vehicle, thrusters and sensor rates (off by default)')
    veh.add_argument('--vehicle', choices=tuple(VEHICLES), default='paper',
                     help='the 6-DOF plant\'s vehicle (with --plant body6)')
    veh.add_argument('--thrusters', choices=THRUSTER_CHOICES, default='none',
                     help='allocation to this layout and the thruster model in the loop '
                     '(over DDS in lockstep the plant allocates each stamped command; in '
                     'real time allocator_node does; the plant\'s thruster model either way)')
    veh.add_argument('--odom-rate', type=float, default=0.0, metavar='HZ',
                     help='odometry rate the controller gets (0: every plant step)')
    veh.add_argument('--odom-delay', type=float, default=0.0, metavar='SECONDS',
                     help='odometry delay (a whole number of plant steps)')
    veh.add_argument('--control-rate', type=float, default=0.0, metavar='HZ',
                     help='the controller at its own rate: commands from the newest '
                     'odometry state predicted to their time (0: each sample answered when '
                     'it arrives; offline a whole number of plant steps; over DDS --clock '
                     'realtime)')
    veh.add_argument('--gains', choices=GAINS, default='default',
                     help='auto: K_D and Lambda by the gain rule for the control rate (or '
                     'the odometry rate when none is given) and the odometry delay left '
                     'after prediction (docs/sensor-rates.md)')
    p.add_argument('--transport', choices=('offline', 'dds'), default='offline')
    p.add_argument('--engine', choices=('auto', 'general', 'lean'), default='auto',
                   help='offline: accepted for scripts that pass it; every name runs the '
                   'one offline loop (the ControllerCore as the node runs it, every law)')
    p.add_argument('--clock', choices=CLOCK_MODES, default='lockstep')
    p.add_argument('--loop-reliability', choices=('auto', 'reliable', 'best_effort'),
                   default='auto',
                   help='dds: what the loop subscriptions of the plant request (the '
                   'controller\'s inputs are best effort always, the recorder\'s reliable; '
                   'publishers stay reliable). auto (default): best_effort in lockstep (the '
                   'faster; the plant resends what the loop loses), reliable in realtime')
    p.add_argument('--cpu-affinity', default='auto',
                   metavar='auto|pair|off|NODE=CPU[+CPU],...',
                   help='dds: CPUs of the node processes (Linux). pair: with 2 or more '
                   'CPUs, plant and controller share one, trajectory and recorder the '
                   'others; auto (default): pair in lockstep, off in realtime; off: the '
                   'scheduler places them; or explicit, e.g. plant=0,controller=0,recorder=1')
    p.add_argument('--rt-priority', default='auto', metavar='auto|off|1-99',
                   help='dds: SCHED_FIFO priority of plant and controller (Linux; needs '
                   'root, CAP_SYS_NICE or an rtprio limit). auto (default): 40 in realtime '
                   'where permitted (else a note and normal scheduling), SCHED_BATCH in '
                   'lockstep (a wake-up does not preempt: each finishes its turn); '
                   'off: normal scheduling; a number: that priority, or an error if not '
                   'permitted')
    p.add_argument('--bag', type=Path, metavar='DIR',
                   help='bag directory (dds; default bags/<scenario>-<UTC time>)')
    p.add_argument('--no-bag', action='store_true', help='dds: keep no bag')
    p.add_argument('--summary', type=Path, metavar='FILE.json', help='write the summary here')
    p.add_argument('--param', type=_param, action='append', default=[], metavar='NODE.NAME=V',
                   help='extra node parameter, e.g. plant.current=[0.1,0,0] (repeatable)')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS_DOMAIN_ID of the DDS run, 0-232 (default: $ROS_DOMAIN_ID or 0; '
                   '102-214 may collide with Linux ephemeral ports)')
    p.add_argument('--discovery-range', default='LOCALHOST',
                   choices=('LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT', 'OFF'),
                   help='ROS_AUTOMATIC_DISCOVERY_RANGE of the node processes')
    p.add_argument('--timeout', type=float, help='dds: wall-clock limit of the run, s')
    p.add_argument('--quiet', action='store_true',
                   help='do not print the summary, nor the progress line (shown on a '
                   'terminal only)')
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


def _run_dds(parser: argparse.ArgumentParser, args: argparse.Namespace,
             config: SimConfig) -> tuple[int, dict[str, Any] | None]:
    """The DDS run of ``config``: (exit status, summary or None if there is none)."""
    from .dds_run import run_dds
    bag = None if args.no_bag else (args.bag or default_bag_dir(config.scenario))
    if bag is not None and bag.exists() and any(bag.iterdir()):
        parser.error(f'bag directory {bag} exists and is not empty')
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


def _bag_state(bag: Path | None) -> str:
    if bag is None:
        return 'no bag kept (--no-bag)'
    if (bag / 'metadata.yaml').is_file():
        return f'bag (closed) in {bag}'
    if bag.exists():
        return f'bag in {bag} is incomplete: run auv-bag repair {bag}'
    return 'no bag was written'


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
    args = parser.parse_args(attach_negative_values(sys.argv[1:] if argv is None
                                                    else list(argv)))
    try:
        config = config_from_args(args)
    except ValueError as exc:
        parser.error(str(exc))
    if args.transport != 'offline' and config.offline_only:
        parser.error(f'{", ".join(config.offline_only)}: offline only in lockstep '
                     '(--transport offline, or --clock realtime)')
    for flag, path in (('--summary', args.summary), ('--bag', args.bag)):
        problem = missing_parent(path)
        if problem:
            parser.error(f'{flag}: {problem}')
    if args.transport == 'offline':
        from .offline import SimulationDiverged, run_offline
        try:
            summary = summarize(run_offline(config, engine=args.engine))
        except SimulationDiverged as exc:
            print(f'auv-sim: {exc}', file=sys.stderr)
            return 1
        except ValueError as exc:               # a configuration the run refuses
            parser.error(str(exc))
        status = 0
    else:
        status, summary = _run_dds(parser, args, config)
        if summary is None:
            return status
    summary['config'] = {**config.as_dict(), 'transport': args.transport}
    text = json.dumps(summary, indent=2)
    if args.summary:
        args.summary.write_text(text + '\n')
    if not args.quiet:
        print(text)
    return status


if __name__ == '__main__':
    sys.exit(main())
