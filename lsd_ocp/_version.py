"""The version of lsd-ocp (``project.version`` in ``pyproject.toml`` holds the same string).

Its own module, below every layer, so that the result writers can stamp files with it
without importing the package's public API.
"""

__version__ = "0.1.0"
