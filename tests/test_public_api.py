"""The package root's API: ``ft.__all__`` exists, is sorted, and docs/api.md names it exactly."""

from __future__ import annotations

import re

import fault_tolerance as ft
from tests.helpers import ROOT

API_PAGE = ROOT / "docs" / "api.md"


def _documented() -> set[str]:
    """The names of the rows of docs/api.md's tables (``| `ft.name` | ... |``) and the version."""
    text = API_PAGE.read_text(encoding="utf-8")
    names = set(re.findall(r"^\| `ft\.(\w+)` \|", text, flags=re.MULTILINE))
    if "`ft.__version__`" in text:
        names.add("__version__")
    return names


def test_public_api_names_exist():
    for name in ft.__all__:
        assert hasattr(ft, name), name
    assert list(ft.__all__) == sorted(ft.__all__)


def test_every_public_name_is_documented_and_every_documented_name_is_public():
    documented, public = _documented(), set(ft.__all__)
    assert not public - documented, f"not in docs/api.md: {sorted(public - documented)}"
    extra = sorted(documented - public)
    assert not extra, f"in docs/api.md, not in ft.__all__: {extra}"


def test_the_building_blocks_left_out_of_the_root_stay_importable():
    from fault_tolerance.core.minors import principal_minors
    from fault_tolerance.failures import failure_probabilities
    from fault_tolerance.robot.gradients import jacobian_derivative, rho_squared_jacobian
    from fault_tolerance.robot.loaders import builtin_robots

    for fn in (principal_minors, failure_probabilities, jacobian_derivative,
               rho_squared_jacobian, builtin_robots):
        assert fn.__name__ not in ft.__all__
        assert callable(fn)


def test_no_public_name_is_a_subpackage_name():
    # importing fault_tolerance.<name> binds the module to the package attribute <name>,
    # which would then hide the lazily imported function of the same name (ft.compare)
    import pkgutil

    subpackages = {m.name for m in pkgutil.iter_modules(ft.__path__)}
    assert not subpackages & set(ft.__all__)


def test_the_lazy_table_and_the_type_checking_imports_say_the_same():
    # ft.__init__ lists each lazily imported name twice: in _LAZY (name -> module, for
    # __getattr__) and as an import under TYPE_CHECKING (for type checkers); they must agree
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(ft))
    block = next(node for node in tree.body if isinstance(node, ast.If)
                 and getattr(node.test, "id", None) == "TYPE_CHECKING")
    typed = {alias.name: stmt.module for stmt in block.body if isinstance(stmt, ast.ImportFrom)
             for alias in stmt.names}
    assert typed == ft._LAZY
    eager = {name for name in ft.__all__ if name not in ft._LAZY}
    assert all(name in vars(ft) for name in eager)  # the version and the errors
    assert set(ft._LAZY) <= set(ft.__all__)
