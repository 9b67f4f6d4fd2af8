"""Run the firmware an image carries: its modules loaded from the image's zip of sources
(docs/image.md), not from the source tree.

The image's packages (``firmware``, ``hal``, ``protocol``) have the same names as the
host's, which the emulator itself uses. They are loaded as a set of their own: the
host's modules of those names step aside from ``sys.modules`` while the image's entry
module is imported by a finder that serves only the zip (a module of those packages
that the zip lacks is an ImportError, never the host's file), then the host's come back.
The image's modules keep referring to one another through the names they were bound
to. Third-party modules (``cobs``, ``crcmod``) are the host's.

A board executes in place from flash, so the modules of one image (by its SHA-256) are
loaded once per process; a reset runs the entry point again with fresh RAM, as the
source-booted board does.
"""
import importlib
import importlib.abc
import importlib.util
import io
import sys
import zipfile

PACKAGES = ("firmware", "hal", "protocol")
ENTRY_MODULE = "firmware.app"
_loaded = {}                    # image SHA-256 → its entry point


class ImageImportError(ImportError):
    """The image's payload is not a zip of the firmware's sources that imports."""


class _ZipFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def __init__(self, zipped, label):
        self.files = {name: zipped.read(name) for name in zipped.namelist()}
        self.label = label

    def _path(self, fullname):
        base = fullname.replace(".", "/")
        for path, package in ((f"{base}/__init__.py", True), (f"{base}.py", False)):
            if path in self.files:
                return path, package
        return None, False

    def find_spec(self, fullname, path=None, target=None):
        if fullname.split(".")[0] not in PACKAGES:
            return None
        found, package = self._path(fullname)
        if found is None:
            raise ImageImportError(f"the image has no module {fullname}")
        spec = importlib.util.spec_from_loader(fullname, self, origin=f"{self.label}/{found}",
                                               is_package=package)
        spec.has_location = False
        return spec

    def create_module(self, spec):
        return None

    def get_source(self, fullname):
        """A module's source (what ``inspect`` and tracebacks read: the loader protocol)."""
        path, _ = self._path(fullname)
        return None if path is None else importlib.util.decode_source(self.files[path])

    def exec_module(self, module):
        path, _ = self._path(module.__name__)
        code = compile(self.files[path], f"{self.label}/{path}", "exec")
        exec(code, module.__dict__)


def entry(payload, sha256):
    """The ``hal.Entry`` of the image whose payload (a zip) is ``payload``."""
    main = _loaded.get(sha256)
    if main is None:
        main = _loaded[sha256] = _load(payload, f"<image {sha256.hex()[:12]}>")
    return main


def _mine(name):
    return name.split(".")[0] in PACKAGES


def _load(payload, label):
    try:
        zipped = zipfile.ZipFile(io.BytesIO(payload))
        finder = _ZipFinder(zipped, label)
    except Exception as e:  # noqa: BLE001 — a signed image can still hold a broken zip: not the board's end
        raise ImageImportError(f"the image's payload is not a zip of sources "
                               f"({type(e).__name__}: {e})") from None
    host = {name: module for name, module in sys.modules.items() if _mine(name)}
    for name in host:
        del sys.modules[name]
    sys.meta_path.insert(0, finder)
    try:
        module = importlib.import_module(ENTRY_MODULE)
        main = getattr(module, "main")
    except ImageImportError:
        raise
    except Exception as e:  # noqa: BLE001 — whatever an image's code raises, the board survives it
        raise ImageImportError(f"the image's {ENTRY_MODULE} does not import: "
                               f"{type(e).__name__}: {e}") from None
    finally:
        sys.meta_path.remove(finder)
        for name in [n for n in sys.modules if _mine(n)]:
            del sys.modules[name]
        sys.modules.update(host)
    return main
