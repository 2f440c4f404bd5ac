"""Parameters declared up front with descriptors, validated with a reason, applied after setting.

A node lists its parameters as :class:`Param` specs. :class:`Parameters` declares them with a
``ParameterDescriptor`` (description, unit, range, choices, ``read_only``), so ``ros2 param
describe`` tells a user what each means. rclpy rejects wrong types and writes to read-only
parameters with its own reason; ranges, choices, per-parameter checks and checks across parameters
are ours, a refusal of a value outside its range says why the range is what it is (the spec's
``why``), and a rejected value is never clamped or half-applied. Accepted changes reach the node's
``on_change`` after they are stored, so the core sees the new values on its next sample. rclpy's
own ``use_sim_time`` cannot change once a node runs (:data:`USE_SIM_TIME_FIXED`).

An integer given for a double parameter means the number it says: ``-p acc_full_scale_g:=16``, a
parameter file's ``acc_full_scale_g: 16`` and ``ros2 param set … acc_full_scale_g 16`` (which
sends an integer) all set 16.0, and ``ros2 param get`` reports a double; ``[0, 0, 0]`` for a double
array likewise. Other types are not converted.
"""

from dataclasses import dataclass
import math
from typing import Any, Callable, Optional
import weakref

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter


class ConfigError(ValueError):
    """A user's configuration is unusable; the message is the one line shown to them."""


_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}
_TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: 'a boolean', ParameterType.PARAMETER_INTEGER: 'an integer',
    ParameterType.PARAMETER_DOUBLE: 'a number', ParameterType.PARAMETER_STRING: 'a string',
    ParameterType.PARAMETER_BOOL_ARRAY: 'a list of booleans',
    ParameterType.PARAMETER_INTEGER_ARRAY: 'a list of integers',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'a list of numbers',
    ParameterType.PARAMETER_STRING_ARRAY: 'a list of strings',
}


@dataclass(frozen=True)
class Param:
    """One parameter: name, default, what it means, and what values it accepts.

    ``min``/``max`` become the descriptor's range (inclusive); ``why`` says where that range
    comes from (what the hardware accepts, what the firmware allows, what is safe) and is shown in
    the description and in every refusal of a value outside it; ``choices`` restricts a string;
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

    def widened(self, parameter):
        """``parameter`` (an rclpy ``Parameter``) with an integer, or a list of integers, given
        for this double (array) parameter turned into the double(s) it names; else unchanged."""
        kind = self.parameter_type()
        if kind == ParameterType.PARAMETER_DOUBLE and \
                parameter.type_ == Parameter.Type.INTEGER:
            return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
        if kind == ParameterType.PARAMETER_DOUBLE_ARRAY and \
                parameter.type_ == Parameter.Type.INTEGER_ARRAY:
            return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY,
                             [float(v) for v in parameter.value])
        return parameter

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

    def bounds_text(self):
        """What values are accepted, in a few words (for tables): a range with its unit, the
        choices, or '—' where only ``check`` (described in ``why``) or nothing restricts."""
        if self.choices:
            return ' / '.join(map(str, self.choices))
        unit = f' {self.unit}' if self.unit else ''
        if self.min is not None and self.max is not None:
            return f'{self.min:g} … {self.max:g}{unit}'
        if self.min is not None:
            return f'≥ {self.min:g}{unit}'
        if self.max is not None:
            return f'≤ {self.max:g}{unit}'
        if isinstance(self.default, bool):
            return 'true / false'
        return '—'


USE_SIM_TIME_FIXED = ('use_sim_time is fixed at start (the clock mode the node was launched in): '
                      'a running node that switched clocks would judge sim-time stamps by the '
                      'wall clock, or the other way round')

#: node → weak references to the :class:`Parameters` sets declared on it, in order. rclpy joins
#: the lists its pre-set callbacks return, so a node gets one such callback for all its sets.
_SETS = weakref.WeakKeyDictionary()


def _pre_set(sets, params):
    """The pre-set callback of a node: each parameter prepared by the set that declared it."""
    owners = [ref() for ref in sets]
    owners = [s for s in owners if s is not None]
    for s in owners:
        s._refusals = {}
    out = []
    for p in params:
        owner = next((s for s in owners if p.name in s._specs), None)
        out.append(p if owner is None else owner._prepare(p))
    return out


class Parameters:
    """A node's declared parameters and their current values.

    ``on_change(changed)`` receives ``{name: value}`` of each accepted change after it is stored.
    ``cross_check(values)`` sees the whole set as it would be after a change and returns a reason
    to reject it (e.g. ``min < max``), or None. Values loaded at start-up (parameter files,
    ``-p``) pass the same checks; a bad one raises :class:`ConfigError`. A node may hold several
    sets (e.g. one read-only, one tunable).
    """

    def __init__(self, node, specs, on_change=None, cross_check=None):
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._on_change = on_change
        self._cross_check = cross_check
        self._refusals = {}
        self.values = {spec.name: self._declare(spec) for spec in specs}
        for name, value in self.values.items():
            reason = self._specs[name].reason_to_reject(value)
            if reason:
                raise ConfigError(f'parameter {reason}')
        if cross_check is not None:
            reason = cross_check(dict(self.values))
            if reason:
                raise ConfigError(f'parameters: {reason}')
        sets = _SETS.get(node)
        if sets is None:
            sets = _SETS[node] = []
            node.add_pre_set_parameters_callback(lambda params: _pre_set(sets, params))
        sets.append(weakref.ref(self))
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def __getitem__(self, name):
        return self.values[name]

    def _declare(self, spec):
        """Declare ``spec`` and return its value. A start-up value rclpy refuses is looked at
        once more: an integer for a double is taken as the double it names, anything else ends
        in a :class:`ConfigError` saying what was wrong with it and why."""
        node = self._node
        try:
            return node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            refusal = exc
        given = self._given(spec.name)
        if given.type_ == Parameter.Type.NOT_SET:
            raise ConfigError(f'parameter {spec.name}: {refusal}') from None
        given = spec.widened(given)
        if given.type_.value != spec.parameter_type():
            raise ConfigError(f'parameter {spec.name} must be '
                              f'{_TYPE_NAMES[spec.parameter_type()]}, got {given.value!r}')
        reason = spec.reason_to_reject(given.value)
        if reason:
            raise ConfigError(f'parameter {reason}')
        try:
            return node.declare_parameter(spec.name, given.value, spec.descriptor(),
                                          ignore_override=True).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ConfigError(f'parameter {spec.name}: {exc}') from None

    def _given(self, name):
        """The start-up value of ``name`` (``-p``, a parameter file) as rclpy parsed it, whatever
        its type; NOT_SET when none was given. rclpy 7.1 offers no public reading of its
        overrides, so the name is declared untyped, read and undeclared again."""
        node = self._node
        given = node.declare_parameter(name, None, ParameterDescriptor(dynamic_typing=True))
        node.undeclare_parameter(name)
        return given

    def _prepare(self, p):
        """Before rclpy checks ``p``: an integer for a double widened; a number outside the range
        swapped for the current value (so rclpy, whose refusal gives the range but not why, passes
        it on) and refused in :meth:`_validate` with the spec's own reason."""
        spec = self._specs[p.name]
        p = spec.widened(p)
        if not spec.read_only and spec.outside_range(p.value):
            self._refusals[p.name] = spec.reason_to_reject(p.value)
            return Parameter(p.name, value=self.values[p.name])
        return p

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
