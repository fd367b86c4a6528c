"""Safe curve expressions in x, as configs write them: ``curve = "-x*sin(x)**4 + 10*sin(x) + 5"``.

A config's text is parsed with :func:`ast.parse` (``mode="eval"``) and the syntax tree is walked into a
numpy closure; nothing is ever handed to Python's evaluator. Allowed are

- numbers (finite; integers are taken as floats, so ``9**9**9`` overflows to inf instead of hanging),
- the variable ``x`` and the constants ``pi`` and ``e``,
- the operators ``+ - * / **``, unary ``-`` and ``+``, parentheses,
- calls with one positional argument of the functions in :data:`FUNCTIONS` (numpy's ufuncs of that name).

Anything else (attribute access, other names, subscripts, lambdas, comparisons, keyword arguments, ...) is
rejected with a :class:`~curveplan.errors.ConfigError` that names the offending token.

Example::

    f = Expression.parse("-x*sin(x)**4 + 10*sin(x) + 5", "upper")
    f(np.linspace(0.0, 1.0, 5))        # ndarray of 5 values
    f.derivative(np.array([1.0]))      # central difference, see Expression.derivative
"""

from __future__ import annotations

import ast
import dataclasses
import math
from collections.abc import Callable

import numpy as np

from .errors import ConfigError

__all__ = ["Expression", "FUNCTIONS", "CONSTANTS", "MAX_LENGTH", "MAX_DEPTH"]

#: The functions an expression may call, each with one argument (numpy's ufuncs).
FUNCTIONS: dict[str, np.ufunc] = {
    name: getattr(np, name) for name in (
        "sin", "cos", "tan", "arcsin", "arccos", "arctan", "sinh", "cosh", "tanh", "arcsinh", "arccosh",
        "arctanh", "exp", "expm1", "log", "log10", "log2", "log1p", "sqrt", "cbrt", "abs", "sign", "floor",
        "ceil")
}

#: The named constants an expression may use (besides the variable ``x``).
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}

#: The longest expression text accepted (characters); longer text is refused before parsing.
MAX_LENGTH = 2000

#: The deepest nesting of operations accepted: the closure built from the tree calls itself once per level,
#: so a deeper tree could overflow the stack when evaluated, long after it parsed.
MAX_DEPTH = 200

#: A closure of the tree: x to f(x), or to a float where the subtree is a constant (Expression.__call__
#: broadcasts it to x's shape).
_Fn = Callable[[np.ndarray], np.ndarray | float]

_BINARY: dict[type, tuple[str, np.ufunc]] = {
    ast.Add: ("+", np.add), ast.Sub: ("-", np.subtract), ast.Mult: ("*", np.multiply),
    ast.Div: ("/", np.divide), ast.Pow: ("**", np.power),
}
_UNARY: dict[type, tuple[str, np.ufunc]] = {
    ast.USub: ("-", np.negative), ast.UAdd: ("+", np.positive),
}
#: How a rejected node is named in the message (tokens as the user typed them, where there is one).
_TOKENS: dict[type, str] = {
    ast.Lambda: "lambda", ast.Subscript: "[", ast.Compare: "comparison", ast.BoolOp: "and/or",
    ast.IfExp: "if", ast.Starred: "*", ast.Dict: "{", ast.Set: "{", ast.List: "[", ast.Tuple: ",",
    ast.ListComp: "[", ast.SetComp: "{", ast.DictComp: "{", ast.GeneratorExp: "(", ast.NamedExpr: ":=",
    ast.JoinedStr: "f-string", ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield",
    ast.Slice: ":",
}
_OPERATORS: dict[type, str] = {
    ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.LShift: "<<", ast.RShift: ">>", ast.BitOr: "|",
    ast.BitXor: "^", ast.BitAnd: "&", ast.Invert: "~", ast.Not: "not", ast.Eq: "==", ast.NotEq: "!=",
    ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Is: "is", ast.IsNot: "is not", ast.In: "in",
    ast.NotIn: "not in",
}


