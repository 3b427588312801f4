"""The project's Fast DDS profile: every node process gets it (unless the user set one),
Fast DDS reads it without a parse error (a broken copy is reported), participants
announce every 0.5 s, and with it a reliable writer's last sample is acknowledged within
a node's stop-time wait (node_main.wait_for_acks, 2 s). Without the profile (Fast DDS's
3 s heartbeat) this probe prints False for every other sample: the piggybacked heartbeat
comes with every second one, and a stop after such a sample waits the full time."""
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from auv_bringup.processes import ros_environment
from auv_common.ros.dds_profile import PROFILES_ENV, PROFILES_FILE, with_profile

pytestmark = pytest.mark.dds

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'

SUBSCRIBER = '''
import time, rclpy
from std_msgs.msg import Int32
from auv_common.ros import qos
rclpy.init()
node = rclpy.create_node('ack_sub')
node.create_subscription(Int32, 'ack_probe', lambda m: None, qos.LOOP)
end = time.monotonic() + 40
try:
    while rclpy.ok() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
except Exception:       # SIGTERM from the test: rclpy shuts the context down
    pass
'''

PUBLISHER = '''
import time, rclpy
from rclpy.duration import Duration
from std_msgs.msg import Int32
from auv_common.ros import qos
rclpy.init()
node = rclpy.create_node('ack_pub')
pub = node.create_publisher(Int32, 'ack_probe', qos.LOOP)
end = time.monotonic() + 20
while pub.get_subscription_count() < 1 and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
for i in range(4):
    pub.publish(Int32(data=i))
    print(pub.wait_for_all_acked(Duration(seconds=2.0)), flush=True)
'''


def test_every_node_process_gets_the_profile_unless_one_is_set(domain_id):
    env = ros_environment(domain_id)
    assert env[PROFILES_ENV] == str(PROFILES_FILE) and PROFILES_FILE.is_file()
    period = ET.parse(PROFILES_FILE).getroot().find(
        f'{NS}data_writer/{NS}times/{NS}heartbeatPeriod')
    assert (int(period.findtext(f'{NS}sec')), int(period.findtext(f'{NS}nanosec'))) == \
        (0, 100_000_000)
    # shorter than the heartbeat period: a lost sample is resent after the next heartbeat
    suppression = ET.parse(PROFILES_FILE).getroot().find(
        f'{NS}data_writer/{NS}times/{NS}nackSupressionDuration')
    assert (int(suppression.findtext(f'{NS}sec')),
            int(suppression.findtext(f'{NS}nanosec'))) == (0, 50_000_000)
    assert with_profile({PROFILES_ENV: '/their/profiles.xml'})[PROFILES_ENV] == \
        '/their/profiles.xml'


NODE = '''
import rclpy
rclpy.init()
rclpy.create_node('profile_probe').destroy_node()
rclpy.shutdown()
print('node made', flush=True)
'''


def _node_output(profile, domain_id: int) -> str:
    env = {**ros_environment(domain_id), PROFILES_ENV: str(profile)}
    out = subprocess.run([sys.executable, '-c', NODE], env=env, capture_output=True,
                         text=True, timeout=60, check=False)
    assert out.returncode == 0 and 'node made' in out.stdout, out.stderr
    return out.stdout + out.stderr


def test_fast_dds_reads_the_profile_without_errors_and_participants_announce_often(
        domain_id, tmp_path):
    assert 'XMLPARSER' not in _node_output(PROFILES_FILE, domain_id)
    broken = tmp_path / 'broken.xml'
    broken.write_text(PROFILES_FILE.read_text().replace('<sec>0</sec>', '<secs>0</secs>', 1))
    assert 'XMLPARSER' in _node_output(broken, domain_id)      # what a bad profile shows
    lease = ET.parse(PROFILES_FILE).getroot().find(
        f'{NS}participant/{NS}rtps/{NS}builtin/{NS}discovery_config/{NS}leaseAnnouncement')
    assert (int(lease.findtext(f'{NS}sec')), int(lease.findtext(f'{NS}nanosec'))) == \
        (0, 500_000_000)


def test_last_sample_is_acknowledged_before_the_stop_time_wait_ends(domain_id):
    env = ros_environment(domain_id)
    sub = subprocess.Popen([sys.executable, '-c', SUBSCRIBER], env=env,
                           stdin=subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, '-c', PUBLISHER], env=env, capture_output=True,
                             text=True, timeout=60, check=False)
        assert out.returncode == 0, out.stderr
        assert out.stdout.split() == ['True'] * 4, out.stdout
    finally:
        sub.terminate()
        sub.wait(10)
