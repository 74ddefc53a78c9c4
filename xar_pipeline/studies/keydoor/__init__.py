"""The keydoor study: manifest.py, run.py (read top to bottom), report.py."""
