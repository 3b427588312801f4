"""control_rate: the controller at its own rate from the newest predicted state; its
configuration, the gain rule it is given, and the node in-process."""
import math

import numpy as np
import pytest
from rclpy.parameter import Parameter

from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_adaptive_control.gain_rule import gains_for_rate, rule_period_and_delay
from auv_adaptive_control.laws.base import PAPER_K_D, PAPER_LAMBDA
from auv_adaptive_control.rate_monitor import timeout_problem
from auv_common.core import frames

MASS = (100.0, 109.0, 125.0, 28.8)
DAMPING = (10.0, 0.0, 10.0, 1.8)
SLOTINE = {'law': 'slotine-li', 'nominal_mass': list(MASS),
           'nominal_damping_linear': list(DAMPING)}


# --- configuration (pure) -------------------------------------------------------------
def test_default_is_no_control_rate():
    cfg = CONTROLLER_PARAMETERS.build_from({})
    assert cfg.control_rate == 0.0 and cfg.control_period is None
    assert cfg.odom_delay_compensation and cfg.max_prediction == 0.5


@pytest.mark.parametrize('values, reason', [
    ({'control_rate': -1.0}, 'control_rate'),
    ({'control_rate': float('nan')}, 'control_rate'),
    ({'control_rate': 5000.0}, 'control_rate'),
    ({'control_rate': 2.0}, 'not faster than output_timeout 0.3 s'),
    ({'control_rate': 20.0, 'output_timeout': 0.05}, 'not faster than output_timeout'),
    ({'max_prediction': 0.0}, 'max_prediction'),
    ({'max_prediction': 3.0}, 'max_prediction'),
    ({'max_prediction': float('inf')}, 'max_prediction'),
])
def test_bad_control_rate_settings_are_refused_with_the_reason(values, reason):
    with pytest.raises(ValueError, match=reason):
        CONTROLLER_PARAMETERS.build_from(values)


def test_auto_gains_are_for_the_control_rate_and_the_delay_left_after_prediction():
    auto = {**SLOTINE, 'gain_preset': 'auto', 'expected_odom_rate': 5.0,
            'expected_odom_delay': 0.1}
    cfg = CONTROLLER_PARAMETERS.build_from({**auto, 'control_rate': 20.0})
    # the newest state is at most 0.1 + 0.2 s old: within max_prediction, nothing left
    assert (cfg.law.k_d, cfg.law.lam) == gains_for_rate('slotine-li', 0.05, 0.0, MASS,
                                                         PAPER_K_D, PAPER_LAMBDA, DAMPING)
    short = CONTROLLER_PARAMETERS.build_from({**auto, 'control_rate': 20.0,
                                              'max_prediction': 0.25})
    assert short.law.lam == gains_for_rate('slotine-li', 0.05, 0.05, MASS, PAPER_K_D,
                                           PAPER_LAMBDA, DAMPING)[1]
    # without prediction the feedback is as new as the odometry: its rate and delay
    off = CONTROLLER_PARAMETERS.build_from({**auto, 'control_rate': 20.0,
                                            'odom_delay_compensation': False})
    assert off.law.lam == CONTROLLER_PARAMETERS.build_from(auto).law.lam
    assert off.law.lam == gains_for_rate('slotine-li', 0.2, 0.1, MASS, PAPER_K_D,
                                         PAPER_LAMBDA, DAMPING)[1]
    # the control rate alone is enough with prediction; without it the odometry's is
    # needed: no gains (and no command) until it has been measured
    alone = {**SLOTINE, 'gain_preset': 'auto', 'control_rate': 50.0}
    assert CONTROLLER_PARAMETERS.build_from(alone).law.lam == gains_for_rate(
        'slotine-li', 0.02, 0.0, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING)[1]
    waiting = CONTROLLER_PARAMETERS.build_from({**alone, 'odom_delay_compensation': False})
    assert waiting.gains_await_rate and waiting.gains_follow_odometry


