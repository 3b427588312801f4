"""rosbag2 MCAP bags of the project: write (recorder), read, repair, and the auv-bag tool.

Pure Python on top of ``mcap``: no rosbag2 needed, and the files follow
rosbag2's own MCAP layout, so ``ros2 bag``, rosbags and mcap tools read them.
"""
from __future__ import annotations

__version__ = '0.1.0'

from .reader import BagError, BagMessage, BagReader, TopicInfo, decode, message_class
from .repair import RepairReport, repair
from .writer import BagWriteError, BagWriter, message_definition, qos_profile_map, type_hash

__all__ = ['BagError', 'BagMessage', 'BagReader', 'BagWriteError', 'BagWriter',
           'RepairReport', 'TopicInfo', 'decode', 'message_class', 'message_definition',
           'qos_profile_map', 'repair', 'type_hash']
