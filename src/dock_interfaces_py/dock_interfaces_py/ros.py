"""Specs to rclpy: ParameterDescriptor and QoSProfile. The only rclpy import of this package."""

from __future__ import annotations

import array

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType as RosParameterType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dock_interfaces_py.params import ParamSpec, ParamType, Value
from dock_interfaces_py.qos import Durability, History, QosSpec, Reliability

_ROS_TYPES = {
    ParamType.BOOL: RosParameterType.PARAMETER_BOOL,
    ParamType.INTEGER: RosParameterType.PARAMETER_INTEGER,
    ParamType.DOUBLE: RosParameterType.PARAMETER_DOUBLE,
    ParamType.STRING: RosParameterType.PARAMETER_STRING,
    ParamType.DOUBLE_ARRAY: RosParameterType.PARAMETER_DOUBLE_ARRAY,
    ParamType.STRING_ARRAY: RosParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Build the ParameterDescriptor `ros2 param describe` shows for a spec."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    desc = ParameterDescriptor(
        name=spec.name,
        type=_ROS_TYPES[spec.type],
        description=f'{spec.description}{unit}',
        additional_constraints=f'allowed: {spec.allowed()}',
        read_only=spec.read_only,
    )
    if spec.minimum is not None and spec.maximum is not None:
        if spec.type is ParamType.INTEGER:
            desc.integer_range = [IntegerRange(
                from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
        elif spec.type in (ParamType.DOUBLE, ParamType.DOUBLE_ARRAY):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    return desc


def ros_default(spec: ParamSpec) -> object:
    """The default in the form rclpy's declare_parameter takes (lists, not tuples)."""
    value: Value = spec.default
    return list(value) if isinstance(value, tuple) else value


def python_value(value: object) -> object:
    """A parameter value from rclpy in the form the specs validate (tuples, not arrays).

    rclpy hands array parameters over as array.array or list.
    """
    if isinstance(value, (list, tuple, array.array)):
        return tuple(value)
    return value


def qos_profile(spec: QosSpec) -> QoSProfile:
    """Build an rclpy QoSProfile from a QosSpec."""
    return QoSProfile(
        reliability=(ReliabilityPolicy.RELIABLE if spec.reliability is Reliability.RELIABLE
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL
                    if spec.durability is Durability.TRANSIENT_LOCAL
                    else DurabilityPolicy.VOLATILE),
        history=(HistoryPolicy.KEEP_ALL if spec.history is History.KEEP_ALL
                 else HistoryPolicy.KEEP_LAST),
        depth=spec.depth,
    )
