"""The worked examples of the docs run: the ``code-block:: python`` blocks of each page
listed here execute in order, in one namespace, and check what they claim."""

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).parents[1] / "docs"


def python_blocks(page: Path) -> list[str]:
    """The ``.. code-block:: python`` blocks of an rst page, dedented."""
    blocks, lines = [], page.read_text().splitlines()
    for k, line in enumerate(lines):
        if re.match(r"\.\. code-block:: python\s*$", line.strip()):
            body = []
            for text in lines[k + 1:]:
                if text and not text.startswith("   "):
                    break
                body.append(text[3:])
            blocks.append("\n".join(body).strip("\n"))
    return blocks


@pytest.mark.parametrize("page, n_blocks", [("extending.rst", 2), ("farfield.rst", 2),
                                            ("bimpam.rst", 1), ("impact.rst", 1)])
def test_worked_examples_run(page, n_blocks, stratum_cache, monkeypatch):
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))  # not the user's cache
    blocks = python_blocks(DOCS / page)
    assert len(blocks) == n_blocks
    namespace = {"__name__": "docs"}
    for k, block in enumerate(blocks):
        exec(compile(block, f"{page} (block {k + 1})", "exec"), namespace)
