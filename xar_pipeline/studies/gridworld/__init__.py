"""The grid-world study of Cruz et al.: manifest.py (its sections and checks), run.py (the
runner, one function per stage), report.py (its figures and report sections)."""
