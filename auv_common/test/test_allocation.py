"""Thruster layouts and the allocation: presets, validation, exact reproduction inside
the achievable set, limits and direction outside it."""
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_common.core.allocation import Allocator, controller_wrench6, largest_feasible_multiple
from auv_common.core.thrusters import PRESETS, Thruster, ThrusterLayout, layout, layout_from_mapping

C45 = math.sqrt(0.5)


def without_dead_band(lay: ThrusterLayout) -> ThrusterLayout:
    return dataclasses.replace(lay, thrusters=tuple(dataclasses.replace(t, dead_band=0.0)
                                                    for t in lay.thrusters))


LAYOUTS = {name: layout(name) for name in PRESETS}
ALLOCATORS = {name: Allocator(without_dead_band(lay)) for name, lay in LAYOUTS.items()}
unit = st.floats(-1.0, 1.0, allow_nan=False)


def test_presets_reach_their_dof():
    heavy, vec4 = LAYOUTS['bluerov2-heavy'], LAYOUTS['vectored4']
    assert len(heavy.thrusters) == 8 and heavy.dofs == ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
    assert np.linalg.matrix_rank(heavy.matrix) == 6
    assert len(vec4.thrusters) == 6 and vec4.dofs == ('x', 'y', 'z', 'yaw')
    assert np.linalg.matrix_rank(vec4.matrix) == 4
    for lay in LAYOUTS.values():
        assert all(t.max_forward == 51.5 and t.max_reverse == 40.2 for t in lay.thrusters)


def _thruster(**kw):
    base = dict(name='t', position=(0, 0, 0), direction=(1, 0, 0), max_forward=10,
                max_reverse=8, dead_band=0.1)
    return Thruster(**{**base, **kw})


@pytest.mark.parametrize('kw,reason', [
    (dict(direction=(1, 1, 0)), 'unit vector'),
    (dict(max_forward=0.0), 'max_forward must be >'),
    (dict(max_reverse=-1.0), 'max_reverse must be >'),
    (dict(dead_band=8.0), 'dead_band'),
    (dict(position=(0, float('nan'), 0)), 'finite'),
    (dict(name=''), 'name'),
])
def test_bad_thruster_is_refused_with_its_reason(kw, reason):
    with pytest.raises(ValueError, match=reason):
        _thruster(**kw)


def test_layout_that_cannot_reach_its_dof_is_refused():
    parallel = tuple(_thruster(name=f't{i}', position=(0, i, 0)) for i in range(4))
    with pytest.raises(ValueError, match='reach only 2 of the 4'):
        ThrusterLayout('flat', parallel, dofs=('x', 'y', 'z', 'yaw'))
    with pytest.raises(ValueError, match='must include the controlled'):
        ThrusterLayout('flat', parallel, dofs=('x', 'yaw'))
    with pytest.raises(ValueError, match='unique'):
        ThrusterLayout('same', (_thruster(), _thruster()))


def test_layout_file_keys_are_checked():
    entry = dict(name='a', position=[0, 0, 0], direction=[1, 0, 0], max_forward=1,
                 max_reverse=1)
    with pytest.raises(ValueError, match=r"unknown keys \['thrust'\]"):
        layout_from_mapping({'thrusters': [{**entry, 'thrust': 3}]})
    with pytest.raises(ValueError, match=r"missing \['direction'\]"):
        layout_from_mapping({'thrusters': [{k: v for k, v in entry.items()
                                            if k != 'direction'}]})
    with pytest.raises(ValueError, match='must be one of'):
        layout('bluerov3')


@settings(max_examples=200)
@given(name=st.sampled_from(sorted(PRESETS)), f=st.lists(unit, min_size=8, max_size=8))
def test_wrench_inside_the_achievable_set_is_reproduced(name, f):
    alloc = ALLOCATORS[name]
    n = len(alloc.upper)
    forces = np.where(np.array(f[:n]) >= 0, np.array(f[:n]) * alloc.upper,
                      -np.array(f[:n]) * alloc.lower)
    wrench = alloc.b_full @ forces
    result = alloc.allocate(wrench)
    assert result.scale == 1.0
    err = result.achieved[alloc.rows] - wrench[alloc.rows]
    assert np.max(np.abs(err)) <= 1e-9 * max(1.0, np.max(np.abs(wrench)))
    assert np.all(result.forces <= alloc.upper) and np.all(result.forces >= alloc.lower)
    assert np.all(np.abs(result.normalized) <= 1.0)


