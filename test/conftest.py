"""System-test fixtures: each DDS test gets its own ROS_DOMAIN_ID, LOCALHOST discovery."""
import itertools
import os
import sys

import pytest

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# 60-89 are the system tests' domains (in-process node tests use 31, recorder tests 51-59)
_domains = itertools.count(60)


@pytest.fixture
def domain_id():
    return next(_domains)
