"""The key/door study of Sakai, Nagai & Abe: manifest.py (its sections and checks), run.py (the runner, read top to bottom), report.py (its report sections)."""
