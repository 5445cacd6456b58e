"""Sphinx configuration of the rockimpact docs (``make docs``)."""

import os

from pathlib import Path

os.environ.setdefault("ROCKIMPACT_SMOKE", "1")  # the gallery runs the examples at smoke size
os.environ.setdefault("SPHINX_GALLERY", "1")


def _far_field_backends_table() -> None:
    """The far-field backends' table, read from their registry (extending.rst includes it)."""
    from rockimpact.farfield import far_field_backends

    rows = [".. list-table::", "   :header-rows: 1", "", "   * - name", "     - what it is",
            "     - staged (geostatic) start"]
    for b in far_field_backends():
        rows += [f"   * - ``{b.name}``", f"     - {b.summary}", f"     - {'yes' if b.geostatic else 'no'}"]
    out = Path(__file__).with_name("_generated") / "far_field_backends.inc"
    out.parent.mkdir(exist_ok=True)
    out.write_text("\n".join(rows) + "\n")


_far_field_backends_table()

project = "rockimpact"
author = "the rockimpact developers"
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]
autodoc_member_order = "bysource"
napoleon_numpy_docstring = True
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.zip"]
html_theme = "alabaster"
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"plot_",
    "abort_on_example_error": True,
    "download_all_examples": False,
}
