"""The tools' PNG plots: matplotlib without a screen (Agg), and a figure either written
and closed or, when it cannot be, the reason in one line."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from tools.errors import UserError  # noqa: E402


def subplots(*args, **kwargs):
    return plt.subplots(*args, **kwargs)


def save(fig, path, label="", dpi=110):
    """Write ``fig`` to ``path`` and close it; UserError "LABEL PATH: cannot write"."""
    try:
        fig.savefig(path, dpi=dpi)
    except OSError as e:
        raise UserError(f"{label}{path}: cannot write ({e.strerror})") from None
    except ValueError as e:                  # a suffix matplotlib does not write
        raise UserError(f"{label}{path}: {e}") from None
    finally:
        plt.close(fig)
    return path
