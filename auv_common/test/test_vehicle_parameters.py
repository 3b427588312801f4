"""Table 1 of the paper, typed here once more on purpose: the one place that pins the
numbers the code derives everything from to the printed table (docs/control.md 1)."""
from auv_common.core import vehicle_parameters as vp


def test_table_1_as_printed():
    assert vp.MASS == (100.0, 109.0, 125.0, 28.8)
    assert vp.DAMPING_LINEAR == (10.0, 0.0, 10.0, 1.8)
    assert vp.DAMPING_QUADRATIC == (222.15, 400.18, 225.76, 11.78)
