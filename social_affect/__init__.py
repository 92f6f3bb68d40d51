"""social-affect: active-inference search agents with a circumplex emotion readout."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("social-affect")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"
