"""``--board rev1|rev2``: the board revision a bench ride, ``mrs run``, a sweep or an
emulated board has, as ``hal.BOARDS`` describes each. The firmware reads it from the board."""
import hal

DEFAULT = 1
NAMES = {f"rev{r}": r for r in hal.REVISIONS}


def add_argument(p):
    p.add_argument("--board", default=f"rev{DEFAULT}", choices=NAMES, metavar="|".join(NAMES),
                   help="board revision: " + "; ".join(
                       f"rev{r} {b.about}" + (" (default)" if r == DEFAULT else "")
                       for r, b in hal.BOARDS.items()))


def of(args):
    return NAMES[args.board]
