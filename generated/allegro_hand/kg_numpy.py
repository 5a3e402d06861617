"""Argument handling of every generated numpy module (plain Python, copied unchanged).

The same rules, in the same order and with the same messages, as the compiled
extension's ``kg_extension.h``, so that the two backends accept and reject the same
inputs:

- an input is anything numpy converts to float64 under the "safe" casting rule
  (integers and booleans yes; complex, strings, objects no), of shape (size,) or
  (..., size); a failed allocation stays a MemoryError, a ValueError from numpy
  (e.g. a ragged list) stays a ValueError, any other failure is a TypeError;
- inputs without a batch axis are shared; batched inputs must all have the same
  batch shape (size-1 axes are not broadcast);
- a runtime parameter given by name is a real number: a float or int, or anything
  converted like a 0-d input; all of them at once as ``p``, not both ways;
- ``threads`` is None or an int >= 1 (accepted for the C module's calls; numpy runs a
  batch as one vectorized pass, so the value changes nothing else);
- ``out`` is a C-contiguous, aligned, writable float64 ndarray of the result's shape,
  sharing no memory with an input.
"""

import numpy

FLOAT64 = numpy.dtype(numpy.float64)
_HEAP_TYPE = 1 << 9
_LONG = 1 << 63   # C long on LP64 (Linux, macOS)


class Default(float):
    """A parameter's default: a float that tells "not given" from "given equal"."""

    __slots__ = ()


def defaults(values):
    """One :class:`Default` per value (the keyword defaults of the generated functions)."""
    return tuple(Default(v) for v in values)


def type_name(value):
    """The type's name as CPython's ``tp_name`` writes it (``complex``, ``numpy.str_``)."""
    kind = type(value)
    if kind.__flags__ & _HEAP_TYPE or kind.__module__ == "builtins":
        return kind.__name__
    return f"{kind.__module__}.{kind.__name__}"


def threads(function, value):
    """Check ``threads=`` as the C dispatcher does: None or an int >= 1 (a bool is no
    int here, an int beyond a C long overflows)."""
    if value is None:
        return
    if not isinstance(value, int) or isinstance(value, bool):
        raise TypeError(f"{function}: threads must be an int >= 1 or None, got "
                        f"{type_name(value)}")
    if not -_LONG <= value < _LONG:
        raise OverflowError("Python int too large to convert to C long")
    if value < 1:
        raise ValueError(f"{function}: threads must be >= 1, got {value}")


def _converted(function, name, value):
    prefix = f"{function}: {name} could not be converted to a float64 array"
    try:
        array = numpy.asarray(value)
    except MemoryError:
        raise
    except ValueError as exc:
        raise ValueError(f"{prefix}: {exc}") from exc
    except Exception as exc:
        raise TypeError(f"{prefix}: {exc}") from exc
    if not numpy.can_cast(array.dtype, FLOAT64, "safe"):
        raise TypeError(f"{prefix}: Cannot cast array data from {array.dtype!r} to "
                        f"{FLOAT64!r} according to the rule 'safe'")
    return array


def array(function, name, value, size):
    """Input ``name`` as a float64 array of shape (size,) or (..., size)."""
    if type(value) is numpy.ndarray and value.dtype == FLOAT64:
        result = value
    else:
        result = _converted(function, name, value)
    if result.ndim == 0 or result.shape[-1] != size:
        raise ValueError(
            f"{function}: {name} must have shape ({size},) or (..., {size}), got {result.shape}")
    return numpy.ascontiguousarray(result, dtype=FLOAT64)


def batch(function, names, arrays):
    """The common batch shape of the inputs (``()`` when none is batched)."""
    shape, source = (), None
    for name, value in zip(names, arrays, strict=True):
        if value.ndim == 1:
            continue
        if source is None:
            shape, source = value.shape[:-1], name
        elif value.shape[:-1] != shape:
            raise ValueError(
                f"{function}: batch shape of {name} is {value.shape[:-1]} but {source} has "
                f"batch shape {shape} (batched inputs must share one batch shape)")
    return shape


def param(function, name, value):
    """Parameter ``name`` given by name, as a float."""
    if type(value) is float:
        return value
    if type(value) is int:
        try:
            return float(value)
        except OverflowError as exc:
            raise OverflowError(
                f"{function}: parameter '{name}' could not be converted to a float: {exc}"
            ) from exc
    message = (f"{function}: parameter '{name}' must be a real number (float or int), "
               f"got {type_name(value)}")
    try:
        converted = _converted(function, name, value)
    except TypeError as exc:
        raise TypeError(message) from exc
    except ValueError as exc:
        raise ValueError(
            f"{function}: parameter '{name}' could not be converted to a float: {exc}"
        ) from exc
    if converted.ndim != 0:
        raise TypeError(message)
    return float(converted)


def params(function, p, names, values, default_values):
    """The runtime-parameter vector: ``p``, or the defaults updated by the named values."""
    pairs = enumerate(zip(values, default_values, strict=True))
    given = [(k, v) for k, (v, d) in pairs if v is not d]
    if not given:
        if p is None:
            return numpy.array(default_values, dtype=FLOAT64)
        return array(function, "p", p, len(names))
    vector = numpy.array(default_values, dtype=FLOAT64)
    for k, value in given:
        vector[k] = param(function, names[k], value)
    if p is not None:
        raise TypeError(f"{function}: give the parameters either as p or by name, not both")
    return vector


def output(function, out, shape, names, arrays):
    """``out`` checked (or a new array) of ``shape``."""
    if out is None:
        return numpy.empty(shape)
    if not isinstance(out, numpy.ndarray):
        raise TypeError(f"{function}: out must be a numpy.ndarray, got {type_name(out)}")
    if out.dtype != FLOAT64:
        raise TypeError(f"{function}: out must have dtype float64, got {out.dtype!r}")
    if out.shape != shape:
        raise ValueError(f"{function}: out must have shape {shape}, got {out.shape}")
    if not (out.flags.c_contiguous and out.flags.aligned):
        raise ValueError(f"{function}: out must be a C-contiguous, aligned array")
    if not out.flags.writeable:
        raise ValueError(f"{function}: out must be writable")
    for name, value in zip(names, arrays, strict=True):
        if out.size and value.size and numpy.may_share_memory(out, value):
            raise ValueError(f"{function}: out must not share memory with input {name}")
    return out
