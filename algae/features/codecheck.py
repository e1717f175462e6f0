"""Static checks on feature code written by a language model, before it is ever run.

The code must be one function `feature(states, scene)` using only numpy and math. An import
allowlist alone is not enough (numpy reaches the operating system through plain attribute
chains such as np.f2py.os or np.ctypeslib, and writes files with np.save), so every attribute a
feature may touch is allowlisted too. These checks are the first wall; the sandbox process that
runs the code is the second.
"""

from __future__ import annotations

import ast
import functools
import types
from dataclasses import dataclass, field

import numpy as np

from algae.text import capped, verdict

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
#: What the allowlist offers in place of numpy functions it leaves out, for the reason a
#: refusal gives (a model that reaches for np.vstack learns of np.stack at once, not after
#: guessing through its re-asks); tests/features/test_codecheck.py checks each offer is allowed.
NUMPY_INSTEAD = {
    "vstack": "np.concatenate or np.stack",
    "hstack": "np.concatenate",
    "column_stack": "np.stack(..., axis=1)",
    "row_stack": "np.stack",
    "dstack": "np.stack(..., axis=-1)",
    "sort": "np.argsort with np.take",
    "nonzero": "np.where",
    "argwhere": "np.where",
    "flatnonzero": "np.where",
    "count_nonzero": "np.sum of a comparison",
    "ptp": "np.max minus np.min",
    "average": "np.mean, or np.sum of weighted values",
    "fabs": "np.abs",
    "isnan": "np.isfinite (nan is not finite)",
    "nan_to_num": "np.where with np.isfinite",
    "apply_along_axis": "a whole-array expression",
    "vectorize": "a whole-array expression",
    "logical_xor": "np.logical_and, np.logical_or and np.logical_not",
    "heaviside": "np.where",
}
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
        object.__setattr__(self, "reason", verdict(self.reason, MAX_REASON_CHARACTERS))

    def __str__(self) -> str:
        return f"line {self.line}: {self.reason}" if self.line else self.reason


#: A feature is a few lines; far longer code is refused before it is parsed (deeply nested
#: expressions exhaust the parser's recursion).
MAX_SOURCE_CHARACTERS = 20_000


def allowed_api() -> str:
    """What a feature's code may name, in words, made from the allowlists the checks use: the
    synthesize prompts quote it, so that a model learns the rules before its code is refused
    and the prompt cannot drift from the checks."""
    submodules = "; ".join(
        f"np.{name}: " + ", ".join(sorted(functions))
        for name, functions in sorted(NUMPY_SUBMODULES.items())
    )
    return "\n".join(
        [
            "- numpy, imported as np (np.<name>): "
            + ", ".join(sorted(NUMPY_FUNCTIONS | NUMPY_TYPES)),
            f"- {submodules}",
            "- math (math.<name>): " + ", ".join(sorted(MATH_FUNCTIONS)),
            "- methods and properties of your own values (arrays, lists, dicts, numbers): "
            + ", ".join(sorted(VALUE_ATTRIBUTES)),
            "- built-in names: " + ", ".join(sorted(BUILTINS)),
            "Nothing else: any other function, module, attribute or import is refused, and so "
            "is formatting text.",
        ]
    )


def check_feature_code(source: str) -> list[CodeProblem]:
    """Every reason to refuse the code; an empty list means it may be run in the sandbox."""
    return list(_problems(source))


#: Distinct sources a process keeps the verdict of: a stage checks the same few features before
#: every sandbox batch (evaluate: every code of a run, once per run), and a parse and walk of
#: the tree costs milliseconds each time.
CHECKED_SOURCES = 4096


