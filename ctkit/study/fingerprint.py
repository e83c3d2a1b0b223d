"""A stable description of Python values and code, for a study's fingerprint.

:func:`describe` turns a value into plain JSON data that is the same in every process (no memory
addresses) and differs when the value's behaviour can differ:

* numbers, strings, ``None``, and containers of them as themselves (numpy arrays and scalars via
  ``tolist``, with their dtype and shape);
* a function by its qualified name and its code — the bytecode, the constants (nested code
  objects recursively, e.g. of a lambda inside it), the names it uses — its defaults, its
  closure's cell values, and the module-level names its code reads, except modules, classes and
  functions of other modules (a constant ``KP = 100.0``, a model ``arm = load_robot(...)``, a
  helper function of the same script);
* ``functools.partial`` by its function, arguments and keywords; a bound method by its function
  and its object;
* a callable instance (or any other object) by its class's qualified name, the class's
  ``__call__`` when it defines one, and its attributes (``__dict__``, or dataclass fields);
  an extension object (a Pinocchio model) has no Python attributes and is known by its class;
* classes, modules and builtins by their qualified name only.

What is not covered: the code of classes and library functions that a factory calls (a changed
``ComputedTorque`` is not seen), and objects reached only through attribute look-ups on modules.
Bytecode differs between Python versions, so the description does too.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import types
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["describe"]

_DEPTH = 12  # nesting beyond which a value is described by its type's name only
# Values described by some of their attributes: (type, ((key, attribute), ...)).
_PARTS: tuple[tuple[type, tuple[tuple[str, str], ...]], ...] = (
    (functools.partial, (("partial", "func"), ("args", "args"), ("keywords", "keywords"))),
    (types.MethodType, (("method", "__func__"), ("self", "__self__"))),
)


def describe(value: Any) -> Any:
    """A JSON-serialisable, process-independent description of ``value`` (see the module)."""
    return _describe(value, set(), 0)


def _name(value: Any) -> str:
    return (
        f"{getattr(value, '__module__', '')}.{getattr(value, '__qualname__', type(value).__name__)}"
    )


def _describe(value: Any, seen: set[int], depth: int) -> Any:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value  # JSON writes a float by repr: exact, NaN and ±inf kept
    if isinstance(value, bytes):
        return value.hex()
    if isinstance(value, (np.ndarray, np.generic)):
        array = np.asarray(value)
        return {"array": str(array.dtype), "shape": list(array.shape), "values": array.tolist()}
    if depth > _DEPTH or id(value) in seen:
        return {"type": _name(type(value))}
    seen = seen | {id(value)}
    deeper = depth + 1
    if isinstance(value, (list, tuple)):
        return [_describe(item, seen, deeper) for item in value]
    if isinstance(value, (set, frozenset)):
        return sorted(repr(_describe(item, seen, deeper)) for item in value)
    if isinstance(value, Mapping):
        items = [
            (repr(_describe(k, seen, deeper)), _describe(v, seen, deeper)) for k, v in value.items()
        ]
        return {"mapping": sorted(items, key=lambda item: item[0])}
    if isinstance(value, types.CodeType):
        return _code(value, seen, deeper)
    for kind, attributes in _PARTS:
        if isinstance(value, kind):
            return {key: _describe(getattr(value, a), seen, deeper) for key, a in attributes}
    if isinstance(value, types.FunctionType):
        return _function(value, seen, deeper)
    if isinstance(value, types.ModuleType):
        return {"module": value.__name__}
    if isinstance(value, type) or inspect.isroutine(value):
        return {"name": _name(value)}
    return _instance(value, seen, deeper)


def _code(code: types.CodeType, seen: set[int], depth: int) -> dict[str, Any]:
    return {
        "code": code.co_code.hex(),
        "consts": [_describe(const, seen, depth) for const in code.co_consts],
        "names": list(code.co_names),
    }


def _function(function: types.FunctionType, seen: set[int], depth: int) -> dict[str, Any]:
    cells = function.__closure__ or ()
    module_names = {}
    for name in function.__code__.co_names:
        if name in function.__globals__ and _own(function.__globals__[name], function.__module__):
            module_names[name] = _describe(function.__globals__[name], seen, depth)
    return {
        "function": _name(function),
        "code": _code(function.__code__, seen, depth),
        "defaults": _describe(function.__defaults__, seen, depth),
        "kwdefaults": _describe(function.__kwdefaults__, seen, depth),
        "closure": [_describe(_cell(cell), seen, depth) for cell in cells],
        "globals": module_names,
    }


def _cell(cell: types.CellType) -> Any:
    try:
        return cell.cell_contents
    except ValueError:  # an empty cell (a name assigned after the inner function's definition)
        return None


def _own(value: Any, module: str) -> bool:
    """Whether a module-level name is the script's own: not a module, class or library routine."""
    if isinstance(value, (type, types.ModuleType)):
        return False
    if inspect.isroutine(value):
        return getattr(value, "__module__", None) == module
    return True


def _instance(value: Any, seen: set[int], depth: int) -> dict[str, Any]:
    cls = type(value)
    description: dict[str, Any] = {"instance": _name(cls)}
    call = next(
        (base.__dict__["__call__"] for base in cls.__mro__ if "__call__" in base.__dict__), None
    )
    if isinstance(call, types.FunctionType):
        description["call"] = _function(call, seen, depth)
    if dataclasses.is_dataclass(value):
        state = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    else:
        state = dict(getattr(value, "__dict__", {}))
        for slot in getattr(cls, "__slots__", ()):
            if isinstance(slot, str) and hasattr(value, slot):
                state[slot] = getattr(value, slot)
    description["state"] = {name: _describe(v, seen, depth) for name, v in sorted(state.items())}
    return description
