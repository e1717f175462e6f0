"""Static checks on feature code written by a language model, before it is ever run.

The code must be one function `feature(states, scene)` using only numpy and math. An import
allowlist alone is not enough (numpy reaches the operating system through plain attribute
chains such as np.f2py.os or np.ctypeslib, and writes files with np.save), so every attribute a
feature may touch is allowlisted too. These checks are the first wall; the sandbox process that
runs the code is the second.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass

import numpy as np

from algae.text import printable

FUNCTION_NAME = "feature"
ARGUMENTS = ("states", "scene")
MODULES = {"numpy": "np", "math": "math"}

NUMPY_FUNCTIONS = frozenset(
    [
        "abs",
        "absolute",
        "all",
        "allclose",
        "amax",
        "amin",
        "any",
        "arange",
        "arccos",
        "arcsin",
        "arctan",
        "arctan2",
        "argmax",
        "argmin",
        "argsort",
        "array",
        "asarray",
        "atleast_1d",
        "atleast_2d",
        "broadcast_to",
        "ceil",
        "clip",
        "concatenate",
        "cos",
        "cosh",
        "cross",
        "cumsum",
        "deg2rad",
        "degrees",
        "diag",
        "diff",
        "divide",
        "dot",
        "einsum",
        "exp",
        "expand_dims",
        "eye",
        "float32",
        "float64",
        "floor",
        "full",
        "full_like",
        "hypot",
        "inf",
        "int32",
        "int64",
        "isclose",
        "isfinite",
        "linspace",
        "log",
        "log1p",
        "logical_and",
        "logical_not",
        "logical_or",
        "matmul",
        "max",
        "maximum",
        "mean",
        "median",
        "min",
        "minimum",
        "mod",
        "multiply",
        "nan",
        "nanmax",
        "nanmean",
        "nanmin",
        "newaxis",
        "ones",
        "ones_like",
        "outer",
        "pi",
        "power",
        "prod",
        "rad2deg",
        "radians",
        "ravel",
        "reshape",
        "round",
        "sign",
        "sin",
        "sinh",
        "sqrt",
        "square",
        "squeeze",
        "stack",
        "std",
        "subtract",
        "sum",
        "take",
        "tan",
        "tanh",
        "tile",
        "trace",
        "transpose",
        "tensordot",
        "where",
        "zeros",
        "zeros_like",
        "bool_",
        "int_",
        "e",
    ]
)
NUMPY_SUBMODULES = {"linalg": frozenset({"norm", "det", "inv"})}
MATH_FUNCTIONS = frozenset(
    [
        "acos",
        "asin",
        "atan",
        "atan2",
        "ceil",
        "cos",
        "cosh",
        "degrees",
        "e",
        "exp",
        "fabs",
        "floor",
        "hypot",
        "inf",
        "isfinite",
        "isnan",
        "log",
        "log10",
        "log2",
        "nan",
        "pi",
        "pow",
        "radians",
        "sin",
        "sinh",
        "sqrt",
        "tan",
        "tanh",
        "dist",
    ]
)
#: Methods and properties a feature may use on its own values (arrays, dicts, lists, numbers).
VALUE_ATTRIBUTES = frozenset(
    [
        "T",
        "all",
        "any",
        "append",
        "argmax",
        "argmin",
        "astype",
        "clip",
        "copy",
        "cumsum",
        "dot",
        "flatten",
        "get",
        "items",
        "keys",
        "max",
        "mean",
        "min",
        "ndim",
        "prod",
        "ravel",
        "reshape",
        "round",
        "shape",
        "size",
        "squeeze",
        "std",
        "sum",
        "transpose",
        "values",
        "lower",
        "upper",
        "startswith",
        "endswith",
    ]
)
BUILTINS = frozenset(
    [
        "abs",
        "all",
        "any",
        "bool",
        "dict",
        "enumerate",
        "float",
        "int",
        "isinstance",
        "len",
        "list",
        "map",
        "max",
        "min",
        "range",
        "reversed",
        "round",
        "sorted",
        "sum",
        "tuple",
        "zip",
        "ValueError",
        "KeyError",
        "IndexError",
        "True",
        "False",
        "None",
    ]
)
_FORBIDDEN_NODES = (
    # text made from a value can hold what no feature should return: a heap address (the str
    # of a map object or a function differs from run to run), the venv's path (of a module)
    ast.JoinedStr,
    ast.ClassDef,
    ast.AsyncFunctionDef,
    ast.Lambda,
    ast.Global,
    ast.Nonlocal,
    ast.With,
    ast.AsyncWith,
    ast.Await,
    ast.Yield,
    ast.YieldFrom,
    ast.AsyncFor,
    ast.Try,
    ast.Raise,
    ast.Delete,
    ast.Starred,
    ast.Match,
    ast.NamedExpr,
)


@dataclass(frozen=True)
class CodeProblem:
    """Why code was refused; `line` is 1-based, 0 when the problem is the code as a whole."""

    line: int
    reason: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", printable(self.reason))

    def __str__(self) -> str:
        return f"line {self.line}: {self.reason}" if self.line else self.reason


#: A feature is a few lines; far longer code is refused before it is parsed (deeply nested
#: expressions exhaust the parser's recursion).
MAX_SOURCE_CHARACTERS = 20_000


def check_feature_code(source: str) -> list[CodeProblem]:
    """Every reason to refuse the code; an empty list means it may be run in the sandbox."""
    if len(source) > MAX_SOURCE_CHARACTERS:
        return [
            CodeProblem(
                0, f"the code has {len(source)} characters, more than {MAX_SOURCE_CHARACTERS}"
            )
        ]
    try:
        tree = ast.parse(source)
    except SyntaxError as exc:
        return [CodeProblem(exc.lineno or 0, f"syntax error: {exc.msg}")]
    except (ValueError, RecursionError, MemoryError) as exc:
        return [CodeProblem(0, f"the code cannot be parsed ({type(exc).__name__})")]
    problems: list[CodeProblem] = []
    aliases = _check_module_level(tree, problems)
    as_type = _type_positions(tree, aliases)
    try:
        for node in ast.walk(tree):
            if id(node) not in as_type:
                problems += _check_node(node, aliases)
        problems += _undefined_names(tree, _bound_names(tree) | set(aliases) | BUILTINS)
    except RecursionError:
        return [CodeProblem(0, "the code is nested too deeply")]
    return problems


#: numpy names a feature may use only as a type: in an annotation or isinstance's second
#: argument. Called, np.ndarray builds an array over raw memory (an object array from any
#: buffer reaches every Python object).
NUMPY_TYPES = frozenset({"ndarray"})


def _type_positions(tree: ast.Module, aliases: dict[str, str]) -> set[int]:
    """ids of the `np.ndarray` nodes that stand where only a type is read: the whole of an
    annotation, or isinstance's second argument (alone or in a tuple). Nothing nested counts:
    an annotation is evaluated when the function is defined, so a call in it would run."""
    places: list[ast.AST] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.arg | ast.AnnAssign) and node.annotation is not None:
            places.append(node.annotation)
        elif isinstance(node, ast.FunctionDef) and node.returns is not None:
            places.append(node.returns)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "isinstance"
            and len(node.args) == 2
        ):
            second = node.args[1]
            places += second.elts if isinstance(second, ast.Tuple) else [second]
    return {
        id(place)
        for place in places
        if isinstance(place, ast.Attribute)
        and place.attr in NUMPY_TYPES
        and isinstance(place.value, ast.Name)
        and aliases.get(place.value.id) == "np"
    }


def _bound_names(tree: ast.Module) -> set[str]:
    """Names the function binds for its whole body: arguments, assignment and loop targets
    (a comprehension's own targets exist only inside it, see _undefined_names)."""
    names = {a.arg for n in ast.walk(tree) if isinstance(n, ast.arguments) for a in n.args}
    inside = {
        id(n)
        for c in ast.walk(tree)
        if isinstance(c, ast.comprehension)
        for n in ast.walk(c.target)
    }
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Name)
            and isinstance(node.ctx, ast.Store)
            and id(node) not in inside
        ):
            names.add(node.id)
    return names


