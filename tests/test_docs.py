"""The worked examples of the docs run: every ``code-block:: python`` of the pages listed
here executes, in order, and checks what it claims."""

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


@pytest.mark.parametrize("page", ["extending.rst"])
def test_worked_examples_run(page):
    blocks = python_blocks(DOCS / page)
    assert len(blocks) >= 2
    for block in blocks:
        exec(compile(block, f"{page} (block)", "exec"), {"__name__": "docs"})
