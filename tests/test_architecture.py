"""The house's rules, read from the source: who imports whom, and the public names of each
room (DESIGN.md: one module, one role; the continuum and the state know nothing of the DEM
engine; kernels import nothing from the object layer)."""

import ast
import importlib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[1] / "src" / "rockimpact"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """Every rockimpact module ``path`` imports, at its top or inside functions (not the
    names imported for annotations only, under ``if TYPE_CHECKING``)."""
    tree = ast.parse(path.read_text())
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                   and getattr(node.test, "id", None) == "TYPE_CHECKING" for n in ast.walk(node)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found |= {f"{module}.{a.name}" for a in node.names}
    return {m for m in found if m.split(".")[0] == "rockimpact"}


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _under(module: str, room: str) -> bool:
    return module == room or module.startswith(room + ".")


@pytest.mark.parametrize("room", ["rockimpact.farfield", "rockimpact.macro", "rockimpact.state",
                                  "rockimpact.roles", "rockimpact.flags", "rockimpact.sorting",
                                  "rockimpact.constants", "rockimpact.summary",
                                  "rockimpact.tables"])
def test_the_continuum_the_state_and_the_ground_floor_know_nothing_of_the_dem(room):
    offenders = {m: sorted(i for i in imports_of(p) if _under(i, "rockimpact.dem"))
                 for m, p in MODULES.items() if _under(m, room)}
    assert not {m: i for m, i in offenders.items() if i}


@pytest.mark.parametrize("kernels", ["rockimpact.dem.kernels", "rockimpact.dem.reference",
                                     "rockimpact.farfield.kernels",
                                     "rockimpact.farfield.reference"])
def test_kernels_import_nothing_from_the_object_layer(kernels):
    allowed = ("rockimpact.jit", "rockimpact.flags", "rockimpact.sorting", kernels,
               "rockimpact.dem.kernels")
    bad = {m: sorted(i for i in imports_of(p)
                     if not any(_under(i, a) or i == "rockimpact" for a in allowed))
           for m, p in MODULES.items() if _under(m, kernels)}
    assert not {m: i for m, i in bad.items() if i}


def test_the_roles_import_no_component():
    imported = imports_of(MODULES["rockimpact.roles"])
    assert all(_under(i, "rockimpact.errors") for i in imported), imported


@pytest.mark.parametrize("room, names", [
    ("rockimpact.dem", ["LinearCoulomb", "HertzMindlin", "FacetWall", "Plane", "VelocityVerlet",
                        "ContactForces", "EnergyBudget", "sphere_block"]),
    ("rockimpact.farfield", ["ElasticFE", "ElasticFD", "RigidFarField", "LysmerKuhlemeyer",
                             "build_far_field_mesh", "register_far_field", "far_field_names",
                             "start_geostatic", "SwitchToAbsorbing"]),
    ("rockimpact.coupling", ["WallZoneCoupler", "CoupledEnergy"]),
    ("rockimpact.macro", ["BIMPAM", "Launch", "BIMPAMParameters"]),
])
def test_each_room_gives_its_public_names_without_deep_imports(room, names):
    module = importlib.import_module(room)
    assert set(names) <= set(module.__all__)
    for name in module.__all__:
        assert getattr(module, name) is not None, (room, name)
