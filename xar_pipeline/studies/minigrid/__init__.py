"""The MiniGrid study: the key/door study's stages on any registered MiniGrid env, through the
agent's egocentric view. manifest.py (its sections and checks), run.py (the runner, read top
to bottom), report.py (its report's overview; each scenario is reported as the key/door
study's)."""
