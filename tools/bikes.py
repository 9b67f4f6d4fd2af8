"""``--bike``: the bike a bench ride, ``mrs run`` or an emulated board rides — a shipped
name (``g-zero``) or a parameter file in the plant's format (``emulator/plant/data``, the
file ``mrs identify grey`` writes). The file and its damper are checked when the command
starts, so that a bad one is one line before any ride, not a failure inside one.
"""
import tomllib
from pathlib import Path

from emulator.plant.params import ParamError, bike_damper, load_bike
from firmware.params import BY_NAME

DEFAULT = "g-zero"


def add_argument(p):
    p.add_argument("--bike", default=DEFAULT, metavar="FILE.toml",
                   help="the bike: a parameter file in the plant's format or a shipped name "
                        f"(default {DEFAULT})")


def of(args):
    """The bike of ``args.bike``, checked: its path as text (it travels to worker processes).
    A firmware parameter file given as a bike is said so."""
    try:
        bike = load_bike(args.bike)
    except ParamError as e:
        if _firmware_parameters(args.bike):
            raise ParamError(f"{args.bike}: a file of the firmware's parameters (mrs param export, "
                             "mrs design), not a bike: give it to --params") from None
        raise e
    bike_damper(bike)
    return str(bike.path)


def _firmware_parameters(path):
    """Whether the file holds the firmware's parameters (``name = value``, names of its table)."""
    try:
        doc = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return False
    return bool(doc) and all(name in BY_NAME for name in doc)
