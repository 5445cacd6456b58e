"""Compiling kernels: one set of Numba options, and kernels specialised per component class.

A force kernel is written once, as a template that calls its contact law through global
names (``law_force``, ``law_energy``). :func:`specialise` compiles a copy of the template
whose globals name one law's functions, so Numba inlines that law into the kernel: the law
is chosen at compile time, not switched on at run time, and a new law is one class.

Numba's on-disk cache keys a function by its file, its qualified name and its bytecode, not
by the functions it calls from other files; it would load a stale kernel after such a
function changed. Every kernel compiled here (:func:`specialise`, :func:`kernel`) carries in
its qualified name a digest of the source files it depends on: the files of its own package
and of every jitted function it names (the law's, a helper's), so an edit anywhere there
compiles afresh and an unchanged kernel loads from the cache.
"""

from __future__ import annotations

import hashlib
import inspect
import types
from pathlib import Path

import numba
from numba.core.dispatcher import Dispatcher

#: Options of every DEM kernel: cached, NumPy's error model (no zero-division checks),
#: contraction into fused multiply-adds and reciprocal approximations only.
DEM_OPTIONS = dict(cache=True, error_model="numpy", fastmath={"contract", "arcp"})


def _named_dispatchers(py_func, names: dict) -> list[Dispatcher]:
    """The jitted functions ``py_func`` names as globals (or as ``module.name``)."""
    found = []
    code_names = set(py_func.__code__.co_names)
    for name in code_names:
        value = names.get(name, py_func.__globals__.get(name))
        if isinstance(value, Dispatcher):
            found.append(value)
        elif isinstance(value, types.ModuleType):
            found += [getattr(value, a) for a in code_names
                      if isinstance(getattr(value, a, None), Dispatcher)]
    return found


def source_digest(py_func, names: dict | None = None) -> str:
    """A digest of the source files ``py_func`` depends on: those of its package and of every
    jitted function it names, recursively (``names`` overrides its globals)."""
    files, seen, todo = set(), set(), [(py_func, names or {})]
    while todo:
        func, override = todo.pop()
        if id(func) in seen:
            continue
        seen.add(id(func))
        source = Path(inspect.getsourcefile(func))
        files.add(source)
        files.update(source.parent.glob("*.py"))
        todo += [(d.py_func, {}) for d in _named_dispatchers(func, override)]
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def specialise(template, tag: str, parallel: bool = False, options: dict | None = None,
               **names):
    """Compile a copy of the function ``template`` with the global ``names`` replaced (e.g.
    ``law_force=LinearCoulomb.force``), under the qualified name
    ``<template>__<tag>_<digest>`` (see the module docstring). Call it once the template's
    module is imported: the copy sees the module's globals as they are then."""
    globals_ = dict(template.__globals__)
    globals_.update(names)
    func = types.FunctionType(template.__code__, globals_, template.__name__,
                              template.__defaults__, template.__closure__)
    func.__qualname__ = f"{template.__qualname__}__{tag}_{source_digest(template, names)}"
    func.__module__ = template.__module__
    func.__doc__ = template.__doc__
    return numba.njit(parallel=parallel, **(options or DEM_OPTIONS))(func)


def kernel(parallel: bool = False, options: dict | None = None):
    """Decorator: compile a kernel that calls jitted functions of other files, cached under a
    qualified name that carries the digest of what it depends on."""
    def decorate(func):
        func.__qualname__ = f"{func.__qualname__}__{source_digest(func)}"
        return numba.njit(parallel=parallel, **(options or DEM_OPTIONS))(func)
    return decorate
