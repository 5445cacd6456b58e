"""Compiling kernels: one set of Numba options, and kernels specialised per component class.

A force kernel is written once, as a template that calls its contact law through global
names (``law_force``, ``law_energy``). :func:`specialise` compiles a copy of the template
whose globals name one law's functions, so Numba inlines that law into the kernel: the law
is chosen at compile time, not switched on at run time, and a new law is one class.

Numba's on-disk cache keys a function by its file, its qualified name and its own bytecode,
not by the functions it calls or the constants it reads from other modules: two laws would
share a template's cache entry, and an edited helper would be served stale. Every kernel
compiled here (:func:`specialise`, :func:`kernel`) therefore carries in its qualified name
a digest of the code it reaches as it is in memory: its own code object and that of every
jitted function it names or holds in a closure, recursively, with the values of the plain
constants (numbers, strings, tuples of them) they read as globals or closure cells. Helpers
reached otherwise (``register_jitable``, overloads) are not followed: kernels call their
helpers by name.
"""

from __future__ import annotations

import hashlib
import re
import types

import numba
from numba.core.dispatcher import Dispatcher

#: Options of every DEM kernel: cached, NumPy's error model (no zero-division checks),
#: contraction into fused multiply-adds and reciprocal approximations only.
DEM_OPTIONS = dict(cache=True, error_model="numpy", fastmath={"contract", "arcp"})

_CONSTANT = (int, float, complex, bool, str, bytes, type(None))


def _is_constant(value) -> bool:
    if isinstance(value, tuple):
        return all(_is_constant(v) for v in value)
    return isinstance(value, _CONSTANT)


def _code_fingerprint(code: types.CodeType) -> list:
    """What defines a code object's behaviour: its bytecode, names and constants (nested
    code objects, e.g. of inner functions, included)."""
    consts = [_code_fingerprint(c) if isinstance(c, types.CodeType) else repr(c)
              for c in code.co_consts]
    return [code.co_code.hex(), code.co_names, consts]


def _reached(py_func, names: dict):
    """(jitted functions, plain constants) that ``py_func`` names as globals or as
    ``module.name``; ``names`` overrides its globals."""
    dispatchers, constants = [], []
    code_names = set(py_func.__code__.co_names)
    for name in sorted(code_names):
        value = names.get(name, py_func.__globals__.get(name))
        if isinstance(value, Dispatcher):
            dispatchers.append(value)
        elif isinstance(value, types.ModuleType):
            for attr in sorted(code_names):
                member = getattr(value, attr, None)
                if isinstance(member, Dispatcher):
                    dispatchers.append(member)
                elif attr != name and _is_constant(member) and hasattr(value, attr):
                    constants.append((name, attr, repr(member)))
        elif _is_constant(value) and (name in names or name in py_func.__globals__):
            constants.append((name, repr(value)))
    return dispatchers, constants


def source_digest(py_func, names: dict | None = None) -> str:
    """A digest of the code ``py_func`` reaches, as it is in memory (module docstring);
    ``names`` overrides its globals, as in :func:`specialise`."""
    digest = hashlib.sha256()
    seen, todo = set(), [(py_func, names or {})]
    while todo:
        func, override = todo.pop(0)
        if id(func) in seen:
            continue
        seen.add(id(func))
        dispatchers, constants = _reached(func, override)
        for k, cell in enumerate(func.__closure__ or ()):  # closures' values are constants too
            value = cell.cell_contents
            if isinstance(value, Dispatcher):
                dispatchers.append(value)
            elif _is_constant(value):
                constants.append((f"closure {k}", repr(value)))
        digest.update(repr((func.__qualname__, _code_fingerprint(func.__code__),
                            constants)).encode())
        todo += [(d.py_func, {}) for d in dispatchers]
    return digest.hexdigest()[:16]


def _tag(text: str) -> str:
    return re.sub(r"\W", "_", text)


def specialise(template, tag: str, parallel: bool = False, options: dict | None = None,
               **names):
    """Compile a copy of the function ``template`` with the global ``names`` replaced (e.g.
    ``law_force=LinearCoulomb.force``), under the qualified name
    ``<template>__<tag>_<digest>`` (module docstring). Call it once the template's module is
    imported: the copy sees the module's globals as they are then."""
    globals_ = dict(template.__globals__)
    globals_.update(names)
    func = types.FunctionType(template.__code__, globals_, template.__name__,
                              template.__defaults__, template.__closure__)
    func.__qualname__ = (f"{template.__qualname__}__{_tag(tag)}_"
                         f"{source_digest(template, names)}")
    func.__module__ = template.__module__
    func.__doc__ = template.__doc__
    return numba.njit(parallel=parallel, **(options or DEM_OPTIONS))(func)


def kernel(parallel: bool = False, options: dict | None = None):
    """Decorator: compile a kernel that calls jitted functions of other files, cached under a
    qualified name that carries the digest of what it reaches. The functions it calls must
    exist when it is decorated (imported above it)."""
    def decorate(func):
        func.__qualname__ = f"{func.__qualname__}__{source_digest(func)}"
        return numba.njit(parallel=parallel, **(options or DEM_OPTIONS))(func)
    return decorate