@dataclasses.dataclass(frozen=True, eq=False)
class Expression:
    """A parsed curve expression y = f(x), callable on numpy arrays.

    Build it with :meth:`parse`. Calling it evaluates element-wise under ``np.errstate(all="ignore")``: a
    value outside a function's domain or an overflow gives nan or inf, never a warning or an exception;
    callers that need finite values check with ``np.isfinite`` (obstacle kinds do, over their x-range).

    :ivar text: the expression as written.
    """

    text: str
    _fn: _Fn = dataclasses.field(repr=False)

    @classmethod
    def parse(cls, text: str, key: str) -> Expression:
        """Parse *text*; *key* is the config key named in errors.

        :raises ConfigError: the text does not parse, or uses something outside the allowed grammar (the
            message names the offending token).
        """
        if not isinstance(text, str):
            raise ConfigError(key, f"expected an expression in x as a string, got {text!r}")
        if len(text) > MAX_LENGTH:
            raise ConfigError(key, f"expression longer than {MAX_LENGTH} characters")
        if not text.strip():
            raise ConfigError(key, "empty expression; expected a function of x such as '2*sin(x) + 1'")
        shown = repr(text) if len(text) <= 60 else repr(text[:57] + "...")  # errors stay one readable line
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as err:
            where = f" at column {err.offset}" if err.offset else ""
            raise ConfigError(key, f"expression {shown} does not parse{where}: {err.msg}") from None
        except (ValueError, RecursionError, MemoryError):
            raise ConfigError(key, f"expression {shown} does not parse (too deeply nested or invalid)") from None
        if _depth(tree.body) > MAX_DEPTH:
            raise ConfigError(key, f"expression {shown} nests operations more than {MAX_DEPTH} deep")
        return cls(text, _closure(tree.body, key))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """f(x), element-wise: a float array of x's shape."""
        x = np.asarray(x, dtype=float)
        with np.errstate(all="ignore"):
            y = self._fn(x)
            return np.asarray(y, dtype=float) + np.zeros_like(x)

    def derivative(self, x: np.ndarray) -> np.ndarray:
        """f'(x), numerically: the central difference with step h = 1e-6 (1 + |x|).

        Its error is O(h^2 f''') plus rounding of about 1e-10 |f| / h; good to about 6 digits for smooth
        curves, meaningless at kinks (``abs``, ``floor``) and where f is not finite.
        """
        x = np.asarray(x, dtype=float)
        h = 1e-6 * (1.0 + np.abs(x))
        return (self(x + h) - self(x - h)) / (2.0 * h)

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Expression) and other.text == self.text

    def __hash__(self) -> int:
        return hash(self.text)

    def __reduce__(self) -> tuple[object, ...]:
        # The closure does not pickle; the text does, and parsing it again gives the same function.
        return (Expression.parse, (self.text, "expression"))


def _reject(key: str, token: str, what: str) -> ConfigError:
    return ConfigError(key, f"{token!r} is not allowed in an expression ({what}); allowed: numbers, x, "
                            f"{', '.join(CONSTANTS)}, + - * / **, parentheses and the functions "
                            f"{', '.join(FUNCTIONS)}")


def _closure(node: ast.AST, key: str) -> _Fn:
    """The closure computing *node* from x; raises ConfigError for any node outside the grammar."""
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _reject(key, repr(value), "only real numbers are constants")
        if isinstance(value, int) and abs(value) > 2**1023:
            raise _reject(key, str(value)[:20], "number too large")
        number = float(value)
        if not math.isfinite(number):
            raise _reject(key, str(value), "numbers must be finite")
        return lambda x: number
    if isinstance(node, ast.Name):
        if node.id == "x":
            return lambda x: x
        if node.id in CONSTANTS:
            constant = CONSTANTS[node.id]
            return lambda x: constant
        if node.id in FUNCTIONS:
            raise _reject(key, node.id, "a function must be called, e.g. sin(x)")
        raise _reject(key, node.id, "unknown name")
    if isinstance(node, ast.BinOp):
        op: type[ast.AST] = type(node.op)  # (the UnaryOp branch below reuses the name for an ast.unaryop)
        if op not in _BINARY:
            raise _reject(key, _OPERATORS.get(op, op.__name__), "unsupported operator")
        left, right = _closure(node.left, key), _closure(node.right, key)
        ufunc = _BINARY[op][1]
        return lambda x: ufunc(left(x), right(x))
    if isinstance(node, ast.UnaryOp):
        op = type(node.op)
        if op not in _UNARY:
            raise _reject(key, _OPERATORS.get(op, op.__name__), "unsupported operator")
        operand = _closure(node.operand, key)
        unary = _UNARY[op][1]
        return lambda x: unary(operand(x))
    if isinstance(node, ast.Call):
        func = node.func
        if isinstance(func, ast.Attribute):
            _closure(func.value, key)  # name the innermost offence first, e.g. __import__ in __import__('os').system
            raise _reject(key, f".{func.attr}", "attribute access")
        if not isinstance(func, ast.Name):
            raise _reject(key, _TOKENS.get(type(func), type(func).__name__), "only named functions can be called")
        if func.id not in FUNCTIONS:
            raise _reject(key, func.id, "unknown function")
        if node.keywords:
            kw = node.keywords[0]
            raise _reject(key, f"{kw.arg}=" if kw.arg else "**", "keyword arguments")
        if len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise _reject(key, func.id, f"takes exactly one argument, got {len(node.args)}")
        arg = _closure(node.args[0], key)
        ufunc = FUNCTIONS[func.id]
        return lambda x: ufunc(arg(x))
    if isinstance(node, ast.Attribute):
        _closure(node.value, key)
        raise _reject(key, f".{node.attr}", "attribute access")
    if isinstance(node, ast.Subscript):
        _closure(node.value, key)
        raise _reject(key, "[", "subscripts")
    if isinstance(node, ast.Tuple) and not node.elts:
        raise _reject(key, "()", "tuples")
    if isinstance(node, ast.Compare):
        raise _reject(key, _OPERATORS.get(type(node.ops[0]), "comparison"), "comparisons")
    if isinstance(node, ast.BoolOp):
        raise _reject(key, "and" if isinstance(node.op, ast.And) else "or", "boolean operators")
    raise _reject(key, _TOKENS.get(type(node), type(node).__name__), "unsupported syntax")


def _depth(node: ast.AST) -> int:
    """The depth of the syntax tree below *node*, counted without recursion."""
    deepest, stack = 0, [(node, 1)]
    while stack:
        item, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(item))
    return deepest
