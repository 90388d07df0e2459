"""Case variables and expressions of a _Def.xml, evaluated by a small safe parser (never Python's eval).

GenCase lets numeric attributes be expressions (``x="#Dp*4"``), text embed ``[expr]`` (``file="[CaseName]_[Dp*100]"``)
and the command stream define variables (``<newvar>``, ``<newvarcte>``, ``<setvar>``, ...; case-xml.md 4.12).
:class:`Evaluator` owns the variable table and turns attribute values into numbers, integers, booleans, texts and
vectors with error messages that name ``file:line <element>`` and the attribute, so a user finds the bad spot.

Grammar (lowest precedence first): ``||``, ``&&``, ``== !=``, ``< <= > >=``, ``+ -``, ``* / %``, unary ``- + !``,
``^``/``**`` (right associative, binds tighter than unary minus: ``-2^2 = -4``), then numbers, ``"strings"``,
variables, ``name[expr]`` (array element: ``x[1+1]`` is the variable ``x2``), ``f(args)`` and parentheses.
Comparisons and logic give 1 or 0; ``true``/``false`` are 1/0. Variable names are case sensitive (as GenCase's
``-evars``); function names and the constants ``PI``/``E`` are not.
"""

from __future__ import annotations

import fnmatch
import math
import random
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from formats.errors import CaseError, where

__all__ = ["REQUIRED", "Evaluator", "ExpressionError", "format_value", "parse_expression"]


class _Required:
    """Marker type of :data:`REQUIRED` (a missing attribute is an error)."""

    _instance: _Required | None = None

    def __new__(cls) -> _Required:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "REQUIRED"


#: default value meaning "the attribute must be present"
REQUIRED: Any = _Required()

Value = float | str


class ExpressionError(Exception):
    """Syntax or evaluation error inside one expression (turned into a CaseError with a location by the caller)."""


# --------------------------------------------------------------------------------------------------- tokenizer
_TOKEN_RE = re.compile(
    r"""\s*(?:
        (?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
      | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
      | (?P<str>"[^"]*"|'[^']*')
      | (?P<op>\*\*|==|!=|<=|>=|&&|\|\||[-+*/%^()<>!,\[\]])
    )""",
    re.VERBOSE,
)


def _tokenize(text: str) -> list[tuple[str, str]]:
    tokens: list[tuple[str, str]] = []
    pos = 0
    n = len(text)
    while pos < n:
        if text[pos].isspace():
            pos += 1
            continue
        m = _TOKEN_RE.match(text, pos)
        if m is None or m.end() == pos:
            raise ExpressionError(f"unexpected character {text[pos]!r} at position {pos + 1}")
        kind = m.lastgroup or ""
        tokens.append((kind, m.group(kind)))
        pos = m.end()
    tokens.append(("end", ""))
    return tokens


# --------------------------------------------------------------------------------------------------- functions
def _c_round(v: float) -> float:
    """Round half away from zero, as C's round() does (Python's round is banker's rounding)."""
    return math.copysign(math.floor(abs(v) + 0.5), v)


def _wavelength(gravity: float, depth: float, period: float) -> float:
    """Linear wave length L from the dispersion relation L = g T^2/(2 pi) tanh(2 pi d / L) (fixed-point iteration)."""
    g = abs(gravity)
    if g <= 0 or depth <= 0 or period <= 0:
        raise ExpressionError("wavelength(gravity,depth,period) needs non-zero gravity and positive depth and period")
    l0 = g * period * period / (2.0 * math.pi)
    length = l0
    for _ in range(200):
        new = l0 * math.tanh(2.0 * math.pi * depth / length)
        if abs(new - length) <= 1e-12 * l0:
            return new
        length = 0.5 * (length + new)
    return length


def _fmod(a: float, b: float) -> float:
    if b == 0:
        raise ExpressionError("fmod by zero")
    return math.fmod(a, b)


def _div(a: float, b: float) -> float:
    if b == 0:
        raise ExpressionError("division by zero")
    return a / b


def _checked(fn: Callable[..., float], name: str) -> Callable[..., float]:
    def call(*args: float) -> float:
        try:
            return float(fn(*args))
        except (ValueError, OverflowError) as exc:
            raise ExpressionError(f"{name}({', '.join(format_value(a) for a in args)}): {exc}") from None

    return call


