"""Which key/door rooms the agent trains on and which are held out for evaluation; the
training itself is :mod:`xar_pipeline.run.training`'s."""

from __future__ import annotations

import numpy as np

from xar_pipeline.envs.keydoor import KeyDoorLayout, all_layouts
from xar_pipeline.errors import ManifestError
from xar_pipeline.studies.keydoor.manifest import Manifest


def split_layouts(manifest: Manifest, forced_train: dict[str, KeyDoorLayout], seed: int
                  ) -> tuple[list[KeyDoorLayout], list[KeyDoorLayout]]:
    """A seeded random split of the env's rooms into training and held-out ones; scenario
    rooms (``forced_train``) are never held out."""
    others = [l for l in all_layouts(manifest.env.size, manifest.env.n_keys)
              if l.layout_id not in forced_train]
    order = np.random.default_rng(seed).permutation(len(others))
    n_held = max(1, round(manifest.env.holdout_fraction * len(others)))
    held_ids = {others[i].layout_id for i in order[:n_held]}
    held_out = [l for l in others if l.layout_id in held_ids]
    train_layouts = [l for l in others if l.layout_id not in held_ids]
    train_layouts += list(forced_train.values())
    if not held_out or not train_layouts:
        raise ManifestError(f"env: a {manifest.env.size}x{manifest.env.size} room with "
                            f"{manifest.env.n_keys} key(s) has {len(others)} layouts besides the "
                            "scenarios'; at least 2 are needed to train on some and hold one out")
    return train_layouts, held_out
