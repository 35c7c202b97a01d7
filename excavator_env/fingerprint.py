"""A fingerprint of the plant's code: what a shipped artefact (tuned constant, oracle, checkpoint)
records so that a test can name any artefact made on another plant.

The hash covers the code, not its text: each module's syntax tree with docstrings removed, so
comments, docstrings and formatting do not change it, and every change to an equation, a
parameter value or a controller does. Node types and field values are walked by hand rather
than through ``ast.dump``, whose output changes between Python releases; empty fields that
newer releases add (``type_params``) are skipped.
"""

import ast
import hashlib
from importlib.util import find_spec
from pathlib import Path

# the plant, its parameter sets, the cycles, the integrator and the closed loop's controllers
PLANT_MODULES = (
    "excavator_env.plant",
    "excavator_env.circuits",
    "excavator_env.params",
    "excavator_env.cycles",
    "excavator_env.energy",
    "excavator_env.integrate",
    "excavator_env.rollout",
    "controllers",
)


def _files(module: str) -> list[Path]:
    spec = find_spec(module)
    if spec is None or spec.origin is None:
        raise ModuleNotFoundError(f"fingerprint: module {module!r} not found")
    origin = Path(spec.origin)
    if spec.submodule_search_locations:
        return sorted(origin.parent.rglob("*.py"))
    return [origin]


def _strip_docstrings(tree: ast.AST) -> None:
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (
            isinstance(body, list)
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            node.body = body[1:] or [ast.Pass()]


def _canonical(node: object, out: list[str]) -> None:
    if isinstance(node, ast.AST):
        out.append(type(node).__name__)
        for field in node._fields:
            value = getattr(node, field, None)
            if value is None or value == []:
                continue
            out.append(field)
            _canonical(value, out)
    elif isinstance(node, list):
        out.append("[")
        for item in node:
            _canonical(item, out)
        out.append("]")
    else:
        out.append(repr(node))


def code_fingerprint(modules: tuple[str, ...] = PLANT_MODULES) -> str:
    """[hex, 16 characters] hash of the modules' syntax trees, docstrings removed."""
    digest = hashlib.sha256()
    for module in modules:
        root = Path(find_spec(module.split(".")[0]).origin).parent.parent
        for path in _files(module):
            tree = ast.parse(path.read_text())
            _strip_docstrings(tree)
            tokens: list[str] = []
            _canonical(tree, tokens)
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update("\x00".join(tokens).encode())
    return digest.hexdigest()[:16]
