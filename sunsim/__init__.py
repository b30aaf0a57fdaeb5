"""sunsim: a physically based optical simulator of spacecraft sun-sensor hardware."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("sunsim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+src"

__all__ = ["__version__"]
