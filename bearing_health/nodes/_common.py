"""
Shared rclpy plumbing of the nodes: parameter declaration with ranges, validation, main().

The nodes hold no physics or signal processing: they translate parameters and messages into
calls of the plain modules and back.
"""

import os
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
    overrides = getattr(node, '_parameter_overrides', {})  # (from --ros-args and yaml files)
    if name in overrides:
        overrides[name] = _in_declared_type(overrides[name], default)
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


def _in_declared_type(parameter, default):
    """
    Return ``parameter`` as the type of ``default`` where a user's form differs harmlessly.

    ``-p shaft_rpm:=1500`` arrives as an integer and ``-p bearing:=6203`` as one too: rclpy
    refuses both for a float or a string parameter. A whole number becomes the float, a
    number the preset name it spells; anything else is left for rclpy to refuse.
    """
    from rclpy.parameter import Parameter
    value = parameter.value
    if isinstance(value, bool) or isinstance(default, bool):
        return parameter
    if isinstance(default, float) and isinstance(value, int):
        return Parameter(parameter.name, value=float(value))
    if isinstance(default, str) and isinstance(value, (int, float)) and float(value).is_integer():
        return Parameter(parameter.name, value=str(int(value)))
    return parameter


def accept_user_forms(node):
    """Have ``node`` take the forms of :func:`_in_declared_type` at runtime too."""
    def convert(parameters):
        return [_in_declared_type(parameter, node.get_parameter(parameter.name).value)
                if node.has_parameter(parameter.name) else parameter
                for parameter in parameters]

    node.add_pre_set_parameters_callback(convert)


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


def _usage(make_node, name):
    """Return the ``--help`` text of a node's console script ``name``."""
    summary = (make_node.__doc__ or '').strip().splitlines()[0] if make_node.__doc__ else ''
    return (f'usage: {name} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] '
            f'[-r __ns:=/NAMESPACE]]\n\n{summary}\n\nIts parameters, ranges and defaults: '
            'README.md, "Parameters"; on a running node `ros2 param describe`.')


def run_node(make_node, args=None, executor_factory=None):
    """
    Initialise rclpy, build and spin a node until Ctrl-C / SIGTERM, then shut down cleanly.

    ``make_node()`` returns the node; a node with a ``close()`` method has it called before
    ``destroy_node()``. Bad parameters (out of range, wrong type) and this package's errors
    print one line and exit with status 2.
    """
    args = list(args if args is not None else sys.argv)
    name = os.path.basename(args[0]) if args else make_node.__name__
    own = args[1:args.index('--ros-args')] if '--ros-args' in args else args[1:]
    if '-h' in own or '--help' in own:
        print(_usage(make_node, name))
        return 0
    try:
        rclpy.init(args=args)
    except Exception as error:  # rclpy's RCLError: an unreadable --params-file, a bad -p rule
        if type(error).__name__ != 'RCLError':
            raise
        print(f'{name}: error: {str(error).splitlines()[0]}', file=sys.stderr)
        return 2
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
        print(f'{name}: error: {error}', file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return status
