"""Parameters declared up front with descriptors, validated with a reason, applied after setting.

A node lists its parameters as :class:`Param` specs. :class:`Parameters` declares them with a
``ParameterDescriptor`` (description, unit, range, choices, ``read_only``), so ``ros2 param
describe`` tells a user what each means. rclpy rejects wrong types, out-of-range numbers and writes
to read-only parameters with its own reason; choices, per-parameter checks and checks across
parameters are ours, and a rejected value is never clamped or half-applied. Accepted changes reach
the node's ``on_change`` after they are stored, so the core sees the new values on its next sample.
rclpy's own ``use_sim_time`` cannot change once a node runs (:data:`USE_SIM_TIME_FIXED`).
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

    ``min``/``max`` become the descriptor's range (inclusive); ``why`` says where that range
    comes from (e.g. what the hardware accepts) and is shown in the description and in every
    refusal of a value outside it; ``choices`` restricts a string; ``check(value)`` returns a
    reason string to reject a value, or None. ``unit`` is appended to the description. ``type`` is
    needed only for empty list defaults (a ``ParameterType`` value).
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
    why: str = ''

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
        if self.why:
            text += f'; range: {self.why}'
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

    def outside_range(self, value):
        """Whether ``value`` is a number outside [min, max]."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        return (self.min is not None and value < self.min) or \
            (self.max is not None and value > self.max)

    def reason_to_reject(self, value):
        """Why ``value`` is not acceptable, or None. Covers what rclpy's descriptor does not."""
        if isinstance(value, float) and not math.isfinite(value):
            return f'{self.name} must be a finite number, got {value}'
        if self.choices and value not in self.choices:
            return f'{self.name} must be one of {", ".join(map(str, self.choices))}; got {value!r}'
        why = f' ({self.why})' if self.why else ''
        if self.min is not None and isinstance(value, (int, float)) and value < self.min:
            return f'{self.name} = {value} is below its minimum {self.min}{why}'
        if self.max is not None and isinstance(value, (int, float)) and value > self.max:
            return f'{self.name} = {value} is above its maximum {self.max}{why}'
        if self.check is not None:
            return self.check(value)
        return None


USE_SIM_TIME_FIXED = ('use_sim_time is fixed at start (the clock mode the node was launched in): '
                      'a running node that switched clocks would judge sim-time stamps by the '
                      'wall clock, or the other way round')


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
        self._refusals = {}
        self.values = {}
        for spec in specs:
            try:
                p = node.declare_parameter(spec.name, spec.default, spec.descriptor())
            except Exception as exc:  # rclpy raises several types for a bad override
                why = f' ({spec.why})' if spec.why else ''
                raise ConfigError(f'parameter {spec.name}: {exc}{why}') from None
            self.values[spec.name] = p.value
        for name, value in self.values.items():
            reason = self._specs[name].reason_to_reject(value)
            if reason:
                raise ConfigError(f'parameter {reason}')
        if cross_check is not None:
            reason = cross_check(dict(self.values))
            if reason:
                raise ConfigError(f'parameters: {reason}')
        node.add_pre_set_parameters_callback(self._out_of_range)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def __getitem__(self, name):
        return self.values[name]

    def _out_of_range(self, params):
        """rclpy refuses a value outside the descriptor's range before any callback of ours, with
        a reason that gives the range but not ``why``: such a value of a spec with a ``why`` is
        swapped for the current one here (so rclpy passes it on) and refused in :meth:`_validate`
        with the spec's own reason."""
        self._refusals = {}
        out = []
        for p in params:
            spec = self._specs.get(p.name)
            if spec is not None and spec.why and not spec.read_only and \
                    spec.outside_range(p.value):
                self._refusals[p.name] = spec.reason_to_reject(p.value)
                p = Parameter(p.name, value=self.values[p.name])
            out.append(p)
        return out

    def _validate(self, params):
        if self._refusals:
            reason = next(iter(self._refusals.values()))
            self._refusals = {}
            return SetParametersResult(successful=False, reason=reason)
        for p in params:
            if p.name == 'use_sim_time' and \
                    p.value != self._node.get_parameter('use_sim_time').value:
                return SetParametersResult(successful=False, reason=USE_SIM_TIME_FIXED)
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
