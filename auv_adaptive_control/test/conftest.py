"""Fixtures for node tests: a private rclpy Context per test, on its own domain."""
import os
import sys

import pytest
import rclpy

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

IN_PROCESS_DOMAIN = 31


@pytest.fixture
def ros_context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=IN_PROCESS_DOMAIN)
    yield ctx
    rclpy.try_shutdown(context=ctx)
