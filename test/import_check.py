"""Which imports a source makes, by name (imported by the layer tests).

:func:`forbidden_imports` reads a source with :mod:`ast` and reports each import of a
forbidden module or of anything inside it: ``import x``, ``from x import y`` and
``importlib.import_module("x")`` / ``__import__("x")`` with a literal name.
"""

import ast


def is_within(module: str | None, forbidden: tuple[str, ...]) -> bool:
    """Whether ``module`` is one of ``forbidden`` or inside one (``a.b`` is inside ``a``)."""
    return module is not None and any(
        module == name or module.startswith(f"{name}.") for name in forbidden
    )


def forbidden_imports(
    source: str, forbidden: tuple[str, ...], filename: str = "<source>"
) -> list[str]:
    """``file:line: module`` for each import in ``source`` of a module within ``forbidden``."""
    found = []
    for node in ast.walk(ast.parse(source, filename=filename)):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module] if node.level == 0 else []
            names += [f"{node.module}.{alias.name}" for alias in node.names if node.level == 0]
        elif isinstance(node, ast.Call) and _is_dynamic_import(node):
            names = [node.args[0].value]
        else:
            continue
        hits = sorted({name for name in names if is_within(name, forbidden)})
        found += [f"{filename}:{node.lineno}: {name}" for name in hits[:1]]
    return found


def _is_dynamic_import(node: ast.Call) -> bool:
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    return (
        name in ("import_module", "__import__")
        and bool(node.args)
        and isinstance(node.args[0], ast.Constant)
        and isinstance(node.args[0].value, str)
    )
