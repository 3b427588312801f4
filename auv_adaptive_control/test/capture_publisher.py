"""A stand-in publisher for node tests that call callbacks directly."""
import copy

from rclpy.serialization import deserialize_message


class CapturePublisher:
    """Stands in for a node's publisher: keeps a copy of everything published. Bytes (a
    raw publish) are kept as rclpy deserialises them into ``msg_type``, so a test reads
    what a subscriber would, and bytes that are no such message fail the test."""

    def __init__(self, msg_type=None):
        self.msg_type = msg_type
        self.messages = []

    def publish(self, msg):
        if isinstance(msg, bytes):
            assert self.msg_type is not None, 'raw publish to a capture without a type'
            self.messages.append(deserialize_message(msg, self.msg_type))
        else:
            self.messages.append(copy.deepcopy(msg))


def capture_controller_outputs(node) -> None:
    """Replace a ControllerNode's command and estimate publishers by captures."""
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import Float64MultiArray
    node._cmd_pub = CapturePublisher(WrenchStamped)
    node._alpha_pub = CapturePublisher(Float64MultiArray)