@functools.lru_cache(maxsize=CHECKED_SOURCES)
def _problems(source: str) -> tuple[CodeProblem, ...]:
    """check_feature_code's verdict, memoized: it depends on the source alone."""
    if len(source) > MAX_SOURCE_CHARACTERS:
        return (
            CodeProblem(
                0, f"the code has {len(source)} characters, more than {MAX_SOURCE_CHARACTERS}"
            ),
        )
    try:
        tree = ast.parse(source)
    except SyntaxError as exc:
        return (CodeProblem(exc.lineno or 0, f"syntax error: {exc.msg}"),)
    except (ValueError, RecursionError, MemoryError) as exc:
        return (CodeProblem(0, f"the code cannot be parsed ({type(exc).__name__})"),)
    problems: list[CodeProblem] = []
    aliases = _check_module_level(tree, problems)
    try:
        places = _places(tree, aliases)
        arrays = _array_names(tree, aliases)
        for node in ast.walk(tree):
            problems += _check_node(node, aliases, places, arrays)
        problems += _undefined_names(tree, _bound_names(tree) | set(aliases) | BUILTINS)
    except RecursionError:
        return (CodeProblem(0, "the code is nested too deeply"),)
    return tuple(_summarised(problems))


#: The most problems one verdict lists, and the longest each reason may be: a re-ask quotes
#: them, and code written to be refused (a chain of 19 kB) must not make a verdict of MBs.
MAX_PROBLEMS = 10
MAX_REASON_CHARACTERS = 300
#: The most characters of the code a reason quotes.
MAX_QUOTE_CHARACTERS = 60


def _summarised(problems: list[CodeProblem]) -> list[CodeProblem]:
    """Each distinct problem once, at most MAX_PROBLEMS of them, then how many more there are."""
    distinct = list(dict.fromkeys(problems))
    if len(distinct) <= MAX_PROBLEMS:
        return distinct
    more = len(distinct) - MAX_PROBLEMS
    return [*distinct[:MAX_PROBLEMS], CodeProblem(0, f"and {more} more problems")]


def _quoted(text: str) -> str:
    """Code as a reason quotes it: at most MAX_QUOTE_CHARACTERS of it."""
    return capped(text, MAX_QUOTE_CHARACTERS)


#: numpy names a feature may use only as a type: in an annotation or isinstance's second
#: argument. Called, np.ndarray builds an array over raw memory (an object array from any
#: buffer reaches every Python object).
NUMPY_TYPES = frozenset({"ndarray"})
#: Properties of a value that are data, not methods: they may stand anywhere.
VALUE_PROPERTIES = frozenset({"T", "ndim", "shape", "size"})
#: Methods that may be handed over as a function (map's first argument, a key=): dict.get
#: returns what the dict holds, whatever it is called with.
PASSABLE_METHODS = frozenset({"get"})
#: Dict views that support set operations (keys() | other is a set, ordered by hashes).
SET_LIKE_VIEWS = frozenset({"keys", "items"})
#: Builtins that take a function and call it: map's first argument, the key= of the others.
FUNCTION_TAKERS = {"map": None, "sorted": "key", "min": "key", "max": "key"}
#: Reductions: with where= they leave out entries of their input, not of their output (the
#: ones without an identity refuse a where= without initial=).
REDUCTIONS = frozenset(
    {"all", "any", "amax", "amin", "max", "mean", "min", "nanmax", "nanmean", "nanmin"}
    | {"prod", "std", "sum"}
)
#: Calls whose result is a new, filled array: what out= may be given when where= masks it.
FILLED_ARRAYS = frozenset({"zeros", "zeros_like", "ones", "ones_like", "full", "full_like"})
FILLED_COPIES = frozenset({"copy", "astype"})
#: Where numpy reads a dtype from a positional argument: its index, for np.<name>(...) and,
#: one less (no leading array), for the array method of the same name.
POSITIONAL_DTYPES = {
    "array": 1,
    "asarray": 1,
    "zeros": 1,
    "ones": 1,
    "zeros_like": 1,
    "ones_like": 1,
    "full": 2,
    "full_like": 2,
    "sum": 2,
    "mean": 2,
    "prod": 2,
    "cumsum": 2,
    "std": 2,
    "nanmean": 2,
    "arange": 3,
    "eye": 3,
    "trace": 4,
    "linspace": 5,
}
METHOD_DTYPES = {"astype": 0, "sum": 1, "mean": 1, "prod": 1, "cumsum": 1, "std": 1}
#: ufunc keywords that choose the loop a ufunc runs (an object loop among them).
LOOP_KEYWORDS = frozenset({"signature", "sig", "extobj"})