_MATH: dict[str, tuple[Callable[..., float], tuple[int, ...]]] = {
    "float": (float, (1,)),
    "int": (lambda a: float(math.trunc(a)), (1,)),
    "floor": (lambda a: float(math.floor(a)), (1,)),
    "ceil": (lambda a: float(math.ceil(a)), (1,)),
    "round": (_c_round, (1,)),
    "min": (min, (2, 3)),
    "max": (max, (2, 3)),
    "abs": (abs, (1,)),
    "fmod": (_fmod, (2,)),
    "sqrt": (_checked(math.sqrt, "sqrt"), (1,)),
    "exp": (_checked(math.exp, "exp"), (1,)),
    "log": (_checked(math.log, "log"), (1,)),
    "log10": (_checked(math.log10, "log10"), (1,)),
    "pow": (_checked(math.pow, "pow"), (2,)),
    "sin": (math.sin, (1,)),
    "cos": (math.cos, (1,)),
    "tan": (math.tan, (1,)),
    "sindg": (lambda a: math.sin(math.radians(a)), (1,)),
    "cosdg": (lambda a: math.cos(math.radians(a)), (1,)),
    "tandg": (lambda a: math.tan(math.radians(a)), (1,)),
    "sinh": (_checked(math.sinh, "sinh"), (1,)),
    "cosh": (_checked(math.cosh, "cosh"), (1,)),
    "tanh": (math.tanh, (1,)),
    "asin": (_checked(math.asin, "asin"), (1,)),
    "acos": (_checked(math.acos, "acos"), (1,)),
    "atan": (math.atan, (1,)),
    "atan2": (math.atan2, (2,)),
    "pi": (lambda: math.pi, (0,)),
    "e": (lambda: math.e, (0,)),
    "eval": (lambda c, a, b: a if c != 0 else b, (3,)),
    "wavelength": (_wavelength, (3,)),
    "roundpos": (lambda p, pmin, dp: pmin + _c_round((p - pmin) / dp) * dp if dp > 0 else p, (3,)),
}
#: functions GenCase documents whose exact semantics are unknown: rejected by name instead of guessed
_UNSUPPORTED_FUNCTIONS = {"fmodr"}
_CONSTANTS = {"pi": math.pi, "e": math.e}


def format_value(v: Value) -> str:
    """Format a value for ``[expr]`` interpolation: texts as they are, integral numbers without decimals, else %g.

    GenCase prints variables with %g (its log shows ``H=[0.0147224]``); integral values below 1e15 are printed in
    full so that ids and counts in file names never turn into ``1e+06``.
    """
    if isinstance(v, str):
        return v
    if math.isfinite(v) and v == math.floor(v) and abs(v) < 1e15:
        return str(int(v))
    return f"{v:g}"


