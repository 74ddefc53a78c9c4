"""xar's version, the one place it is written: pyproject.toml reads it from here
(``[tool.setuptools.dynamic]``), and ``results.json``, the run folder's marker and a study's
``study.json`` record it."""

__version__ = "0.1.0"
