"""The pet-robot studies of Castro-González et al.: manifest.py (battery survival and user preferences), run.py (both runners, with their report sections)."""