# --------------------------------------------------------------------------------------------------- parser
class _Parser:
    """Recursive-descent parser that evaluates while it parses (expressions are short and evaluated once)."""

    def __init__(self, text: str, lookup: Callable[[str], Value], call: Callable[[str, list[Value]], Value]):
        self.tokens = _tokenize(text)
        self.i = 0
        self.lookup = lookup
        self.call = call

    def peek(self) -> tuple[str, str]:
        return self.tokens[self.i]

    def take(self) -> tuple[str, str]:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def expect(self, op: str) -> None:
        kind, val = self.take()
        if kind != "op" or val != op:
            got = "end of expression" if kind == "end" else repr(val)
            raise ExpressionError(f"expected {op!r}, found {got}")

    def parse(self) -> Value:
        v = self.or_()
        kind, val = self.peek()
        if kind != "end":
            raise ExpressionError(f"unexpected {val!r} after a complete expression")
        return v

    def _binary(self, sub: Callable[[], Value], ops: dict[str, Callable[[Any, Any], Value]]) -> Value:
        left = sub()
        while True:
            kind, val = self.peek()
            if kind == "op" and val in ops:
                self.take()
                right = sub()
                left = ops[val](left, right)
            else:
                return left

    def or_(self) -> Value:
        return self._binary(self.and_, {"||": lambda a, b: float(_truth(a) or _truth(b))})

    def and_(self) -> Value:
        return self._binary(self.eq, {"&&": lambda a, b: float(_truth(a) and _truth(b))})

    def eq(self) -> Value:
        return self._binary(self.rel, {"==": lambda a, b: float(a == b), "!=": lambda a, b: float(a != b)})

    def rel(self) -> Value:
        return self._binary(
            self.add,
            {
                "<": lambda a, b: float(_same(a, b, "<") < b),
                ">": lambda a, b: float(_same(a, b, ">") > b),
                "<=": lambda a, b: float(_same(a, b, "<=") <= b),
                ">=": lambda a, b: float(_same(a, b, ">=") >= b),
            },
        )

    def add(self) -> Value:
        return self._binary(self.mul, {"+": _plus, "-": lambda a, b: _num(a, "-") - _num(b, "-")})

    def mul(self) -> Value:
        return self._binary(
            self.unary,
            {
                "*": lambda a, b: _num(a, "*") * _num(b, "*"),
                "/": lambda a, b: _div(_num(a, "/"), _num(b, "/")),
                "%": lambda a, b: _fmod(_num(a, "%"), _num(b, "%")),
            },
        )

    def unary(self) -> Value:
        kind, val = self.peek()
        if kind == "op" and val in ("-", "+", "!"):
            self.take()
            v = _num(self.unary(), val)
            return -v if val == "-" else (float(v == 0) if val == "!" else v)
        return self.power()

    def power(self) -> Value:
        base = self.primary()
        kind, val = self.peek()
        if kind == "op" and val in ("^", "**"):
            self.take()
            exponent = _num(self.unary(), val)
            try:
                return float(math.pow(_num(base, val), exponent))
            except (ValueError, OverflowError) as exc:
                raise ExpressionError(f"{format_value(base)}^{format_value(exponent)}: {exc}") from None
        return base

    def primary(self) -> Value:
        kind, val = self.take()
        if kind == "num":
            return float(val)
        if kind == "str":
            return val[1:-1]
        if kind == "op" and val == "(":
            v = self.or_()
            self.expect(")")
            return v
        if kind == "name":
            nkind, nval = self.peek()
            if nkind == "op" and nval == "(":
                self.take()
                args: list[Value] = []
                if self.peek() != ("op", ")"):
                    args.append(self.or_())
                    while self.peek() == ("op", ","):
                        self.take()
                        args.append(self.or_())
                self.expect(")")
                return self.call(val, args)
            name = val
            while self.peek() == ("op", "["):
                self.take()
                index = _num(self.or_(), "[]")
                self.expect("]")
                if index != math.floor(index):
                    raise ExpressionError(f"array index of {name}[...] must be an integer, got {format_value(index)}")
                name = f"{name}{int(index)}"
            return self.lookup(name)
        got = "end of expression" if kind == "end" else repr(val)
        raise ExpressionError(f"unexpected {got}")


def _truth(v: Value) -> bool:
    return bool(v) if isinstance(v, str) else v != 0


def _num(v: Value, op: str) -> float:
    if isinstance(v, str):
        raise ExpressionError(f"operator {op!r} needs a number, got the text {v!r}")
    return v


def _same(a: Value, b: Value, op: str) -> Value:
    if isinstance(a, str) != isinstance(b, str):
        raise ExpressionError(f"cannot compare a number and a text with {op!r}")
    return a


def _plus(a: Value, b: Value) -> Value:
    if isinstance(a, str) or isinstance(b, str):
        return format_value(a) + format_value(b)
    return a + b


def parse_expression(text: str, variables: Mapping[str, Value] | None = None) -> Value:
    """Evaluate one expression with the given variables and only the built-in functions (for tests and tools)."""
    ev = Evaluator(Path("<expression>"), dict(variables or {}))
    return ev.evaluate(text)


# --------------------------------------------------------------------------------------------------- evaluator
_NUMBER_RE = re.compile(r"^\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*$")
_INT_RE = re.compile(r"^\s*[+-]?\d+\s*$")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_TRUE = {"true", "1"}
_FALSE = {"false", "0"}


