"""`bearing-health replay BAG`: publish a bag's messages as raw CDR at the recorded pace."""

import threading

from bearing_health.cli_args import number

NAME = 'replay'
HELP = ('replay a rosbag2 bag (mcap or sqlite3, also bags written by real rosbag2): raw CDR '
        'publication at the recorded pace times --rate')


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('bag', help='bag folder or storage file (.mcap, .db3)')
    parser.add_argument('--rate', type=number(0.01, 100), default=1.0,
                        help='pace factor (2.0 = twice as fast as recorded)')
    parser.add_argument('--loop', action='store_true', help='replay until Ctrl-C')
    parser.add_argument('--topic', action='append', default=None,
                        help='only this topic (repeat for several; default: all)')
    parser.add_argument('--wait-for-subscribers', type=number(0, 1000, integer=True), default=0,
                        help='wait until every topic has this many subscribers')
    parser.add_argument('--wait-timeout-s', type=number(0), default=10.0,
                        help='longest wait for subscribers, seconds')
    parser.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                        help='publish topic FROM under the name TO (ROS remapping rule)')
    parser.add_argument('--quiet', action='store_true', help='no summary line')


def run(args):
    """Publish the bag, then exit 0 (Ctrl-C / SIGTERM stop a loop cleanly)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from bearing_health.nodes.tools import RawPlayer

    ros_args = []
    for rule in args.remap:
        if ':=' not in rule:
            from bearing_health.errors import ParameterError
            raise ParameterError('--remap', rule, 'must read FROM:=TO')
        ros_args += ['-r', rule]
    rclpy.init(args=['replay', '--ros-args', *ros_args] if ros_args else None)
    node = None
    spinner = None
    executor = SingleThreadedExecutor()
    try:
        node = RawPlayer(args.bag, topics=args.topic, rate=args.rate, loop=args.loop)
        executor.add_node(node)
        spinner = threading.Thread(target=_spin, args=(executor, node), daemon=True)
        spinner.start()
        if args.wait_for_subscribers:
            node.wait_for_subscribers(args.wait_for_subscribers, args.wait_timeout_s)
        node.play()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        published = node.published if node is not None else 0
        if node is not None:
            node.stop_event.set()
        executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            spinner.join(timeout=2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if not args.quiet:
        print(f'published {published} messages from {args.bag}', flush=True)
    return 0


def _spin(executor, node):
    from rclpy.executors import ExternalShutdownException
    try:
        while not node.stop_event.is_set() and executor.context.ok():
            executor.spin_once(timeout_sec=0.1)
    except (ExternalShutdownException, RuntimeError):
        node.stop_event.set()
