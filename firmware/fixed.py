"""Fixed-point arithmetic as the Rabbit 3000 firmware does it: int16/int32, no floats.

Conventions (DESIGN.md §1):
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
  away instead, as a C compiler's types are: the declarations come back in checking
  mode. Either way the same bits come out.
"""
import ast
import inspect

INT16_MIN, INT16_MAX = -0x8000, 0x7FFF
INT32_MIN, INT32_MAX = -0x80000000, 0x7FFFFFFF
DECLARATIONS = ("i16", "i32")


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


class _Undeclare(ast.NodeTransformer):
    """``i32(x)`` → ``x``, ``i16(x)`` → ``x``, for the names in ``names``."""

    def __init__(self, names):
        self.names = names

    def visit_Call(self, node):
        self.generic_visit(node)
        if isinstance(node.func, ast.Name) and node.func.id in self.names and \
                len(node.args) == 1 and not node.keywords and not isinstance(node.args[0], ast.Starred):
            return node.args[0]
        return node


def widths(fn):
    """Decorator: ``fn`` runs without its width declarations outside checking mode (its
    source compiled again without the ``i16``/``i32`` calls, at the same lines and
    columns). It must be the only decorator, on a function without a closure; one whose
    source cannot be read keeps its declarations."""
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
    # only the names bound to this module's declarations
    names = {n for n in DECLARATIONS if fn.__globals__.get(n) is globals()[n]}
    ast.increment_lineno(_Undeclare(names).visit(tree), first - (2 if indent else 1))
    space = {}
    exec(compile(tree, code.co_filename, "exec"), fn.__globals__, space)
    plain = space[fn.__name__].__code__
    if set(plain.co_names) != set(code.co_names) - names:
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
