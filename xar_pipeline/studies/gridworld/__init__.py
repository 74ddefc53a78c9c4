"""The grid-world study of Cruz et al.: manifest.py (its sections and checks), run.py (the
runner, one function per stage), results.py (what the stages hand on, typed), report.py (its
figures and report sections)."""
