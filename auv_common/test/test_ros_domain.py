"""The domain id every tool takes: the option, else $ROS_DOMAIN_ID, else the fallback;
0-232 only (Fast DDS ports), a warning for the ephemeral-port range. No DDS."""
from __future__ import annotations

import pytest

from auv_common.ros.ros_domain import check_domain_id, domain_id_warning, resolve_domain_id


def test_the_option_wins_then_the_environment_then_the_fallback() -> None:
    assert resolve_domain_id(5, {'ROS_DOMAIN_ID': '7'}) == 5
    assert resolve_domain_id(None, {'ROS_DOMAIN_ID': ' 7 '}) == 7
    assert resolve_domain_id(None, {'ROS_DOMAIN_ID': ''}, fallback=42) == 42
    assert resolve_domain_id(None, {}, fallback=42) == 42
    assert resolve_domain_id(None, {}) == 0


@pytest.mark.parametrize('value,reason', [(233, 'must be 0-232'), (-1, 'must be 0-232'),
                                          (500, 'must be 0-232'), ('4x', 'must be an integer'),
                                          ('', 'must be an integer')])
def test_out_of_range_or_not_a_number_is_refused_with_the_reason(value: object,
                                                                 reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        check_domain_id(value, 'ROS_DOMAIN_ID')
    with pytest.raises(ValueError, match=f'ROS_DOMAIN_ID {reason}'):
        resolve_domain_id(None, {'ROS_DOMAIN_ID': str(value) or 'x y'})


def test_edges_and_the_ephemeral_warning() -> None:
    assert check_domain_id(0, 'd') == 0 and check_domain_id(232, 'd') == 232
    assert domain_id_warning(101) is None and domain_id_warning(215) is None
    assert 'ephemeral' in domain_id_warning(102) and 'ephemeral' in domain_id_warning(214)
