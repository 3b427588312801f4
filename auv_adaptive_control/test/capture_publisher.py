"""A stand-in publisher for node tests that call callbacks directly."""
import copy


class CapturePublisher:
    """Stands in for a node's publisher: keeps a copy of everything published."""

    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(copy.deepcopy(msg))
