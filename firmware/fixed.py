"""Fixed-point arithmetic as the Rabbit 3000 firmware does it: int16/int32, no floats.

Conventions (docs/architecture.md):
- a Qn value v stands for v / 2^n; products of Qa and Qb are Q(a+b) in an int32;
- rounding is explicit: ``shr_round(x, n)`` = floor((x + 2^(n-1)) / 2^n), round half up.
  Python's ``>>`` floors toward −∞ for negative numbers, exactly like the arithmetic
  shift a C compiler emits for signed ints on the Rabbit, so the same expression written
  in C gives the same bits; C's ``/`` truncates toward zero instead, so the firmware
  uses ``//`` only on non-negative operands, where floor and truncation agree
  (``div_pos`` checks it in checking mode);
- ``sat16``/``sat32`` saturate where a value may overflow by design (filter outputs,
  commands); ``i16``/``i32`` *declare* that an intermediate fits its width. In checking
  mode (``checking(True)``, used by the tests) they raise ``WidthError`` as soon as any
  intermediate leaves its declared width, so the tests prove on their traces that no
  Python int silently grows past what the target's registers hold. In normal running
  they return their argument, which still costs a call; a function decorated
  ``@widths`` (the tick's laws and filters, which run every tick) has them compiled
  away instead, as a C compiler's types are, and its ``sat16``, ``sat32`` and
  ``shr_round`` inline, as a C compiler would inline them: in the emulated board a
  Python call costs more than the arithmetic. The calls come back in checking mode.
  Either way the same bits come out.
"""
import ast
import copy
import inspect

INT16_MIN, INT16_MAX = -0x8000, 0x7FFF
INT32_MIN, INT32_MAX = -0x80000000, 0x7FFFFFFF
DECLARATIONS = ("i16", "i32")
_BOUNDS = {"sat16": (INT16_MIN, INT16_MAX), "sat32": (INT32_MIN, INT32_MAX)}


class WidthError(OverflowError):
    """An intermediate left its declared integer width (checking mode only)."""


_checking = False
_declared = []                  # (function, its code with the declarations, without)


def checking(on):
    """Switch checking mode on or off; returns the previous setting."""
    global _checking
    was, _checking = _checking, bool(on)
    for fn, declared, plain in _declared:
        fn.__code__ = declared if _checking else plain
    return was


class _Plain(ast.NodeTransformer):
    """The plain code of a ``@widths`` function: ``i16(x)``/``i32(x)`` → ``x``, and the
    helpers a C compiler would inline written out — ``sat16(x)``/``sat32(x)`` as a
    conditional on x (held in ``_sat``), ``shr_round(x, n)`` as ``(x + 2^(n−1)) >> n``
    for an n without side effects (a constant, a name, an attribute). Only the names the
    function's module binds to this module's functions; a call in any other form stays."""

    def __init__(self, names):
        self.names = names
        self.removed = set()

    def visit_Call(self, node):
        self.generic_visit(node)
        name = node.func.id if isinstance(node.func, ast.Name) else None
        args = node.args
        if name not in self.names or node.keywords or any(isinstance(a, ast.Starred) for a in args):
            return node
        if name in DECLARATIONS and len(args) == 1:
            plain = args[0]
        elif name in _BOUNDS and len(args) == 1:
            lo, hi = _BOUNDS[name]
            held = ast.Name("_sat", ast.Store())
            plain = ast.IfExp(ast.Compare(ast.NamedExpr(held, args[0]), [ast.Lt()], [ast.Constant(lo)]),
                              ast.Constant(lo),
                              ast.IfExp(ast.Compare(ast.Name("_sat", ast.Load()), [ast.Gt()],
                                                    [ast.Constant(hi)]),
                                        ast.Constant(hi), ast.Name("_sat", ast.Load())))
        elif name == "shr_round" and len(args) == 2 and _pure(args[1]):
            x, n = args
            half = ast.BinOp(ast.Constant(1), ast.LShift(),
                             ast.BinOp(copy.deepcopy(n), ast.Sub(), ast.Constant(1)))
            plain = ast.BinOp(ast.BinOp(x, ast.Add(), half), ast.RShift(), n)
        else:
            return node
        self.removed.add(name)
        return ast.copy_location(plain, node)


def _pure(node):
    return isinstance(node, (ast.Constant, ast.Name)) or \
        (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name))


def widths(fn):
    """Decorator: ``fn`` runs without its width declarations outside checking mode, its
    saturations and roundings inline (its source compiled again by ``_Plain``, at the same
    lines and columns). It must be the only decorator, on a function without a closure;
    one whose source cannot be read keeps its calls."""
    code = fn.__code__
    if code.co_freevars:
        raise TypeError(f"{fn.__qualname__}: @widths takes no closure (nor super())")
    try:
        lines, first = inspect.getsourcelines(fn)
    except OSError:
        return fn
    source = "".join(lines)
    indent = len(source) - len(source.lstrip())
    # parsed inside an ``if`` when indented (a method), so that columns stay the source's
    tree = ast.parse(f"if 1:\n{source}" if indent else source)
    fdef = tree.body[0].body[0] if indent else tree.body[0]
    if len(fdef.decorator_list) > 1:
        raise TypeError(f"{fn.__qualname__}: @widths must be its only decorator")
    fdef.decorator_list.clear()
    plain_of = _Plain({n for n in (*DECLARATIONS, *_BOUNDS, "shr_round")
                       if fn.__globals__.get(n) is globals()[n]})
    tree = ast.fix_missing_locations(plain_of.visit(tree))
    ast.increment_lineno(tree, first - (2 if indent else 1))
    space = {}
    exec(compile(tree, code.co_filename, "exec"), fn.__globals__, space)
    plain = space[fn.__name__].__code__
    if set(plain.co_names) - set(code.co_names) or \
            set(code.co_names) - set(plain.co_names) - plain_of.removed:
        # e.g. a class's private name, mangled only where the class compiled it
        raise TypeError(f"{fn.__qualname__}: @widths would change names it uses")
    _declared.append((fn, code, plain))
    if not _checking:
        fn.__code__ = plain
    return fn


def i16(x):
    if _checking and not INT16_MIN <= x <= INT16_MAX:
        raise WidthError(f"{x} does not fit int16")
    return x


def i32(x):
    if _checking and not INT32_MIN <= x <= INT32_MAX:
        raise WidthError(f"{x} does not fit int32")
    return x


def sat16(x):
    return INT16_MIN if x < INT16_MIN else INT16_MAX if x > INT16_MAX else x


def sat32(x):
    return INT32_MIN if x < INT32_MIN else INT32_MAX if x > INT32_MAX else x


def clamp(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


def div_pos(a, b):
    """a // b for a ≥ 0, b > 0: C's unsigned-style division, floor = truncation."""
    if _checking and not (a >= 0 and b > 0):
        raise WidthError(f"div_pos({a}, {b}) needs a >= 0 and b > 0")
    return a // b


def shr_round(x, n):
    """x / 2^n rounded half up (n ≥ 1)."""
    return (x + (1 << (n - 1))) >> n


@widths
def mul_q15(a, b):
    """Q15 × Q15 → Q15, int16 operands, int32 product, rounded and saturated."""
    return sat16(shr_round(i32(i16(a) * i16(b)), 15))


def q(value_num, value_den, n):
    """The Qn integer nearest value_num / value_den, for constants (exact, integer maths)."""
    return (2 * value_num * (1 << n) + value_den) // (2 * value_den)
