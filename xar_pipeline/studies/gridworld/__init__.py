"""The grid-world study of Cruz et al.: manifest.py (its sections and checks), run.py (the runner, with its report sections)."""
