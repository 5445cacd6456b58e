"""The NumPy/Python reference of BIMPAM's kernels: :mod:`rockimpact.macro.kernels` loaded a
second time with its Numba decorators switched off, so both backends run the same bodies."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def _load_plain():
    path = Path(__file__).with_name("kernels.py")
    spec = importlib.util.spec_from_file_location("rockimpact.macro._kernels_python", path)
    module = importlib.util.module_from_spec(spec)
    module._REFERENCE = True
    spec.loader.exec_module(module)
    return module


kernels = _load_plain()
