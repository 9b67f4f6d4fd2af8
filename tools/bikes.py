"""``--bike``: the bike a bench ride, ``mrs run`` or an emulated board rides — a shipped
name (``g-zero``) or a parameter file in the plant's format (``emulator/plant/data``, the
file ``mrs identify grey`` writes). The file and its damper are checked when the command
starts, so that a bad one is one line before any ride, not a failure inside one.
"""
from emulator.plant.params import bike_damper, load_bike

DEFAULT = "g-zero"


def add_argument(p):
    p.add_argument("--bike", default=DEFAULT, metavar="FILE.toml",
                   help="the bike: a parameter file in the plant's format or a shipped name "
                        f"(default {DEFAULT})")


def of(args):
    """The bike of ``args.bike``, checked: its path as text (it travels to worker processes)."""
    bike = load_bike(args.bike)
    bike_damper(bike)
    return str(bike.path)