_COMPREHENSIONS = (ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)


def _undefined_names(node: ast.AST, known: set[str]) -> list[CodeProblem]:
    """Names read where nothing binds them; a comprehension adds its targets for itself only,
    so that `[f for f in ()]` does not make `f` readable after it."""
    if isinstance(node, _COMPREHENSIONS):
        known = known | {
            n.id for c in node.generators for n in ast.walk(c.target) if isinstance(n, ast.Name)
        }
    if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load) and node.id not in known:
        return [CodeProblem(node.lineno, f"name '{node.id}' is not defined here")]
    return [p for child in ast.iter_child_nodes(node) for p in _undefined_names(child, known)]


def _check_module_level(tree: ast.Module, problems: list[CodeProblem]) -> dict[str, str]:
    """Only imports of numpy/math, an optional docstring and the one feature function."""
    aliases: dict[str, str] = {}
    functions = []
    for index, node in enumerate(tree.body):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name not in MODULES:
                    problems.append(CodeProblem(node.lineno, f"import of '{alias.name}'"))
                elif (alias.asname or "").startswith("_") or alias.asname in BUILTINS:
                    problems.append(
                        CodeProblem(node.lineno, f"'import ... as {alias.asname}' is not allowed")
                    )
                else:
                    aliases[alias.asname or alias.name] = alias.name
        elif isinstance(node, ast.ImportFrom):
            problems.append(CodeProblem(node.lineno, "'from ... import' is not allowed"))
        elif isinstance(node, ast.FunctionDef):
            functions.append(node)
        elif index == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue
        else:
            problems.append(
                CodeProblem(node.lineno, "only imports and one function may stand at top level")
            )
    if len(functions) != 1:
        problems.append(CodeProblem(0, f"expected exactly one function, found {len(functions)}"))
    for function in functions:
        if function.name != FUNCTION_NAME:
            problems.append(
                CodeProblem(function.lineno, f"the function must be named '{FUNCTION_NAME}'")
            )
        signature = function.args
        names = tuple(a.arg for a in signature.args)
        extras = (
            signature.posonlyargs,
            signature.kwonlyargs,
            signature.defaults,
            signature.vararg,
            signature.kwarg,
        )
        if names != ARGUMENTS or any(extras):
            problems.append(
                CodeProblem(
                    function.lineno, f"the signature must be feature({', '.join(ARGUMENTS)})"
                )
            )
        if function.decorator_list:
            problems.append(CodeProblem(function.lineno, "decorators are not allowed"))
        for inner in ast.walk(function):
            if inner is not function and isinstance(inner, ast.FunctionDef | ast.Import):
                problems.append(CodeProblem(inner.lineno, "no nested functions or imports"))
    return {alias: MODULES[module] for alias, module in aliases.items()}


