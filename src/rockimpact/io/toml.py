"""TOML files the user writes (scene and campaign files): read, or refused with an error that
names the file and what is wrong with it, before any work."""

from __future__ import annotations

import tomllib

from ..errors import ParameterError


def read_toml(path, what: str = "scene file") -> dict:
    """The table of the TOML file ``path``; ``what`` names the file's kind in errors."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{what} {path} is not valid TOML: {e}") from None
    except IsADirectoryError:
        raise ParameterError(f"{what} {path} is a folder, not a TOML file") from None
    except FileNotFoundError:
        raise ParameterError(f"{what} {path} does not exist") from None
    except OSError as e:
        raise ParameterError(f"{what} {path} cannot be read: {e.strerror or e}") from None
