"""Work-arounds for Debian 12's Blender 3.4.1 (Python 3.11, numpy 1.24), used by the check scripts only.

Official Blender builds bundle Python 3.10 and an older numpy and need neither; each shim is a no-op
where the bug is absent.
"""
import builtins
import contextlib
import warnings


def fix_numpy_bool():
    """The glTF importer uses numpy.bool, removed in numpy 1.24: alias it to bool where missing."""
    import numpy
    with warnings.catch_warnings():  # numpy 1.24 warns on the very lookup of the removed name
        warnings.simplefilter("ignore")
        if not hasattr(numpy, "bool"):
            numpy.bool = bool


@contextlib.contextmanager
def open_without_universal_mode():
    """The BVH importer opens files with mode 'rU', which Python 3.11 rejects: drop the 'U'."""
    real_open = builtins.open

    def patched_open(file, mode="r", *args, **kwargs):
        return real_open(file, mode.replace("U", ""), *args, **kwargs)

    builtins.open = patched_open
    try:
        yield
    finally:
        builtins.open = real_open