@dataclass
class _Places:
    """Where in the code each node stands, by id: what the value checks read. A function, a
    method or a module is only ever called or named, never handed on as a value: handed on
    (map(arr.astype, ['U300']), np.full(1, np.linalg)) it escapes the checks of its call, and
    in a set its place follows its heap address."""

    #: the function of a call
    callees: set[int] = field(default_factory=set)
    #: an argument numpy reads as a dtype
    dtypes: set[int] = field(default_factory=set)
    #: an annotation, or isinstance's second argument (or an element of its tuple)
    types: set[int] = field(default_factory=set)
    #: a function handed to a builtin that calls it (map's first argument, key=)
    functions: set[int] = field(default_factory=set)
    #: the object of an attribute access (np in np.sum)
    owners: set[int] = field(default_factory=set)
    #: a value used up where it stands: iterated over, tested with `in`, given to a builtin
    consumed: set[int] = field(default_factory=set)


def _places(tree: ast.Module, aliases: dict[str, str]) -> _Places:
    places = _Places()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            places.owners.add(id(node.value))
        elif isinstance(node, ast.arg | ast.AnnAssign) and node.annotation is not None:
            places.types |= _type_nodes(node.annotation)
        elif isinstance(node, ast.FunctionDef) and node.returns is not None:
            places.types |= _type_nodes(node.returns)
        elif isinstance(node, ast.For | ast.comprehension):
            places.consumed.add(id(node.iter))
        elif isinstance(node, ast.Compare):
            places.consumed |= {
                id(c)
                for op, c in zip(node.ops, node.comparators, strict=True)
                if isinstance(op, ast.In | ast.NotIn)
            }
        elif isinstance(node, ast.Call):
            _call_places(node, places, aliases)
    return places


def _call_places(call: ast.Call, places: _Places, aliases: dict[str, str]) -> None:
    places.callees.add(id(call.func))
    places.dtypes |= {id(value) for value in _dtype_arguments(call, aliases)}
    if not isinstance(call.func, ast.Name) or call.func.id not in BUILTINS:
        return
    name = call.func.id
    places.consumed |= {id(a) for a in call.args} | {id(k.value) for k in call.keywords}
    if name == "isinstance" and len(call.args) == 2:
        second = call.args[1]
        places.types |= {
            id(t) for t in (second.elts if isinstance(second, ast.Tuple) else [second])
        }
    if name in FUNCTION_TAKERS:
        keyword = FUNCTION_TAKERS[name]
        if keyword is None:
            places.functions |= {id(a) for a in call.args[:1]}
        else:
            places.functions |= {id(k.value) for k in call.keywords if k.arg == keyword}


def _type_nodes(annotation: ast.expr) -> set[int]:
    """The names in an annotation: itself, or the parts of a subscripted one (list[float]);
    never anything inside a call, since an annotation is evaluated where the function is
    defined and a call in it would run."""
    if isinstance(annotation, ast.Subscript):
        return {id(annotation)} | _type_nodes(annotation.value) | _type_nodes(annotation.slice)
    if isinstance(annotation, ast.Tuple):
        return {n for e in annotation.elts for n in _type_nodes(e)}
    if isinstance(annotation, ast.Name | ast.Attribute | ast.Constant):
        return {id(annotation)}
    return set()


def _dtype_arguments(call: ast.Call, aliases: dict[str, str]) -> list[ast.expr]:
    """The arguments of a call that numpy may read as a dtype: a dtype= keyword, and the
    positional place numpy gives it (np.array(x, 'U300'), x.astype('U300'), x.sum(0, 'U'))."""
    given = [kw.value for kw in call.keywords if kw.arg == "dtype"]
    if isinstance(call.func, ast.Attribute):
        chain = _attribute_chain(call.func)
        module_call = len(chain) == 2 and aliases.get(chain[0]) == "np"
        table = POSITIONAL_DTYPES if module_call else METHOD_DTYPES
        index = table.get(call.func.attr)
        if index is not None and index < len(call.args):
            given.append(call.args[index])
    return given