def _check_node(node: ast.AST, aliases: dict[str, str]) -> list[CodeProblem]:
    line = getattr(node, "lineno", 0)
    if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store | ast.Del):
        # np.pi = 4 or np.sum = np.max would change every later feature in the process
        return [CodeProblem(line, f"assigning to the attribute '.{node.attr}' is not allowed")]
    if isinstance(node, _FORBIDDEN_NODES):
        return [CodeProblem(line, f"'{type(node).__name__}' is not allowed in a feature")]
    if isinstance(node, ast.Name | ast.arg):
        name = node.id if isinstance(node, ast.Name) else node.arg
        if name.startswith("__"):
            return [CodeProblem(line, f"name '{name}' is not allowed")]
        binds = isinstance(node, ast.arg) or isinstance(node.ctx, ast.Store | ast.Del)
        if binds and (name in BUILTINS or name in aliases):
            # `isinstance = {}.get` would make a call of a builtin's name call anything
            return [CodeProblem(line, f"'{name}' names a builtin or a module; it may not be bound")]
        return []
    if (
        isinstance(node, ast.BinOp)
        and isinstance(node.op, ast.Mod)
        and isinstance(node.left, ast.Constant)
        and isinstance(node.left.value, str | bytes)
    ):
        return [CodeProblem(line, "formatting text with '%' is not allowed in a feature")]
    if isinstance(node, ast.Call) and (problem := _text_dtype(node)):
        return [CodeProblem(line, problem)]
    if isinstance(node, ast.Call):
        # Calls reach only builtins by name, or allowlisted attributes (checked below); a
        # local alias of a function (f = np.sqrt) or a computed callee ([f][0]()) is refused.
        if isinstance(node.func, ast.Name) and node.func.id not in BUILTINS:
            return [CodeProblem(line, f"call of '{node.func.id}' is not allowed")]
        if not isinstance(node.func, ast.Name | ast.Attribute):
            return [CodeProblem(line, "only named functions and methods may be called")]
        return []
    if isinstance(node, ast.Attribute):
        return _check_attribute(node, aliases)
    return []


