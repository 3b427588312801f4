"""controller_node fuzzed (Hypothesis) for silence, through its topics: whatever
odometry, references, clock steps and e-stops come in, a wrench goes out within SILENCE_S
of node time after every step (the law's command or the safe output), finite and within
the limits."""
import pytest
from controller_harness import ControllerUnderTest
from fuzz_inputs import DT, SATURATION, check_output, odometry, reference, sane_odometry
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

# the law overflows on 1e300-sized inputs: expected, the node must cope
pytestmark = [pytest.mark.filterwarnings('ignore::RuntimeWarning'), pytest.mark.dds]
FUZZ = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])
LIMITS = {'saturation_preset': 'custom', 'saturation': SATURATION}
SILENCE_S = 0.6      # the longest node-clock time without a wrench once the node runs


@FUZZ                   # each example is a sequence of up to 40 steps
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']),
       adaptation=st.sampled_from(['none', 'projection']))
def test_fuzzed_inputs_never_leave_cmd_wrench_silent(ros_context, data, law, adaptation):
    """A random sequence of odometry, reference windows and e-stops (absurd ones
    included) and clock steps, forward and back, published on the node's topics, with
    the node's timers due on its sim clock run after every step: after every step a
    wrench went out within the last SILENCE_S of the node clock (the law's command or
    the safe output), and every wrench is finite and within the limits. Silence fails
    like an absurd value."""
    c = ControllerUnderTest(ros_context, {**LIMITS, 'law': law, 'adaptation': adaptation})
    t_ns = 2 * 10**9
    c.set_clock(t_ns)
    last_out, published = t_ns, 0
    try:
        for step in range(data.draw(st.integers(5, 40))):
            action = data.draw(st.sampled_from(['odom', 'sane', 'sane', 'ref', 'ref', 'step',
                                                'step', 'step', 'estop', 'back']))
            raw = data.draw(st.booleans())     # CDR bytes, as a raw publisher sends them
            if action in ('odom', 'sane'):
                msg = data.draw(odometry(t_ns) if action == 'odom' else sane_odometry(t_ns))
                c.send_odometry(msg, raw)
            elif action == 'ref':
                c.send_reference(data.draw(reference(t_ns)), raw)
            elif action == 'estop':
                c.estop(data.draw(st.booleans()))
            elif action == 'step':
                t_ns += data.draw(st.sampled_from([DT, 5 * DT, 10 * DT, 25 * DT]))
                c.set_clock(t_ns)
            else:                           # a simulation restarted: its time goes back
                t_ns = max(DT, t_ns - data.draw(st.sampled_from([DT, 10**9])))
                c.set_clock(t_ns)
                last_out = min(last_out, t_ns)
            c.take_ready()                  # the timers due, what was sent captured
            check_output(c)
            if len(c.commands) > published:
                published, last_out = len(c.commands), t_ns
            assert t_ns - last_out <= SILENCE_S * 1e9, (
                f'step {step} ({action}): no wrench for {(t_ns - last_out) / 1e9:.2f} s of '
                f'node time; rejected {c.node.rejected}')
    finally:
        c.close()