def _array_names(tree: ast.Module, aliases: dict[str, str]) -> set[str]:
    """Names that surely hold a new, filled array: every binding of them is `name = ` a call
    of FILLED_ARRAYS or FILLED_COPIES (or an augmented assignment, which keeps an array one).
    Such a name may be the out= of a masked call; any other (None among them) may not."""
    made: dict[str, bool] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
            if isinstance(target, ast.Name):
                made[target.id] = made.get(target.id, True) and _filled_array(
                    node.value, set(), aliases
                )
                continue
        if isinstance(node, ast.AugAssign):
            continue
        for inner in _stored_names(node):
            made[inner] = False
    return {name for name, filled in made.items() if filled}


def _stored_names(node: ast.AST) -> list[str]:
    """Names a statement or an expression binds (not counting the plain `x = ...` handled by
    _array_names): unpacking, loop and comprehension targets, annotated names, arguments."""
    if isinstance(node, ast.Assign):
        targets: list[ast.AST] = list(node.targets)
    elif isinstance(node, ast.For | ast.comprehension | ast.AnnAssign):
        targets = [node.target]
    elif isinstance(node, ast.arguments):
        return [a.arg for a in node.args]
    else:
        return []
    return [n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)]


def _filled_array(node: ast.AST, arrays: set[str], aliases: dict[str, str]) -> bool:
    """Whether the expression is surely a new, filled array (or a name of one, or a tuple of
    them): np.zeros_like(x), x.copy(), np.full(n, 0.0), a name from _array_names."""
    if isinstance(node, ast.Name):
        return node.id in arrays
    if isinstance(node, ast.Tuple):
        return bool(node.elts) and all(_filled_array(e, arrays, aliases) for e in node.elts)
    if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
        return False
    chain = _attribute_chain(node.func)
    if len(chain) == 2 and aliases.get(chain[0]) == "np":
        return chain[1] in FILLED_ARRAYS
    return node.func.attr in FILLED_COPIES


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


def _check_node(
    node: ast.AST, aliases: dict[str, str], places: _Places, arrays: set[str]
) -> list[CodeProblem]:
    line = getattr(node, "lineno", 0)
    if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store | ast.Del):
        # np.pi = 4 or np.sum = np.max would change every later feature in the process
        return [
            CodeProblem(line, f"assigning to the attribute '.{_quoted(node.attr)}' is not allowed")
        ]
    if isinstance(node, _FORBIDDEN_NODES):
        return [CodeProblem(line, f"'{type(node).__name__}' is not allowed in a feature")]
    if isinstance(node, ast.Name | ast.arg):
        return _check_name(node, aliases, places)
    if isinstance(node, ast.BinOp | ast.AugAssign) and isinstance(node.op, ast.Mod):
        return _check_modulo(node)
    if isinstance(node, ast.Call):
        return _check_call(node, aliases, places, arrays)
    if isinstance(node, ast.Attribute) and id(node) not in places.owners:
        return _check_attribute(node, aliases, places)
    return []


def _check_name(node: ast.Name | ast.arg, aliases: dict[str, str], places: _Places):
    line = node.lineno
    name = node.id if isinstance(node, ast.Name) else node.arg
    if name.startswith("__"):
        return [CodeProblem(line, f"name '{_quoted(name)}' is not allowed")]
    binds = isinstance(node, ast.arg) or isinstance(node.ctx, ast.Store | ast.Del)
    if binds and (name in BUILTINS or name in aliases):
        # `isinstance = {}.get` would make a call of a builtin's name call anything
        return [CodeProblem(line, f"'{name}' names a builtin or a module; it may not be bound")]
    if binds:
        return []
    if name in aliases and id(node) not in places.owners:
        # np as a value: its text holds the venv's path, in a set its place an address
        return [CodeProblem(line, f"the module '{name}' may only be used as in {name}.<name>")]
    at = id(node)
    if name in BUILTINS and not (
        at in places.callees or at in places.types or at in places.dtypes or at in places.functions
    ):
        return [
            CodeProblem(
                line,
                f"'{name}' may only be called, named as a type or dtype, or given to "
                "map/sorted/min/max to call",
            )
        ]
    return []


