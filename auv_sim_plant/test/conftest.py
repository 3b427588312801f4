"""Fixtures of this package's tests: the project's shared test support, and the plant
node on the test's context (plant_harness)."""
from plant_harness import make_plant  # noqa: F401

from auv_common.testing import domain_id, ros_context, ros_test_environment  # noqa: F401

ros_test_environment()