#: The dtypes a feature may name: numbers and truth values (a text or object dtype turns any
#: object, a function or a module included, into its text, addresses and paths with it).
NUMERIC_DTYPE_KINDS = "biuf"


def _text_dtype(call: ast.Call) -> str:
    """Why a call's dtype (astype's argument, a dtype= keyword) is refused; '' if it is a
    numeric one: float, int, bool, np.<numeric type> or a numeric dtype string."""
    given = [kw.value for kw in call.keywords if kw.arg == "dtype"]
    if isinstance(call.func, ast.Attribute) and call.func.attr == "astype":
        given += call.args[:1]
    for value in given:
        if isinstance(value, ast.Name) and value.id in ("float", "int", "bool"):
            continue
        chain = _attribute_chain(value)
        if (
            len(chain) == 2
            and chain[1] in NUMPY_FUNCTIONS
            and _numeric(getattr(np, chain[1], None))
        ):
            continue
        if (
            isinstance(value, ast.Constant)
            and isinstance(value.value, str)
            and _numeric(value.value)
        ):
            continue
        return "only numeric dtypes (float, int, bool, np.float64, ...) may be named"
    return ""


def _numeric(dtype: object) -> bool:
    try:
        return np.dtype(dtype).kind in NUMERIC_DTYPE_KINDS  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return False


def _check_attribute(node: ast.Attribute, aliases: dict[str, str]) -> list[CodeProblem]:
    """Module attributes must be allowlisted functions; value attributes harmless methods."""
    line = node.lineno
    if node.attr.startswith("_"):
        return [CodeProblem(line, f"attribute '{node.attr}' is not allowed")]
    chain = _attribute_chain(node)
    if chain and chain[0] in aliases:
        module, path = aliases[chain[0]], chain[1:]
        if module == "math":
            ok = len(path) == 1 and path[0] in MATH_FUNCTIONS
        elif len(path) == 1:
            ok = path[0] in NUMPY_FUNCTIONS or path[0] in NUMPY_SUBMODULES
        else:
            ok = len(path) == 2 and path[1] in NUMPY_SUBMODULES.get(path[0], ())
        if not ok:
            return [CodeProblem(line, f"'{'.'.join(chain)}' is not on the allowlist")]
        return []
    if node.attr not in VALUE_ATTRIBUTES:
        return [CodeProblem(line, f"attribute '.{node.attr}' is not on the allowlist")]
    return []


def _attribute_chain(node: ast.AST) -> list[str]:
    """['np', 'linalg', 'norm'] for np.linalg.norm; [] when the chain does not start at a name."""
    parts: list[str] = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return []
    return [node.id, *reversed(parts)]
