"""Values with units at the user's edge: scene files may say "4.9 m", "20 deg", "90 MPa"
or "1720 kg/m3", parsed and converted by pint, where a plain number means the key's own
unit. Inside, everything is SI (theta0 in radians).
"""

from __future__ import annotations

import functools
import re

from .errors import ParameterError

#: Our unit names as pint reads them ("-" is a pure number).
_PINT_NAMES = {"-": "dimensionless", "kg/m3": "kg/m**3"}


@functools.lru_cache(maxsize=1)
def _registry():
    import pint

    # "m3", "m2" as powers, as engineers write them
    power = functools.partial(re.sub, r"(?<=[A-Za-z])([23])\b", r"**\1")
    return pint.UnitRegistry(preprocessors=[power])


def in_unit(name: str, text: str, unit: str) -> float:
    """The quantity ``text`` (e.g. "4.9 m", "20 deg") of key ``name`` as a number in
    ``unit`` (one of the scene's: "m", "s", "kg", "Pa", "kg/m3", "deg", "-"), or a
    ParameterError that names the key, what was given and the unit it needs."""
    import pint

    ureg = _registry()
    try:
        quantity = ureg.Quantity(text.strip())
        target = ureg.Unit(_PINT_NAMES.get(unit, unit))
        value = quantity.to(target).magnitude
    except pint.DimensionalityError:
        raise ParameterError(f"{name} = {text!r} is not in units of {unit} (give a number in "
                             f"{unit}, or a value with a unit of that kind)") from None
    except (pint.UndefinedUnitError, pint.errors.DefinitionSyntaxError, AttributeError,
            TypeError, ValueError, AssertionError) as error:
        raise ParameterError(f"{name} = {text!r} is neither a number nor a value with a unit "
                             f"({type(error).__name__}: {error}); its unit is {unit}") from None
    return float(value)
