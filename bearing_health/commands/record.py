"""`bearing-health record`: record topics into a rosbag2 bag with raw subscriptions."""

import time

from bearing_health.bags import STORAGES
from bearing_health.cli_args import number, topic_name

NAME = 'record'
HELP = ('record ROS 2 topics into a rosbag2 bag (mcap or sqlite3): raw CDR subscriptions '
        'straight into the rosbags writer, no deserialization')


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('--topic', action='append', required=True, type=topic_name,
                        help='topic to record (repeat for several); relative names use '
                             'the namespace given by --ros-args')
    parser.add_argument('--out', required=True, help='new bag folder')
    parser.add_argument('--storage', choices=STORAGES, default='mcap', help='storage format')
    parser.add_argument('--duration-s', type=number(0, low_inclusive=False), default=None,
                        help='stop after this many seconds (default: until Ctrl-C)')
    parser.add_argument('--count', type=number(1, integer=True), default=None,
                        help='stop once every topic has this many messages')
    parser.add_argument('--quiet', action='store_true', help='no summary line')


def run(args):
    """Record until the duration, the count or Ctrl-C / SIGTERM; close the bag cleanly."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from bearing_health.bags import open_writer
    from bearing_health.nodes.tools import RawRecorder

    writer = open_writer(args.out, args.storage)
    rclpy.init()
    node = None
    try:
        node = RawRecorder(args.topic, writer)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = None if args.duration_s is None else time.monotonic() + args.duration_s
        while rclpy.ok():
            if deadline is not None and time.monotonic() >= deadline:
                break
            if args.count and all(value >= args.count for value in node.count.values()):
                break
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        counts = dict(node.count) if node is not None else {}
        writer.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if not args.quiet:
        summary = ', '.join(f'{topic}: {count}' for topic, count in counts.items())
        print(f'recorded {summary} -> {args.out} ({args.storage})', flush=True)
    return 0
