"""How an agent sees its world, for the importance stage: the features SHAP explains, how a
policy is queried on them, and how the concepts found in them are named.

- :mod:`~xar_pipeline.views.egocentric` — MiniGrid's egocentric 7 x 7 image, one feature a
  cell (any MiniGrid env, and the key/door room's ``egocentric`` observation);
- :mod:`~xar_pipeline.views.keydoor` — the key/door room's subjective view of its 9 symbolic
  numbers.
"""