def _check_modulo(node: ast.BinOp | ast.AugAssign) -> list[CodeProblem]:
    """'%' on text formats it (the text of an object holds its address); the sandbox refuses
    text on its left while it runs (algae.features.guards), this refuses what is plain here."""
    line = node.lineno
    left = node.left if isinstance(node, ast.BinOp) else node.target
    if isinstance(left, ast.Constant) and isinstance(left.value, str | bytes):
        return [CodeProblem(line, "formatting text with '%' is not allowed in a feature")]
    if isinstance(node, ast.AugAssign) and not isinstance(left, ast.Name):
        return [CodeProblem(line, "'%=' is allowed only on a plain name (x %= 2.0)")]
    return []


def _check_call(
    call: ast.Call, aliases: dict[str, str], places: _Places, arrays: set[str]
) -> list[CodeProblem]:
    line = call.lineno
    # Calls reach only builtins by name, or allowlisted attributes (checked below); a
    # local alias of a function (f = np.sqrt) or a computed callee ([f][0]()) is refused.
    if isinstance(call.func, ast.Name) and call.func.id not in BUILTINS:
        return [CodeProblem(line, f"call of '{_quoted(call.func.id)}' is not allowed")]
    if not isinstance(call.func, ast.Name | ast.Attribute):
        return [CodeProblem(line, "only named functions and methods may be called")]
    if any(kw.arg is None for kw in call.keywords):
        return [CodeProblem(line, "'**' in a call is not allowed: it hides its keywords")]
    if any(kw.arg in LOOP_KEYWORDS for kw in call.keywords):
        return [CodeProblem(line, "choosing a ufunc's loop (signature=) is not allowed")]
    problems = [CodeProblem(line, p) for p in _dtype_problems(call, aliases)]
    if problem := _unmasked_output(call, aliases, arrays):
        problems.append(CodeProblem(line, problem))
    if (
        isinstance(call.func, ast.Attribute)
        and call.func.attr in SET_LIKE_VIEWS
        and id(call) not in places.consumed
    ):
        problems.append(
            CodeProblem(
                line,
                f"'.{call.func.attr}()' may only be iterated over, tested with 'in' or given "
                "to a builtin (list, sorted, ...): its set operations order by hashes",
            )
        )
    return problems


def _unmasked_output(call: ast.Call, aliases: dict[str, str], arrays: set[str]) -> str:
    """Why a where= is refused: outside a reduction, the entries its mask leaves out are
    those of out=, and without an out= (or with out=None) they are whatever the memory held
    (heap addresses, another code's values), so out= must surely be a new, filled array."""
    keywords = {kw.arg: kw.value for kw in call.keywords}
    if "where" not in keywords or not isinstance(call.func, ast.Attribute):
        return ""
    if call.func.attr in REDUCTIONS:
        return ""
    out = keywords.get("out")
    if out is not None and _filled_array(out, arrays, aliases):
        return ""
    return (
        "where= needs out= a new filled array (out=np.zeros_like(x), or a name assigned "
        "one): the entries the mask leaves out are otherwise whatever the memory held"
    )


#: The dtypes a feature may name: numbers and truth values (a text or object dtype turns any
#: object, a function or a module included, into its text, addresses and paths with it).
NUMERIC_DTYPE_KINDS = "biuf"


