"""controller_node fuzzed (Hypothesis) for silence: whatever odometry, references, clock
steps and e-stops come in, a wrench goes out within SILENCE_S of node time after every
step (the law's command or the safe output), finite and within the limits.
In-process, a private Context on domain 33."""
import numpy as np
import pytest
import rclpy
from capture_publisher import CapturePublisher, capture_controller_outputs
from fuzz_inputs import DT, SATURATION, odometry, reference, sane_odometry
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_msgs.msg import Bool

from auv_adaptive_control.controller_node import ControllerNode
from auv_common.ros.messages import wrench_vector

# the law overflows on 1e300-sized inputs: expected, the node must cope
pytestmark = [pytest.mark.filterwarnings('ignore::RuntimeWarning'), pytest.mark.dds]
DOMAIN = 33
FUZZ = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])


def check_output(node):
    for msg in node._cmd_pub.messages:
        m = msg.wrench.torque
        assert m.x == 0.0 and m.y == 0.0
        _, tau = wrench_vector(msg)
        assert np.all(np.isfinite(tau)), tau
        assert np.all(np.abs(tau) <= np.array(SATURATION)), tau
    for msg in node._alpha_pub.messages:
        assert np.all(np.isfinite(msg.data))


@pytest.fixture
def make_node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    nodes = []

    def make(**params):
        overrides = [Parameter('use_sim_time', value=True), Parameter('autostart', value=True),
                     Parameter('estop_listen', value=0.0),     # fed at once
                     Parameter('saturation_preset', value='custom'),
                     Parameter('saturation', value=SATURATION)]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        n = ControllerNode(context=ctx, parameter_overrides=overrides)
        capture_controller_outputs(n)
        n._diag_pub = CapturePublisher()
        nodes.append(n)
        return n
    yield make
    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def set_clock(node, t_ns):
    node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))


SILENCE_S = 0.6      # the longest node-clock time without a wrench once the node runs


def spin_due_timers(executor) -> None:
    """Run the node's timers that are due on its (sim) clock, without waiting."""
    for _ in range(5):
        executor.spin_once(timeout_sec=0.0)


@FUZZ                   # each example is a sequence of up to 40 steps
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']),
       adaptation=st.sampled_from(['none', 'projection']))
def test_fuzzed_inputs_never_leave_cmd_wrench_silent(make_node, data, law, adaptation):
    """A random sequence of odometry, reference windows and e-stops (absurd ones
    included) and clock steps, forward and back, with the node's own timers run on its
    sim clock after every step: after every step a wrench went out within the last
    SILENCE_S of the node clock (the law's command or the safe output), and every
    wrench is finite and within the limits. Silence fails like an absurd value."""
    from rclpy.executors import SingleThreadedExecutor
    node = make_node(law=law, adaptation=adaptation, autostart=True)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    t_ns = 2 * 10**9
    set_clock(node, t_ns)
    last_out, published = t_ns, 0
    try:
        for step in range(data.draw(st.integers(5, 40))):
            action = data.draw(st.sampled_from(['odom', 'sane', 'sane', 'ref', 'ref', 'step',
                                                'step', 'step', 'estop', 'back']))
            raw = data.draw(st.booleans())
            if action in ('odom', 'sane'):
                msg = data.draw(odometry(t_ns) if action == 'odom' else sane_odometry(t_ns))
                node._on_odom(serialize_message(msg) if raw else msg)
            elif action == 'ref':
                ref = data.draw(reference(t_ns))
                node._on_reference(serialize_message(ref) if raw else ref)
            elif action == 'estop':
                node._on_estop(Bool(data=data.draw(st.booleans())))
            elif action == 'step':
                t_ns += data.draw(st.sampled_from([DT, 5 * DT, 10 * DT, 25 * DT]))
                set_clock(node, t_ns)
            else:                           # a simulation restarted: its time goes back
                t_ns = max(DT, t_ns - data.draw(st.sampled_from([DT, 10**9])))
                set_clock(node, t_ns)
                last_out = min(last_out, t_ns)
            spin_due_timers(executor)
            check_output(node)
            if len(node._cmd_pub.messages) > published:
                published, last_out = len(node._cmd_pub.messages), t_ns
            assert t_ns - last_out <= SILENCE_S * 1e9, (
                f'step {step} ({action}): no wrench for {(t_ns - last_out) / 1e9:.2f} s of '
                f'node time; rejected {node.rejected}')
    finally:
        executor.shutdown()