def test_rule_period_and_delay():
    assert rule_period_and_delay(0.2, 0.1) == (0.2, 0.1)
    assert rule_period_and_delay(0.2, 0.1, 0.05, True, 0.5) == (0.05, 0.0)
    assert rule_period_and_delay(0.2, 0.4, 0.05, True, 0.5) == pytest.approx((0.05, 0.1))
    assert rule_period_and_delay(0.2, 0.1, 0.05, False, 0.5) == (0.2, 0.1)
    with pytest.raises(ValueError, match='odometry rate'):
        rule_period_and_delay(None, 0.1, 0.05, False, 0.5)


def test_timeouts_with_a_control_rate():
    # commands come at the control rate: output_timeout is not the odometry's concern
    assert timeout_problem(0.4, 0.3, 0.5, control_period=0.05, delay=0.05,
                           stale_timeout=0.5) is None
    assert 'output_timeout' in timeout_problem(0.4, 0.3, 0.5)
    text = timeout_problem(0.4, 0.3, 0.5, control_period=0.05, delay=0.1, stale_timeout=0.5)
    assert 'stale_timeout 0.5 s' in text and 'output_timeout' not in text


# --- the node in-process --------------------------------------------------------------
DT = 10_000_000
MS = 1_000_000


def _node_fixtures():
    from capture_publisher import capture_controller_outputs

    from auv_adaptive_control.controller_node import ControllerNode
    return capture_controller_outputs, ControllerNode


RATE = [Parameter('use_sim_time', value=True), Parameter('autostart', value=True),
        Parameter('estop_listen', value=0.0), Parameter('saturation_preset', value='paper'),
        Parameter('adaptation', value='none'), Parameter('control_rate', value=20.0)]


@pytest.fixture
def rate_node(ros_context):
    capture, ControllerNode = _node_fixtures()
    n = ControllerNode(context=ros_context, parameter_overrides=RATE)
    capture(n)
    yield n
    n.destroy_node()


def window(start_ns, n=300):
    from auv_common.core.reference import ReferenceSample
    from auv_common.ros.messages import reference_message
    points = [ReferenceSample(np.array([0.01 * i, 10.0, 10.0, 1.0]), np.array([1.0, 0, 0, 0]),
                              np.zeros(4)) for i in range(n)]
    return reference_message(start_ns, DT, points, frames.WORLD_FRAME)


def odometry(t_ns, eta=(0.0, 9.0, 9.0, 1.0), nu=(0.5, 0.0, 0.0, 0.1)):
    from nav_msgs.msg import Odometry

    from auv_common.ros.messages import fill_odometry
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames.WORLD_FRAME, frames.BODY_FRAME
    return fill_odometry(msg, t_ns, np.array(eta, float), np.array(nu, float))


def clock(node, t_ns):
    import rclpy
    node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))


def commands(node):
    from auv_common.ros.messages import wrench_vector
    return [wrench_vector(m) for m in node._cmd_pub.messages]


@pytest.mark.dds
def test_commands_come_from_the_newest_state_predicted_to_their_time(rate_node):
    from auv_adaptive_control.controller_core import ControllerCore
    from auv_adaptive_control.prediction import NominalModel, StatePredictor
    from auv_common.ros.messages import reference_window
    node, cfg = rate_node, rate_node.config
    core = ControllerCore(cfg)
    model = NominalModel(cfg.nominal_mass, cfg.nominal_damping_linear,
                         cfg.nominal_damping_quadratic)
    predictor = StatePredictor(model, cfg.max_prediction)
    clock(node, 100 * MS)
    node._on_reference(window(0))
    ref = reference_window(window(0))
    node._on_odom(odometry(0))                     # 100 ms late
    assert node._cmd_pub.messages == []           # the sample adapts, the timer commands
    eta, eta_dot = frames.state_values_from_odometry(*frames.odometry_fields(
        np.array([0.0, 9.0, 9.0, 1.0]), np.array([0.5, 0.0, 0.0, 0.1])))
    core.step_values(0, eta, eta_dot, ref.values_at(0))       # the estimator's step
    predictor.set_sample(0, eta, eta_dot)
    for t in (100 * MS, 150 * MS, 200 * MS):
        clock(node, t)
        node._on_control_tick()
        eta_p, eta_dot_p = predictor.predict(t)
        want = core.command_values(t, eta_p, eta_dot_p, ref.values_at(t))
        predictor.record_command(t, want)
        stamp, tau = commands(node)[-1]
        assert stamp == t
        np.testing.assert_array_equal(tau, want)
    assert eta_p[0] > 0.05                         # it was predicted (0.2 s at 0.5 m/s)
    np.testing.assert_array_equal(node.theta_hat, core.theta_hat)  # only samples adapt
    # a resent sample is not a new one: no command, the estimate does not move
    node._on_odom(odometry(0))
    assert len(commands(node)) == 3
    np.testing.assert_array_equal(node.theta_hat, core.theta_hat)