class Evaluator:
    """Variable table and typed attribute access for one _Def.xml.

    Args:
        file: the _Def.xml path; its folder anchors relative file names and its name prefixes error messages.
        variables: initial (non-constant) variables.
        lattice: object with ``dp`` (float) and ``origin`` (or ``pointmin``) (3 floats) for ``roundposx/y/z``;
            settable later through the :attr:`lattice` attribute, once the definition is read.
        overrides: variables fixed from the command line (``-evars``): a later definition in the file keeps the
            command-line value, as GenCase documents.
    """

    def __init__(
        self,
        file: Path,
        variables: dict[str, float | str] | None = None,
        lattice: Any = None,
        overrides: Mapping[str, float | str] | None = None,
    ) -> None:
        self.file = Path(file)
        self.lattice = lattice
        self._vars: dict[str, Value] = {}
        self._consts: set[str] = set()
        self._builtins: set[str] = set()
        self._exported: set[str] | None = None  # None: every user variable
        self._saved: list[tuple[dict[str, Value], set[str]]] = []
        self._overrides: dict[str, Value] = {k: _as_value(v) for k, v in (overrides or {}).items()}
        self._rng = random.Random(0)
        for name, value in (variables or {}).items():
            self.define(name, value)
        for name, value in self._overrides.items():
            self._vars[name] = value

    # ------------------------------------------------------------------ variables
    @property
    def variables(self) -> dict[str, Value]:
        """A copy of the current variable table (name -> float or text)."""
        return dict(self._vars)

    def has(self, name: str) -> bool:
        """Whether ``name`` is a defined variable."""
        return name in self._vars

    def get(self, name: str) -> Value:
        """The value of a variable; an undefined one raises CaseError naming the nearest defined names."""
        try:
            return self._lookup(name)
        except ExpressionError as exc:
            raise CaseError(f"{where(self.file)}{exc}") from None

    def define(
        self, name: str, value: Any, const: bool = False, elem: Any = None, builtin: bool = False
    ) -> None:
        """Define (or redefine) a variable; redefining a constant is a CaseError.

        Args:
            name: variable name (letters, digits, underscore; not starting with a digit).
            value: number or text (numbers are stored as float).
            const: make it a constant (``<newvarcte>``): any later change is an error.
            elem: the XML element that defines it, for the error location.
            builtin: a GenCase-provided variable (Dp, PosMin_x, ...): constant and not written to ``<uservars>``.
        """
        if not _NAME_RE.match(name):
            raise self._error(elem, f"invalid variable name {name!r} (letters, digits and '_', not starting with "
                                    "a digit)")
        if name in self._consts:
            raise self._error(elem, f"variable {name!r} is a constant and cannot be redefined")
        if name in self._overrides:
            value = self._overrides[name]
        self._vars[name] = _as_value(value)
        if const or builtin:
            self._consts.add(name)
        if builtin:
            self._builtins.add(name)

    def set_builtin(self, name: str, value: Any) -> None:
        """Set a GenCase-provided variable (Dp, PosMin_x, CaseName, ...), replacing any user definition of it."""
        self._consts.discard(name)
        self._vars[name] = _as_value(value)
        self._consts.add(name)
        self._builtins.add(name)

    def run_var_command(self, elem: Any) -> bool:
        """Execute a variable command element if it is one; returns False for any other element.

        Handles ``<newvar>``, ``<newvarcte>``, ``<setvar>`` (attributes are numeric expressions, with or without a
        leading ``#``), ``<newvarstr>``, ``<newvarstrcte>``, ``<setvarstr>`` (texts with ``[expr]``),
        ``<delvar vars>``, ``<exportvar vars>``, ``<varssave/>`` and ``<varsload/>``. Attributes starting with ``_``
        (``_rem``, ``_print``) are ignored, as GenCase does.
        """
        tag = elem.tag if isinstance(elem.tag, str) else ""
        low = tag.lower()
        if low in ("newvar", "newvarcte", "setvar", "newvarstr", "newvarstrcte", "setvarstr"):
            text = "str" in low
            for name, raw in elem.attrib.items():
                if name.startswith("_"):
                    continue
                if text:
                    value: Value = self.interpolate(raw, elem, name)
                else:
                    expr = raw.strip()
                    value = self.evaluate(expr.removeprefix("#"), elem, name)
                if low.startswith("set"):
                    self.assign(name, value, elem)
                else:
                    self.define(name, value, const=low.endswith("cte"), elem=elem)
            return True
        if low == "delvar":
            self.delete(self.text(elem, "vars"), elem)
            return True
        if low == "exportvar":
            self.select_exports(self.text(elem, "vars"), elem)
            return True
        if low == "varssave":
            self.save_state()
            return True
        if low == "varsload":
            self.load_state(elem)
            return True
        return False

    def assign(self, name: str, value: Any, elem: Any = None) -> None:
        """Change an existing variable (``<setvar>``): undefined or constant names are errors."""
        if name not in self._vars:
            raise self._error(elem, f"variable {name!r} is not defined (use <newvar> to define it)")
        self.define(name, value, elem=elem)

    def delete(self, patterns: str | Iterable[str], elem: Any = None) -> list[str]:
        """Delete variables matching comma-separated wildcard patterns (``*``, ``?``; ``<delvar>``); returns names."""
        pats = [p.strip() for p in (patterns.split(",") if isinstance(patterns, str) else patterns) if p.strip()]
        gone = [n for n in self._vars if n not in self._builtins and any(fnmatch.fnmatchcase(n, p) for p in pats)]
        for n in gone:
            del self._vars[n]
            self._consts.discard(n)
        return gone

    def select_exports(self, spec: str, elem: Any = None) -> None:
        """Apply an ``<exportvar vars="-all,Dp,PosMax*"/>`` selection (left to right, ``all``/``-all``, wildcards)."""
        current = set(self.exported())
        for token in (t.strip() for t in spec.split(",")):
            if not token:
                continue
            sign = token[0] if token[0] in "+-" else "+"
            pat = token[1:] if token[0] in "+-" else token
            if pat.lower() == "all":
                matched = set(self._vars)
            else:
                matched = {n for n in self._vars if fnmatch.fnmatchcase(n, pat)}
            current = current | matched if sign == "+" else current - matched
        self._exported = current

    def exported(self) -> dict[str, Value]:
        """Variables written to ``<uservars>`` of Case.xml: the user's, unless ``<exportvar>`` chose otherwise."""
        if self._exported is None:
            return {n: v for n, v in self._vars.items() if n not in self._builtins}
        return {n: v for n, v in self._vars.items() if n in self._exported}

    def save_state(self) -> None:
        """Push the variable table (``<varssave/>``)."""
        self._saved.append((dict(self._vars), set(self._consts)))

    def load_state(self, elem: Any = None) -> None:
        """Pop the variable table saved by :meth:`save_state` (``<varsload/>``)."""
        if not self._saved:
            raise self._error(elem, "no variables saved (a <varssave/> must come first)")
        self._vars, self._consts = self._saved.pop()

    # ------------------------------------------------------------------ expressions
    def evaluate(self, expr: str, elem: Any = None, attr: str | None = None) -> Value:
        """Evaluate an expression (without the leading ``#``); errors name the element and attribute."""
        try:
            return _Parser(expr, self._lookup, self._call).parse()
        except ExpressionError as exc:
            what = f"attribute {attr!r}: " if attr else ""
            raise self._error(elem, f'{what}cannot evaluate "{expr.strip()}": {exc}') from None

    def evaluate_num(self, expr: str, elem: Any = None, attr: str | None = None) -> float:
        """Evaluate an expression that must give a number."""
        v = self.evaluate(expr, elem, attr)
        if isinstance(v, str):
            what = f"attribute {attr!r}: " if attr else ""
            raise self._error(elem, f'{what}"{expr.strip()}" gives the text {v!r}, expected a number')
        return v

    def interpolate(self, text: str, elem: Any = None, attr: str | None = None) -> str:
        """Replace every ``[expr]`` of a text by its value (brackets nest: ``[Value[c+1]]``)."""
        if "[" not in text and "]" not in text:
            return text
        out: list[str] = []
        i = 0
        n = len(text)
        while i < n:
            ch = text[i]
            if ch == "[":
                depth = 1
                j = i + 1
                while j < n and depth:
                    depth += {"[": 1, "]": -1}.get(text[j], 0)
                    j += 1
                if depth:
                    raise self._error(elem, f"{_what(attr)}unbalanced '[' in {text!r}")
                out.append(format_value(self.evaluate(text[i + 1 : j - 1], elem, attr)))
                i = j
            elif ch == "]":
                raise self._error(elem, f"{_what(attr)}unbalanced ']' in {text!r}")
            else:
                out.append(ch)
                i += 1
        return "".join(out)

    # ------------------------------------------------------------------ typed attribute access
    def _raw(self, elem: Any, attr: str, default: Any) -> str | None:
        raw = elem.get(attr)
        if raw is None:
            if default is REQUIRED:
                raise self._error(elem, f"missing required attribute {attr!r}")
            return None
        return raw

    def num(self, elem: Any, attr: str, default: Any = REQUIRED) -> float:
        """A real attribute: a plain number or ``#expression``."""
        raw = self._raw(elem, attr, default)
        if raw is None:
            return default
        s = raw.strip()
        if s.startswith("#"):
            return self.evaluate_num(s[1:], elem, attr)
        if not _NUMBER_RE.match(s):
            raise self._error(elem, f"attribute {attr!r}: {raw!r} is not a number (expressions start with '#')")
        return float(s)

    def int_(self, elem: Any, attr: str, default: Any = REQUIRED) -> int:
        """An integer attribute: an integer literal or an ``#expression`` with an integral value."""
        raw = self._raw(elem, attr, default)
        if raw is None:
            return default
        s = raw.strip()
        if s.startswith("#"):
            v = self.evaluate_num(s[1:], elem, attr)
            r = _c_round(v)
            if abs(v - r) > 1e-9 * max(1.0, abs(v)):
                raise self._error(elem, f"attribute {attr!r}: {raw!r} gives {format_value(v)}, expected an integer")
            return int(r)
        if not _INT_RE.match(s):
            raise self._error(elem, f"attribute {attr!r}: {raw!r} is not an integer")
        return int(s)

    def bool_(self, elem: Any, attr: str, default: Any = REQUIRED) -> bool:
        """A boolean attribute: true/false/1/0 (case-insensitive) or an ``#expression`` (non-zero is true)."""
        raw = self._raw(elem, attr, default)
        if raw is None:
            return default
        s = raw.strip()
        if s.startswith("#"):
            return _truth(self.evaluate(s[1:], elem, attr))
        low = s.lower()
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise self._error(elem, f"attribute {attr!r}: {raw!r} is not a boolean; expected true, false, 1 or 0")

    def text(self, elem: Any, attr: str | None, default: Any = REQUIRED) -> str:
        """A text attribute with ``[expr]`` interpolation; ``attr=None`` reads the element's own text (stripped)."""
        if attr is None:
            raw = elem.text
            if raw is None or not raw.strip():
                if default is REQUIRED:
                    raise self._error(elem, "missing text content")
                return default
            return self.interpolate(raw.strip(), elem, None)
        raw = self._raw(elem, attr, default)
        if raw is None:
            return default
        return self.interpolate(raw, elem, attr)

    def vec3(self, elem: Any, default: Any = REQUIRED, names: Sequence[str] = ("x", "y", "z")) -> np.ndarray:
        """Three real attributes (x, y, z by default) as a float64 (3,) array.

        Args:
            elem: the element.
            default: REQUIRED, or a number / 3 numbers used for each missing component.
            names: the three attribute names.
        """
        if default is REQUIRED or default is None:
            defaults: list[Any] = [default] * 3
        else:
            d = np.broadcast_to(np.asarray(default, dtype=np.float64), (3,))
            defaults = [float(x) for x in d]
        return np.array([self.num(elem, n, dflt) for n, dflt in zip(names, defaults, strict=True)], dtype=np.float64)

    # ------------------------------------------------------------------ errors and paths
    def error(self, elem: Any, message: str) -> CaseError:
        """Build (not raise) a CaseError ``file:line <tag>: message`` for an element (or None: file only)."""
        return self._error(elem, message)

    def _error(self, elem: Any, message: str) -> CaseError:
        if elem is None:
            return CaseError(f"{where(self.file)}{message}")
        tag = elem.tag if isinstance(elem.tag, str) else None
        return CaseError(f"{where(self.file, getattr(elem, 'sourceline', None), tag)}{message}")

    def resolve_path(self, filename: str) -> Path:
        """A file name from the case, relative to the folder of the _Def.xml unless absolute."""
        p = Path(filename)
        return p if p.is_absolute() else self.file.parent / p

    # ------------------------------------------------------------------ internals
    def _lookup(self, name: str) -> Value:
        if name in self._vars:
            return self._vars[name]
        low = name.lower()
        if low in ("true", "false"):
            return 1.0 if low == "true" else 0.0
        if low in _CONSTANTS and name in ("PI", "pi", "Pi", "E", "e"):
            return _CONSTANTS[low]
        import difflib

        near = difflib.get_close_matches(name, list(self._vars), n=3)
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        raise ExpressionError(f"undefined variable {name!r}{hint}")

    def _call(self, name: str, args: list[Value]) -> Value:
        low = name.lower()
        if low in _UNSUPPORTED_FUNCTIONS:
            raise ExpressionError(f"function {name}() is not supported yet")
        if low in ("roundposx", "roundposy", "roundposz"):
            if len(args) != 1:
                raise ExpressionError(f"{name}() takes 1 argument, got {len(args)}")
            axis = "xyz".index(low[-1])
            dp, pmin = self._lattice_dp_min(name)
            return pmin[axis] + _c_round((_num(args[0], name) - pmin[axis]) / dp) * dp
        if low == "randinit":
            self._rng.seed(int(_num(_one(name, args), name)))
            return 0.0
        if low == "rand":
            if len(args) == 1:
                return self._rng.random() * _num(args[0], name)
            if len(args) == 2:
                a, b = _num(args[0], name), _num(args[1], name)
                return a + self._rng.random() * (b - a)
            raise ExpressionError(f"rand() takes 1 or 2 arguments, got {len(args)}")
        if low == "randint":
            if len(args) != 2:
                raise ExpressionError(f"randint() takes 2 arguments, got {len(args)}")
            return float(self._rng.randint(int(_num(args[0], name)), int(_num(args[1], name))))
        if low not in _MATH:
            import difflib

            near = difflib.get_close_matches(low, [*_MATH, "roundposx", "rand", "randint"], n=3)
            hint = f" (did you mean {', '.join(near)}?)" if near else ""
            raise ExpressionError(f"unknown function {name}(){hint}")
        fn, arities = _MATH[low]
        if len(args) not in arities:
            want = " or ".join(str(a) for a in arities)
            raise ExpressionError(f"{name}() takes {want} argument(s), got {len(args)}")
        if low == "float" and args and isinstance(args[0], str):
            if not _NUMBER_RE.match(args[0]):
                raise ExpressionError(f"float({args[0]!r}): not a number")
            return float(args[0])
        return float(fn(*[_num(a, name + "()") for a in args]))

    def _lattice_dp_min(self, name: str) -> tuple[float, np.ndarray]:
        lat = self.lattice
        if lat is None:
            raise ExpressionError(f"{name}() needs the lattice, which is defined only after <definition>")
        if isinstance(lat, tuple) and len(lat) == 2:
            dp, pmin = lat
        else:
            dp = lat.dp
            pmin = getattr(lat, "origin", None)  # the node (0,0,0): pointmin, moved onto the pointref grid
            if pmin is None:
                pmin = lat.pointmin
        return float(dp), np.asarray(pmin, dtype=np.float64)


def _one(name: str, args: list[Value]) -> Value:
    if len(args) != 1:
        raise ExpressionError(f"{name}() takes 1 argument, got {len(args)}")
    return args[0]


def _what(attr: str | None) -> str:
    return f"attribute {attr!r}: " if attr else ""


def _as_value(v: Any) -> Value:
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return float(v)
    try:
        return float(v)
    except (TypeError, ValueError):
        raise CaseError(f"variable value {v!r} is neither a number nor a text") from None
