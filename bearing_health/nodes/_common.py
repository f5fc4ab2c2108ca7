"""
Shared rclpy plumbing of the nodes: parameter declaration with ranges, validation, main().

The nodes hold no physics or signal processing: they translate parameters and messages into
calls of the plain modules and back.
"""

import sys

from bearing_health.errors import BearingHealthError
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

# Vibration chunks: reliable, deep enough for seconds of 4096-sample chunks at 51.2 kHz.
CHUNK_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def declare(node, name, default, description, low=None, high=None, read_only=False,
            choices=None):
    """
    Declare a parameter with a descriptor (range, read-only flag); return its value.

    Floats get a ``FloatingPointRange`` and ints an ``IntegerRange`` when ``low``/``high`` are
    given (rclpy rejects out-of-range values with the reason and keeps the old value);
    ``choices`` are listed in the description and checked by :func:`check_choice`.
    """
    text = description
    if choices:
        text += f' (one of: {", ".join(choices)})'
    descriptor = ParameterDescriptor(name=name, description=text, read_only=read_only)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high),
                                                     step=0)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(low), to_value=float(high), step=0.0)]
    node.declare_parameter(name, default, descriptor)
    value = node.get_parameter(name).value
    if choices and value not in choices:
        raise InvalidParameterValueException(name, value, f'must be one of {", ".join(choices)}')
    return value


def check_choice(name, value, choices):
    """Return None if ``value`` is allowed, else the rejection reason."""
    if value in choices:
        return None
    return f'{name} = {value!r}: must be one of {", ".join(choices)}'


def rejected(reason):
    """Return a failed ``SetParametersResult`` carrying ``reason``."""
    return SetParametersResult(successful=False, reason=reason)


def accepted():
    """Return a successful ``SetParametersResult``."""
    return SetParametersResult(successful=True)


def flush(publishers, timeout_s=5.0):
    """
    Wait until every reliable subscriber has acknowledged what ``publishers`` sent.

    A process that exits right after its last ``publish`` can otherwise lose the final
    messages still in flight (DDS delivers asynchronously). Returns True when all acked.
    """
    timeout = Duration(seconds=timeout_s)
    return all(publisher.wait_for_all_acked(timeout) for publisher in publishers)


def run_node(make_node, args=None, executor_factory=None):
    """
    Initialise rclpy, build and spin a node until Ctrl-C / SIGTERM, then shut down cleanly.

    ``make_node()`` returns the node; a node with a ``close()`` method has it called before
    ``destroy_node()``. Bad parameters (out of range, wrong type) and this package's errors
    print one line and exit with status 2.
    """
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    status = 0
    try:
        node = make_node()
        if executor_factory is None:
            from rclpy.executors import SingleThreadedExecutor
            executor = SingleThreadedExecutor()
        else:
            executor = executor_factory()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BearingHealthError, ParameterException, InvalidParameterTypeException,
            InvalidParameterValueException) as error:
        print(f'{make_node.__name__}: error: {error}', file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return status
