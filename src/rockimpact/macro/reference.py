"""The plain-Python reference of BIMPAM's kernels: :mod:`rockimpact.macro.constitutive` and
:mod:`rockimpact.macro.kernels` loaded a second time with their Numba decorators switched
off, so both backends run the same bodies."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def _load_plain(name: str, **names):
    path = Path(__file__).with_name(f"{name}.py")
    spec = importlib.util.spec_from_file_location(f"rockimpact.macro._{name}_python", path)
    module = importlib.util.module_from_spec(spec)
    module._REFERENCE = True
    for key, value in names.items():
        setattr(module, key, value)
    spec.loader.exec_module(module)
    return module


constitutive = _load_plain("constitutive")
kernels = _load_plain("kernels", _plain_constitutive=constitutive)
