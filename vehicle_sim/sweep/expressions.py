"""Derived parameters' expressions: parsed into a small AST whitelist (numbers, parameter
names, + - * / // % **, unary -, and the functions in FUNCTIONS), nothing else, in particular
no attribute access beyond dotted parameter names and no eval; evaluated on whole columns.
"""
from __future__ import annotations

import ast
import math
from typing import Callable, Iterable

import numpy as np

from .. import params as params_mod
from .spec import StudyError

FUNCTIONS: dict[str, Callable] = {
    'sqrt': np.sqrt, 'exp': np.exp, 'log': np.log, 'log10': np.log10,
    'sin': np.sin, 'cos': np.cos, 'tan': np.tan, 'asin': np.arcsin, 'acos': np.arccos,
    'atan': np.arctan, 'atan2': np.arctan2, 'hypot': np.hypot, 'abs': np.abs,
    'min': np.minimum, 'max': np.maximum, 'radians': np.radians, 'degrees': np.degrees,
}
CONSTANTS = {'pi': math.pi, 'e': math.e}
_BINARY = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide,
           ast.FloorDiv: np.floor_divide, ast.Mod: np.mod, ast.Pow: np.power}
_UNARY = {ast.USub: np.negative, ast.UAdd: np.positive}


def _dotted(node) -> str | None:
    """'vehicle.mass' for Attribute(Name('vehicle'), 'mass'); None for anything else."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    parts.append(node.id)
    return '.'.join(reversed(parts))


def compile_expression(where: str, text: str, known: Iterable[str], later: Iterable[str] = ()):
    """Check an expression and return f(columns: name -> array) -> array.

    known: the parameter names it may use; later: names derived after it (a one-line StudyError
    says so if it uses one).  Every problem is a StudyError naming `where` and the expression.
    """
    known, later = set(known), set(later)
    try:
        tree = ast.parse(text.strip(), mode='eval')
    except SyntaxError as exc:
        raise StudyError(f'{where}: bad expression {text!r}: {exc.msg}') from None

    def build(node):
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise StudyError(f'{where}: bad expression {text!r}: {node.value!r} is not a '
                                 'number')
            value = float(node.value)
            return lambda cols: value
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            fn, a, b = _BINARY[type(node.op)], build(node.left), build(node.right)
            return lambda cols: fn(a(cols), b(cols))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            fn, a = _UNARY[type(node.op)], build(node.operand)
            return lambda cols: fn(a(cols))
        if isinstance(node, (ast.Name, ast.Attribute)):
            name = _dotted(node)
            if name in CONSTANTS and name not in known:
                value = CONSTANTS[name]
                return lambda cols: value
            if name in later:
                raise StudyError(f"{where}: bad expression {text!r}: '{name}' is derived later; "
                                 'order derived: entries so that each uses earlier ones')
            if name not in known:
                raise StudyError(f"{where}: bad expression {text!r}: unknown name '{name}'")
            spec = params_mod.SPECS.get(name)
            if spec is not None and spec.kind is not float:
                raise StudyError(f"{where}: bad expression {text!r}: '{name}' is not a number")
            return lambda cols: cols[name]
        if isinstance(node, ast.Call):
            fname = node.func.id if isinstance(node.func, ast.Name) else None
            if fname not in FUNCTIONS:
                raise StudyError(f'{where}: bad expression {text!r}: function '
                                 f"{ast.unparse(node.func)!r} is not allowed (allowed: "
                                 f"{', '.join(FUNCTIONS)})")
            if node.keywords:
                raise StudyError(f'{where}: bad expression {text!r}: {fname}() takes no keywords')
            fn, args = FUNCTIONS[fname], [build(a) for a in node.args]
            expected = 2 if fname in ('atan2', 'hypot', 'min', 'max') else 1
            if len(args) != expected:
                raise StudyError(f'{where}: bad expression {text!r}: {fname}() takes {expected} '
                                 f'argument{"s" if expected > 1 else ""}')
            return lambda cols: fn(*(a(cols) for a in args))
        raise StudyError(f'{where}: bad expression {text!r}: {type(node).__name__} '
                         f'({ast.unparse(node)!r}) is not allowed')

    fn = build(tree.body)

    def evaluate(cols):
        with np.errstate(all='ignore'):
            return fn(cols)
    return evaluate