def _dtype_problems(call: ast.Call, aliases: dict[str, str]) -> list[str]:
    """Why a call's dtypes (wherever numpy reads one, see _dtype_arguments) are refused;
    none if each is float, int, bool, np.<numeric type> or a numeric dtype string."""
    for value in _dtype_arguments(call, aliases):
        if isinstance(value, ast.Name) and value.id in ("float", "int", "bool"):
            continue
        chain = _attribute_chain(value)
        if (
            len(chain) == 2
            and aliases.get(chain[0]) == "np"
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
        return ["only numeric dtypes (float, int, bool, np.float64, 'f8', ...) may be named"]
    return []


def _numeric(dtype: object) -> bool:
    try:
        return np.dtype(dtype).kind in NUMERIC_DTYPE_KINDS  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return False


def _check_attribute(
    node: ast.Attribute, aliases: dict[str, str], places: _Places
) -> list[CodeProblem]:
    """A whole chain of attributes (np.linalg.norm), checked once: one problem however long
    it is. Module attributes must be allowlisted, value attributes harmless methods; a
    function or a method is only called, a numpy type only named as a type or dtype."""
    line = node.lineno
    chain, (_, names) = _attribute_chain(node), _attribute_walk(node)
    hidden = next((name for name in names if name.startswith("_")), None)
    if hidden is not None:
        return [CodeProblem(line, f"attribute '{_quoted(hidden)}' is not allowed")]
    if chain and chain[0] in aliases:
        return _check_module_attribute(node, chain, aliases[chain[0]], places)
    at = id(node)
    if node.attr not in VALUE_ATTRIBUTES:
        return [CodeProblem(line, f"attribute '.{_quoted(node.attr)}' is not on the allowlist")]
    if node.attr in VALUE_PROPERTIES or at in places.callees:
        return []
    if node.attr in PASSABLE_METHODS and at in places.functions:
        return []
    return [CodeProblem(line, f"the method '.{node.attr}' may only be called")]


def _check_module_attribute(
    node: ast.Attribute, chain: list[str], module: str, places: _Places
) -> list[CodeProblem]:
    line, at, path = node.lineno, id(node), chain[1:]
    if module == "math":
        ok = len(path) == 1 and path[0] in MATH_FUNCTIONS
    elif len(path) == 1:
        ok = path[0] in NUMPY_FUNCTIONS or path[0] in NUMPY_SUBMODULES or path[0] in NUMPY_TYPES
    else:
        ok = len(path) == 2 and path[1] in NUMPY_SUBMODULES.get(path[0], ())
    if not ok:
        instead = NUMPY_INSTEAD.get(path[-1]) if module == "np" and len(path) == 1 else None
        hint = f" ({instead} would do)" if instead else ""
        return [CodeProblem(line, f"'{_quoted('.'.join(chain))}' is not on the allowlist{hint}")]
    member = _member(module, path)
    if path[-1] in NUMPY_TYPES and module == "np":
        if at in places.types:
            return []
        return [CodeProblem(line, f"'{'.'.join(chain)}' is not on the allowlist")]
    if isinstance(member, types.ModuleType):
        return [
            CodeProblem(line, f"the module '{'.'.join(chain)}' may only be used through its names")
        ]
    if at in places.callees or not callable(member):
        return []
    if isinstance(member, type) and (at in places.types or at in places.dtypes):
        return []
    return [CodeProblem(line, f"'{'.'.join(chain)}' may only be called, not used as a value")]


def _member(module: str, path: list[str]) -> object:
    """The object an allowlisted chain names (math.pi, np.linalg.norm)."""
    import math

    value: object = math if module == "math" else np
    for name in path:
        value = getattr(value, name)
    return value


def _attribute_walk(node: ast.AST) -> tuple[ast.AST, list[str]]:
    """What an attribute chain starts at, and its attribute names in order: (np, ['linalg',
    'norm']) for np.linalg.norm, (the call, ['T']) for f().T."""
    names: list[str] = []
    while isinstance(node, ast.Attribute):
        names.append(node.attr)
        node = node.value
    return node, names[::-1]


def _attribute_chain(node: ast.AST) -> list[str]:
    """['np', 'linalg', 'norm'] for np.linalg.norm; [] when the chain does not start at a name."""
    base, names = _attribute_walk(node)
    return [base.id, *names] if isinstance(base, ast.Name) else []
