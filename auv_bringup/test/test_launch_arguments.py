import re
from pathlib import Path

import pytest

from auv_adaptive_control.laws import law_names
from auv_bringup.launch_arguments import controller_arguments

REPO = Path(__file__).resolve().parents[2]
LAUNCH_FILES = [REPO / 'auv_bringup' / 'launch' / 'controller_launch.py',
                REPO / 'auv_bringup' / 'launch' / 'sim_launch.py']


def test_the_law_argument_lists_every_registered_law():
    law = next(a for a in controller_arguments() if a.name == 'law')
    assert law.default == 'paper'
    for name in law_names():
        assert name in law.description


def test_a_default_can_be_replaced_an_unknown_name_is_refused():
    args = {a.name: a for a in controller_arguments(bag_dir='bags/dive')}
    assert args['bag_dir'].default == 'bags/dive'
    assert args['record'].default == 'false'
    with pytest.raises(ValueError, match='not a shared launch argument: bag-dir'):
        controller_arguments(**{'bag-dir': 'x'})


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_files_take_the_shared_arguments_and_declare_none_of_them_again(path):
    text = path.read_text()
    assert 'controller_arguments(' in text
    declared = set(re.findall(r"DeclareLaunchArgument\('([a-z_]+)'", text))
    shared = {a.name for a in controller_arguments()}
    assert declared and not declared & shared, declared & shared