@settings(max_examples=200)
@given(name=st.sampled_from(sorted(PRESETS)), direction=st.lists(unit, min_size=6, max_size=6),
       magnitude=st.floats(1.0, 1e4))
def test_outside_it_limits_hold_and_the_direction_is_kept(name, direction, magnitude):
    alloc = ALLOCATORS[name]
    d = np.array(direction)
    if np.linalg.norm(d[alloc.rows]) < 1e-3:
        return
    wrench = magnitude * d / np.linalg.norm(d[alloc.rows])
    result = alloc.allocate(wrench)
    assert np.all(result.forces <= alloc.upper) and np.all(result.forces >= alloc.lower)
    assert np.all(np.abs(result.normalized) <= 1.0)
    tau, got = wrench[alloc.rows], result.achieved[alloc.rows]
    assert np.linalg.norm(got - result.scale * tau) <= 1e-9 * np.linalg.norm(tau)
    # never less than scaling the pseudo-inverse's forces down to the limits
    f0 = alloc.pinv @ tau
    ratio = np.where(f0 > 0, alloc.upper / np.maximum(f0, 1e-300),
                     np.where(f0 < 0, alloc.lower / np.minimum(f0, -1e-300), np.inf))
    assert result.scale >= min(1.0, ratio.min()) - 1e-12


def test_surge_beyond_the_limits_uses_every_horizontal_thruster_to_its_limit():
    # pure surge on the Heavy frame: the pseudo-inverse alone would stop at 4 x 40.2 N x
    # cos 45 (the reverse limit); redistribution reaches 2 x (51.5 + 40.2) N x cos 45,
    # with the vertical thrusters cancelling the horizontal ones' pitch moment
    alloc = ALLOCATORS['bluerov2-heavy']
    f0 = alloc.pinv @ np.array([1000.0, 0, 0, 0, 0, 0])
    room = np.where(f0 > 1e-9, alloc.upper / np.maximum(f0, 1e-9),
                    np.where(f0 < -1e-9, alloc.lower / np.minimum(f0, -1e-9), np.inf))
    assert 1000.0 * room.min() == pytest.approx(C45 * 4 * 40.2, rel=1e-9)
    result = alloc.allocate([1000.0, 0, 0, 0, 0, 0])
    assert result.achieved[0] == pytest.approx(C45 * 2 * (51.5 + 40.2), rel=1e-9)
    assert np.allclose(result.achieved[1:], 0.0, atol=1e-9)


def test_dead_band_forces_are_never_commanded_and_others_make_up_for_them():
    alloc = Allocator(LAYOUTS['bluerov2-heavy'])
    rng = np.random.default_rng(3)
    for _ in range(200):
        result = alloc.allocate(rng.normal(size=6) * rng.choice([0.3, 3.0, 30.0]))
        small = np.abs(result.forces)
        assert not np.any((small > 0) & (small < alloc.dead_band))
    # a small yaw moment: the pseudo-inverse gives 0.1 N per horizontal thruster, inside
    # the dead band: nothing can be produced without breaking it, so nothing is
    result = alloc.allocate([0, 0, 0, 0, 0, 4 * 0.1 * 0.18879])
    assert np.all(result.forces == 0.0)


def test_programme_finds_the_largest_multiple_on_a_hand_case():
    # two opposed thrusters on one axis: f1 - f2 = s * 10, f in [-1, 2]: s = 3 / 10
    s, f = largest_feasible_multiple(np.array([[1.0, -1.0]]), np.array([10.0]),
                                     np.array([-1.0, -1.0]), np.array([2.0, 2.0]))
    assert s == pytest.approx(0.3) and f == pytest.approx([2.0, -1.0])


def test_controller_wrench_has_no_roll_or_pitch_moment():
    assert list(controller_wrench6([1, 2, 3, 4])) == [1, 2, 3, 0, 0, 4]
    with pytest.raises(ValueError, match='6 finite'):
        ALLOCATORS['vectored4'].allocate([0, 0, float('inf'), 0, 0, 0])
