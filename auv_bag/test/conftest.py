"""Fixtures of this package's tests: the project's shared test support."""
from auv_common.testing import domain_id, ros_context, ros_test_environment  # noqa: F401

ros_test_environment()
