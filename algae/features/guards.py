"""What the static checks (codecheck.py) cannot see, checked while a feature runs in the sandbox.

A feature's values must be a function of its inputs and hold nothing of the machine. Three
things decide that only at run time, so the sandbox runs the code through these guards:

- numpy makes a text or object array from data alone (np.array(['a']), np.full(1, x)); one of
  them turns any object written into it into its text, heap address and path included. The
  code sees numpy through `guarded_numpy`: every function refuses a result that is not made of
  numbers, and a masked ufunc call (where=) without a filled out=.
- `%` with text on its left formats it (fmt % (np.sum,)); `guarded_tree` makes each `%` a
  call that refuses text on the left and leaves numbers' modulo as it was.
- a set iterates in the order of its elements' hashes, and those of functions, None or an
  iterator are their addresses; `guarded_tree` makes each set display and comprehension a call
  that refuses such elements (numbers, text and tuples of them hash by value, and the sandbox
  fixes the hash seed of text).

Numbers come out exactly as numpy and Python compute them: a guard only refuses or passes on.
"""

from __future__ import annotations

import ast
import functools
import types
from collections.abc import Callable
from typing import Any

import numpy as np

from algae.features.codecheck import (
    FILLED_ARRAYS,
    NUMPY_FUNCTIONS,
    NUMPY_SUBMODULES,
    NUMPY_TYPES,
    REDUCTIONS,
)

#: The names the rewritten code calls; dunder names, so that no feature can name them.
MODULO, SET = "__algae_modulo__", "__algae_set__"
#: Array kinds a feature may compute with: truth values, integers, reals, complex numbers.
NUMBER_KINDS = "biufc"


class GuardError(TypeError):
    """A feature did what its values may not depend on; the message says what, for the model."""


def guarded_tree(tree: ast.Module) -> ast.Module:
    """The feature's code with every `%` and every set display or comprehension made a call
    of the guards (`helpers` gives their names their functions)."""
    return ast.fix_missing_locations(_Guarding().visit(tree))


class _Guarding(ast.NodeTransformer):
    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        self.generic_visit(node)
        if not isinstance(node.op, ast.Mod):
            return node
        return ast.copy_location(_call(MODULO, [node.left, node.right]), node)

    def visit_AugAssign(self, node: ast.AugAssign) -> ast.AST:
        self.generic_visit(node)
        if not isinstance(node.op, ast.Mod) or not isinstance(node.target, ast.Name):
            return node  # '%=' on anything but a name is refused by the static check
        read = ast.Name(id=node.target.id, ctx=ast.Load())
        value = _call(MODULO, [read, node.value])
        return ast.copy_location(ast.Assign(targets=[node.target], value=value), node)

    def visit_Set(self, node: ast.Set) -> ast.AST:
        # The set itself is handed over, so that its order is Python's own. A set of numbers
        # and text written out is left as it is: Python folds it into a constant where it is
        # iterated, and that constant's order differs from the same set built at run time.
        self.generic_visit(node)
        if all(isinstance(e, ast.Constant) and _hashed_by_value(e.value) for e in node.elts):
            return node
        return ast.copy_location(_call(SET, [node]), node)

    def visit_SetComp(self, node: ast.SetComp) -> ast.AST:
        self.generic_visit(node)
        return ast.copy_location(_call(SET, [node]), node)


def _call(name: str, args: list[ast.expr]) -> ast.Call:
    return ast.Call(func=ast.Name(id=name, ctx=ast.Load()), args=args, keywords=[])


def helpers() -> dict[str, Callable[..., Any]]:
    """The functions the names of `guarded_tree` stand for, for the code's namespace."""
    return {MODULO: modulo, SET: value_set}


_TEXT = (str, bytes, bytearray)


def modulo(left: Any, right: Any) -> Any:
    """`left % right`, refused when it would format text: the text of an object (a function,
    a module) holds its heap address or the venv's path."""
    if isinstance(left, _TEXT):
        raise GuardError("formatting text with '%' is not allowed in a feature")
    return left % right


#: Types whose hash is their value's (text's through the fixed seed), not their address.
_HASHED_BY_VALUE = (str, bytes, int, float, complex, np.number, np.bool_)


def value_set(chosen: set[Any]) -> set[Any]:
    """The set, refused if an element hashes by its address: the set's order, and so whatever
    is computed by iterating it, would then change from run to run."""
    odd = [type(e).__name__ for e in chosen if not _hashed_by_value(e)]
    if odd:
        raise GuardError(
            f"a set may hold only numbers, text and tuples of them, not {min(odd)}: the order "
            "of any other set follows memory addresses"
        )
    return chosen


def _hashed_by_value(element: Any) -> bool:
    if isinstance(element, tuple | frozenset):
        return all(_hashed_by_value(e) for e in element)
    return isinstance(element, _HASHED_BY_VALUE)


@functools.cache
def guarded_numpy() -> types.ModuleType:
    """What `import numpy` gives a feature: the allowlisted names only, each function guarded
    (`_guarded`); constants and numpy's types as they are (a type is named as a dtype)."""
    module = types.ModuleType("numpy")
    for name in sorted(NUMPY_FUNCTIONS | NUMPY_TYPES):
        setattr(module, name, _guarded_member(f"np.{name}", getattr(np, name)))
    for sub, names in NUMPY_SUBMODULES.items():
        submodule = types.ModuleType(f"numpy.{sub}")
        for name in sorted(names):
            setattr(
                submodule,
                name,
                _guarded_member(f"np.{sub}.{name}", getattr(getattr(np, sub), name)),
            )
        setattr(module, sub, submodule)
    return module


def _guarded_member(name: str, member: Any) -> Any:
    if isinstance(member, type) or not callable(member):
        return member
    return _guarded(name, member)


def _guarded(name: str, function: Callable[..., Any]) -> Callable[..., Any]:
    """The numpy function, refusing a masked call that would leave memory's leftovers in its
    result, and a result that is not made of numbers."""
    short = name.rsplit(".", 1)[-1]
    inputs = function.nin if isinstance(function, np.ufunc) else None

    def guarded(*args: Any, **kwargs: Any) -> Any:
        if "where" in kwargs and short not in REDUCTIONS:
            given = args[inputs] if inputs is not None and len(args) > inputs else None
            _refuse_unfilled(name, kwargs.get("out", given))
        return numbers_only(name, function(*args, **kwargs))

    guarded.__name__ = short
    return guarded


def _refuse_unfilled(name: str, out: Any) -> None:
    outs = out if isinstance(out, tuple) else (out,)
    if any(not isinstance(o, np.ndarray) for o in outs):
        raise GuardError(
            f"{name} with where= needs out= a filled array ({', '.join(sorted(FILLED_ARRAYS))}"
            "): without it the entries the mask leaves out are whatever the memory held"
        )


def numbers_only(name: str, result: Any) -> Any:
    """The result, if every array or numpy scalar in it is made of numbers."""
    parts = result if isinstance(result, tuple | list) else (result,)
    for part in parts:
        if isinstance(part, np.ndarray | np.generic) and part.dtype.kind not in NUMBER_KINDS:
            raise GuardError(
                f"{name} made an array of {_kind_words(part.dtype)}: a feature computes with "
                "numbers only (the text of an object holds its address)"
            )
    return result


def _kind_words(dtype: np.dtype) -> str:
    return {"U": "text", "S": "bytes", "O": "objects", "V": "raw bytes (void)"}.get(
        dtype.kind, f"kind '{dtype.kind}'"
    )
