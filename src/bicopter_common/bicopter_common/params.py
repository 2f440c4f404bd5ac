"""Parameters declared up front with descriptors, validated with a reason, applied after setting.

A node lists its parameters as :class:`Param` specs. :class:`Parameters` declares them with a
``ParameterDescriptor`` (description, unit, range, choices, ``read_only``), so ``ros2 param
describe`` tells a user what each means. rclpy rejects wrong types, out-of-range numbers and writes
to read-only parameters with its own reason; choices, per-parameter checks and checks across
parameters are ours, and a rejected value is never clamped or half-applied. Accepted changes reach
the node's ``on_change`` after they are stored, so the core sees the new values on its next sample.
"""

from dataclasses import dataclass
import math
from typing import Any, Callable, Optional

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.parameter import Parameter


class ConfigError(ValueError):
    """A user's configuration is unusable; the message is the one line shown to them."""


_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


@dataclass(frozen=True)
class Param:
    """One parameter: name, default, what it means, and what values it accepts.

    ``min``/``max`` become the descriptor's range (inclusive); ``choices`` restricts a string;
    ``check(value)`` returns a reason string to reject a value, or None. ``unit`` is appended to
    the description. ``type`` is needed only for empty list defaults (a ``ParameterType`` value).
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    min: Optional[float] = None
    max: Optional[float] = None
    choices: Optional[tuple] = None
    read_only: bool = False
    check: Optional[Callable[[Any], Optional[str]]] = None
    type: Optional[int] = None

    def parameter_type(self):
        """The ``ParameterType`` of this parameter."""
        if self.type is not None:
            return self.type
        if isinstance(self.default, (list, tuple)):
            if not self.default:
                raise TypeError(f'{self.name}: empty list default needs an explicit type')
            return {
                bool: ParameterType.PARAMETER_BOOL_ARRAY,
                int: ParameterType.PARAMETER_INTEGER_ARRAY,
                float: ParameterType.PARAMETER_DOUBLE_ARRAY,
                str: ParameterType.PARAMETER_STRING_ARRAY,
            }[type(self.default[0])]
        return _TYPES[type(self.default)]

    def descriptor(self):
        """The ``ParameterDescriptor`` announced for this parameter."""
        text = self.description + (f' [{self.unit}]' if self.unit else '')
        d = ParameterDescriptor(name=self.name, type=self.parameter_type(), description=text,
                                read_only=self.read_only)
        if self.choices:
            d.additional_constraints = 'one of: ' + ', '.join(map(str, self.choices))
        if self.min is not None or self.max is not None:
            if d.type == ParameterType.PARAMETER_INTEGER:
                d.integer_range = [IntegerRange(
                    from_value=int(self.min if self.min is not None else -2**63),
                    to_value=int(self.max if self.max is not None else 2**63 - 1), step=0)]
            elif d.type == ParameterType.PARAMETER_DOUBLE:
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(self.min if self.min is not None else -math.inf),
                    to_value=float(self.max if self.max is not None else math.inf), step=0.0)]
        return d

    def reason_to_reject(self, value):
        """Why ``value`` is not acceptable, or None. Covers what rclpy's descriptor does not."""
        if isinstance(value, float) and not math.isfinite(value):
            return f'{self.name} must be a finite number, got {value}'
        if self.choices and value not in self.choices:
            return f'{self.name} must be one of {", ".join(map(str, self.choices))}; got {value!r}'
        if self.min is not None and isinstance(value, (int, float)) and value < self.min:
            return f'{self.name} = {value} is below its minimum {self.min}'
        if self.max is not None and isinstance(value, (int, float)) and value > self.max:
            return f'{self.name} = {value} is above its maximum {self.max}'
        if self.check is not None:
            return self.check(value)
        return None


class Parameters:
    """A node's declared parameters and their current values.

    ``on_change(changed)`` receives ``{name: value}`` of each accepted change after it is stored.
    ``cross_check(values)`` sees the whole set as it would be after a change and returns a reason
    to reject it (e.g. ``min < max``), or None. Values loaded at start-up (parameter files,
    ``-p``) pass the same checks; a bad one raises :class:`ConfigError`.
    """

    def __init__(self, node, specs, on_change=None, cross_check=None):
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._on_change = on_change
        self._cross_check = cross_check
        self.values = {}
        for spec in specs:
            try:
                p = node.declare_parameter(spec.name, spec.default, spec.descriptor())
            except Exception as exc:  # rclpy raises several types for a bad override
                raise ConfigError(f'parameter {spec.name}: {exc}') from None
            self.values[spec.name] = p.value
        for name, value in self.values.items():
            reason = self._specs[name].reason_to_reject(value)
            if reason:
                raise ConfigError(f'parameter {reason}')
        if cross_check is not None:
            reason = cross_check(dict(self.values))
            if reason:
                raise ConfigError(f'parameters: {reason}')
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def __getitem__(self, name):
        return self.values[name]

    def _validate(self, params):
        proposed = dict(self.values)
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            value = p.value
            reason = spec.reason_to_reject(value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            proposed[p.name] = value
        if self._cross_check is not None:
            reason = self._cross_check(proposed)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(self, params):
        changed = {}
        for p in params:
            if p.name in self._specs and p.type_ != Parameter.Type.NOT_SET:
                self.values[p.name] = p.value
                changed[p.name] = p.value
        if changed and self._on_change is not None:
            self._on_change(changed)