@pytest.mark.dds
def test_a_stale_state_gives_no_command_and_the_supervisor_goes_stale(rate_node):
    node = rate_node
    clock(node, 0)
    node._on_reference(window(0))
    node._on_odom(odometry(0))
    clock(node, 50 * MS)
    node._on_control_tick()
    assert len(commands(node)) == 1 and node.state == 'ACTIVE'
    # the odometry stops: commands until the state is older than stale_timeout (0.5 s)
    for t in range(100 * MS, 1200 * MS, 50 * MS):
        clock(node, t)
        node._on_reference(window(t))
        node._on_control_tick()
        node._on_safe_output_tick()
    stamps = [s for s, tau in commands(node) if any(tau)]
    assert max(stamps) <= 500 * MS
    assert node.state == 'STALE'
    last = commands(node)[-1]
    assert last[0] > 500 * MS and not any(last[1])           # the safe output: zero


@pytest.mark.dds
def test_the_timer_commands_at_the_control_rate_on_sim_time(rate_node, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    node = rate_node
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    try:
        for k in range(0, 201):                   # 2 s of sim time in 10 ms steps
            t = k * DT
            clock(node, t)
            if k % 10 == 0:
                node._on_reference(window(t))
            if k % 20 == 10:                      # 5 Hz odometry, 100 ms late
                node._on_odom(odometry(t - 100 * MS, eta=(0.001 * k, 9.0, 9.0, 1.0)))
            for _ in range(3):
                ex.spin_once(timeout_sec=0.0)
    finally:
        ex.remove_node(node)
    law = [s for s, tau in commands(node) if any(tau)]
    assert len(law) == len(set(law))
    gaps = np.diff(law)
    # 20 Hz on the node clock from the first command on (spinning 10 ms steps)
    assert len(law) >= 35 and np.all(np.abs(gaps - 50 * MS) <= 10 * MS), gaps
    assert all(math.isfinite(v) for _, tau in commands(node) for v in tau)


def diagnostics(node):
    class Sink:
        messages = []

        def publish(self, msg):
            self.messages.append(msg)
    node._diag_pub = Sink()
    node._publish_diagnostics()
    status = node._diag_pub.messages[-1].status[0]
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.dds
@pytest.mark.parametrize('extra, warning', [
    ([], 'commands at 20 Hz with 0 s of the odometry delay left after prediction '
         '(odometry at 5 Hz, 0.1 s late) are too slow'),
    ([Parameter('odom_delay_compensation', value=False)], 'odometry at 5 Hz, 0.1 s late, is '
                                                          'too slow'),
    ([Parameter('gain_preset', value='auto'), Parameter('expected_odom_rate', value=5.0),
      Parameter('expected_odom_delay', value=0.1)], ''),
])
def test_the_rate_warning_is_for_the_control_rate(ros_context, extra, warning):
    capture, ControllerNode = _node_fixtures()
    n = ControllerNode(context=ros_context, parameter_overrides=RATE + [
        Parameter('law', value='slotine-li')] + extra)
    capture(n)
    try:
        for k in range(12):                        # 5 Hz, 100 ms late
            t = k * 200 * MS
            clock(n, t + 100 * MS)
            n._on_reference(window(t))
            n._on_odom(odometry(t, eta=(0.001 * k, 9.0, 9.0, 1.0)))
        values = diagnostics(n)
        assert float(values['odom_rate_hz']) == pytest.approx(5.0)
        assert values['rate_warning'].startswith(warning) if warning else \
            values['rate_warning'] == '', values['rate_warning']
    finally:
        n.destroy_node()
