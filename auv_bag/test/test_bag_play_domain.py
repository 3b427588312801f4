"""auv-bag play checks the ROS domain id before it reads the bag or starts DDS."""
from __future__ import annotations

import pytest

from auv_bag.cli import main as bag_main


@pytest.mark.parametrize('args,env,reason', [
    (['--domain-id', '500'], None, '--domain-id must be 0-232'),
    ([], '900', 'ROS_DOMAIN_ID must be 0-232'),
])
def test_play_refuses_a_bad_domain_before_reading_the_bag(
        tmp_path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        args: list[str], env: str | None, reason: str) -> None:
    if env is not None:
        monkeypatch.setenv('ROS_DOMAIN_ID', env)
    assert bag_main(['play', str(tmp_path / 'no-such-bag'), *args]) == 2
    err = capsys.readouterr().err
    assert reason in err and 'Traceback' not in err
