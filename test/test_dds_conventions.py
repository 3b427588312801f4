"""The same lockstep run with the plant publishing NED/FRD odometry and with it publishing
REP-103 ENU/FLU odometry (as many vehicle drivers do): the controller converts at its
boundary and answers in the vehicle's body convention, and the physical run is the same."""

import numpy as np
import pytest

from auv_bag.reader import BagReader
from auv_bringup.dds_run import run_dds
from auv_bringup.scenario import SimConfig
from auv_common.testing import next_domain

pytestmark = pytest.mark.dds


def test_ned_and_enu_odometry_give_the_same_physical_run(tmp_path):
    runs = {}
    for convention in ('ned', 'enu'):
        cfg = SimConfig(scenario='paper-circle', plant='body', law='slotine-li',
                        start='reference', duration=5.0,
                        overrides={'plant': {'frame_convention': convention}})
        bag = tmp_path / convention
        result = run_dds(cfg, bag, domain_id=next_domain())
        assert result.ok, (result.status, result.exit_codes, result.logs)
        runs[convention] = result.log
        with BagReader(bag) as reader:        # what went over the wire
            frames_seen = set()
            from auv_bag.reader import decode
            for m in reader.messages():
                if m.topic.endswith('/odom') or m.topic.endswith('/cmd_wrench'):
                    msg = decode(m.type_name, m.data)
                    frames_seen.add(msg.header.frame_id)
            expected = {'odom_ned', 'base_link_frd'} if convention == 'ned' else \
                {'odom', 'base_link'}
            assert frames_seen == expected
    ned, enu = runs['ned'], runs['enu']
    np.testing.assert_array_equal(ned.t_ns, enu.t_ns)
    for name in ('eta', 'eta_d', 'tau_body', 'theta_hat'):
        a, b = getattr(ned, name), getattr(enu, name)
        assert np.max(np.abs(a - b)) <= 1e-9 * max(1.0, np.max(np.abs(a))), name
