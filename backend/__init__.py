"""ShockLab service: diagnostics, storage, API, reports and the 3D view."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("shocklab")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"
