"""Fixtures of the system tests: the project's shared test support (each DDS test gets its
own ROS_DOMAIN_ID, LOCALHOST discovery)."""
from auv_common.testing import domain_id, ros_context, ros_test_environment  # noqa: F401

ros_test_environment()
