"""
Small rclpy nodes behind the ``record``, ``replay`` and ``demo`` commands and the tests.

- :class:`RawRecorder`: raw (CDR bytes) subscriptions written straight into a rosbags writer;
- :class:`RawPlayer`: raw publication of a bag's messages at the recorded pace;
- :class:`DiagnosticsListener`: calls back with :class:`~bearing_health.diagnostics.StatusData`
  for every ``/diagnostics`` status.
"""

import importlib
import threading
import time

from bearing_health import bags
from bearing_health.diagnostics import level_number, StatusData
from bearing_health.errors import InputFormatError
from bearing_health.nodes._common import flush
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def message_class(msgtype):
    """Return the rclpy class of a ROS type name such as ``'std_msgs/msg/String'``."""
    try:
        package, kind, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise InputFormatError(f'message type {msgtype!r}: not available to rclpy here '
                               '(install its interface package)') from None


def status_from_message(status):
    """Convert a ``diagnostic_msgs/DiagnosticStatus`` into :class:`StatusData`."""
    return StatusData(level=level_number(status.level), name=status.name, message=status.message,
                      hardware_id=status.hardware_id,
                      values=tuple((item.key, item.value) for item in status.values))


class DiagnosticsListener(Node):
    """Subscribe to ``/diagnostics``; call ``callback(StatusData, receive_time_s)``."""

    def __init__(self, callback, node_name='diagnostics_listener', **kwargs):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        self._callback = callback
        self.subscription = self.create_subscription(DiagnosticArray, '/diagnostics',
                                                     self._on_array, 100)

    def _on_array(self, array):
        now = time.monotonic()
        for status in array.status:
            self._callback(status_from_message(status), now)


def _qos_for(reliable, depth=1000):
    return QoSProfile(depth=depth, durability=DurabilityPolicy.VOLATILE,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT)


class RawRecorder(Node):
    """
    Record topics into a bag with raw subscriptions (no deserialization).

    Topics are subscribed once a publisher is discovered (type and QoS taken from it);
    ``count`` says how many messages were written per topic.
    """

    def __init__(self, topics, writer, node_name='bag_recorder', **kwargs):
        super().__init__(node_name, **kwargs)
        self.writer = writer
        self.wanted = [self.resolve_topic_name(topic) for topic in topics]
        self.count = dict.fromkeys(self.wanted, 0)
        self._connections = {}
        self._raw_subscriptions = {}
        self._lock = threading.Lock()
        self.timer = self.create_timer(0.1, self._discover)
        self._discover()

    def resolve_topic_name(self, topic):
        """Return the fully qualified name of ``topic`` (relative names use the namespace)."""
        if topic.startswith('/'):
            return topic
        namespace = self.get_namespace().rstrip('/')
        return f'{namespace}/{topic}'

    def _discover(self):
        known = dict(self.get_topic_names_and_types())
        for topic in self.wanted:
            if topic in self._raw_subscriptions or topic not in known:
                continue
            msgtype = known[topic][0]
            publishers = self.get_publishers_info_by_topic(topic)
            reliable = all(info.qos_profile.reliability != ReliabilityPolicy.BEST_EFFORT
                           for info in publishers)
            with self._lock:
                self._connections[topic] = bags.add_topic(
                    self.writer, topic, msgtype, bags.default_qos(reliable=reliable))
            self._raw_subscriptions[topic] = self.create_subscription(
                message_class(msgtype), topic,
                lambda data, topic=topic: self._on_message(topic, data),
                _qos_for(reliable), raw=True)
            self.get_logger().info(f'recording {topic} ({msgtype})')

    def _on_message(self, topic, data):
        stamp = self.get_clock().now().nanoseconds
        with self._lock:
            self.writer.write(self._connections[topic], stamp, data)
            self.count[topic] += 1


class RawPlayer(Node):
    """
    Publish a bag's messages as raw CDR at the recorded pace (times ``rate``).

    Run :meth:`play` on any thread; the node only needs spinning for discovery.
    """

    def __init__(self, path, topics=None, rate=1.0, loop=False, node_name='bag_player',
                 **kwargs):
        super().__init__(node_name, **kwargs)
        self.path = path
        self.rate = float(rate)
        self.loop = loop
        self.infos = [info for info in bags.bag_topics(path)
                      if topics is None or info.topic in topics]
        if not self.infos:
            raise InputFormatError(f'{path}: none of the topics {topics} is in the bag')
        self.publishers_by_topic = {}
        for info in self.infos:
            self.publishers_by_topic[info.topic] = self.create_publisher(
                message_class(info.msgtype), info.topic, _qos_for(info.reliable))
        self.published = 0
        self.stop_event = threading.Event()

    def wait_for_subscribers(self, count, timeout_s):
        """Wait until each topic has ``count`` subscribers (or the timeout); return success."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not self.stop_event.is_set():
            if all(publisher.get_subscription_count() >= count
                   for publisher in self.publishers_by_topic.values()):
                return True
            time.sleep(0.05)
        return False

    def play(self):
        """Publish every message (forever with ``loop``); return the number published."""
        topics = [info.topic for info in self.infos]
        while not self.stop_event.is_set():
            first_stamp = None
            wall0 = time.monotonic()
            for message in bags.iter_raw_messages(self.path, topics):
                if not self.context.ok():
                    self.stop_event.set()
                    return self.published
                if first_stamp is None:
                    first_stamp = message.timestamp_ns
                delay = wall0 + (message.timestamp_ns - first_stamp) * 1e-9 / self.rate \
                    - time.monotonic()
                if delay > 0 and self.stop_event.wait(delay):
                    return self.published
                self.publishers_by_topic[message.topic].publish(message.data)
                self.published += 1
            if not self.loop:
                break
        flush(self.publishers_by_topic.values())
        return self.published
