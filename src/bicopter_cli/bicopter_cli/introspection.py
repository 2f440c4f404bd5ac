"""Messages as dicts and YAML (what ``ros2 topic echo`` prints), and types looked up by name.

``rosidl_runtime_py`` is not on PyPI; this is the small part of it the CLI needs. Type lookup
lives in :mod:`bicopter_common.msgtypes` (the recorder uses it too) and is re-exported here.
"""

import array
from collections import OrderedDict

import numpy
import yaml

from bicopter_common.msgtypes import message_class, service_class, type_name_of  # noqa: F401


def _is_message(value):
    return hasattr(value, 'get_fields_and_field_types')


def message_to_ordereddict(msg, truncate_length=None, no_arr=False, no_str=False):
    """A message as an ``OrderedDict`` of plain Python values, fields in declaration order.

    Arrays become lists (rclpy gives ``array.array`` for numeric sequences such as
    ``float64[]``, numpy arrays for fixed-size ones); ``byte``/``octet`` values (bytes) become a
    string of those characters, as ``rosidl_runtime_py`` prints them; with
    ``truncate_length`` strings and arrays longer than it are cut and marked ``'...'``;
    ``no_arr``/``no_str`` replace them by
    ``'<array type: …, length: N>'``/``'<string length: N>'`` as ros2 does.
    """
    out = OrderedDict()
    for name, field_type in msg.get_fields_and_field_types().items():
        out[name] = _convert(getattr(msg, name), field_type, truncate_length, no_arr, no_str)
    return out


def _convert(value, field_type, truncate_length, no_arr, no_str):
    if _is_message(value):
        return message_to_ordereddict(value, truncate_length, no_arr, no_str)
    if isinstance(value, (bytes, bytearray)):
        cut = truncate_length is not None and len(value) > truncate_length
        kept = value[:truncate_length] if cut else value
        return ''.join(chr(c) for c in kept) + ('...' if cut else '')
    if isinstance(value, (array.array, numpy.ndarray)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        if no_arr:
            return f'<array type: {field_type}, length: {len(value)}>'
        items = list(value)
        cut = truncate_length is not None and len(items) > truncate_length
        if cut:
            items = items[:truncate_length]
        items = [_convert(v, field_type, truncate_length, no_arr, no_str) for v in items]
        return items + ['...'] if cut else items
    if isinstance(value, str):
        if no_str:
            return f'<string length: {len(value)}>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, numpy.generic):
        return value.item()
    return value


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(OrderedDict, lambda d, data: d.represent_dict(data.items()))


def to_yaml(data, flow_style=False):
    """YAML text of plain data keeping key order (no trailing newline removed)."""
    return yaml.dump(data, Dumper=_Dumper, default_flow_style=flow_style, allow_unicode=True,
                     width=10_000, sort_keys=False)


def message_to_yaml(msg, truncate_length=None, no_arr=False, no_str=False, flow_style=False):
    """The YAML ``ros2 topic echo`` prints for ``msg`` (without the ``---`` separator)."""
    return to_yaml(message_to_ordereddict(msg, truncate_length, no_arr, no_str), flow_style)


def field_of(msg, path):
    """The sub-field ``a.b.c`` of ``msg`` (``ros2 topic echo --field``); AttributeError if none."""
    value = msg
    for part in [p for p in path.split('.') if p]:
        if not hasattr(value, 'get_fields_and_field_types') or \
                part not in value.get_fields_and_field_types():
            raise AttributeError(f"no field '{part}' in '{path}'")
        value = getattr(value, part)
    return value


def value_to_yaml(value, truncate_length=None):
    """YAML of a message or a plain field value."""
    if _is_message(value):
        return message_to_yaml(value, truncate_length)
    value = _convert(value, '', truncate_length, False, False)
    if isinstance(value, (list, dict)):
        return to_yaml(value)
    return f'{value}\n'  # a scalar prints as itself, as ros2 does
