"""The paper's key/door room as a :class:`~xar_pipeline.world.World`: what the scenario
pipeline, ``xar ask``, ``xar study`` and the simulated observers ask of it.

A room (:class:`~xar_pipeline.envs.keydoor.KeyDoorLayout` without an agent start) is what
world models are of: every scenario in one room shares them. The agent sees a room through
the observation it was trained on (``env.observation``): the 9 symbolic numbers, explained
by where each object lies relative to the agent (:class:`~xar_pipeline.envs.keydoor.KeyDoorView`),
or MiniGrid's egocentric 7 x 7 image, one SHAP feature a cell.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from xar_pipeline.envs.grid import DIRECTION_NAMES, ahead_of, goal_reward
from xar_pipeline.envs.keydoor import (
    ACTION_NAMES,
    KeyDoorDynamics,
    KeyDoorEnv,
    KeyDoorLayout,
    all_layouts,
    cell_at,
    egocentric_images,
    state_label,
)
from xar_pipeline.errors import ManifestError
from xar_pipeline.importance import RewardModel, SubjectiveView
from xar_pipeline.present import ModelView
from xar_pipeline.present.panels import keydoor_grid, render_room
from xar_pipeline.present.verbal import action_words, scene_phrase
from xar_pipeline.studies.keydoor.manifest import Manifest
from xar_pipeline.studies.keydoor.observers import candidate_rooms, study_scenario
from xar_pipeline.types import State, WorldModel
from xar_pipeline.user_model import CandidateMaps, UserModelEstimate, parse_query
from xar_pipeline.views.egocentric import EgocentricView
from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.world_model import enumerate_world_model


class KeyDoorWorld:
    """The key/door room under one manifest (its size, keys and observation)."""

    study = "keydoor"
    action_names = ACTION_NAMES

    def __init__(self, manifest: Manifest):
        self.manifest = manifest

    # -- rooms --------------------------------------------------------------------------------

    def scenario_layout(self, scenario) -> KeyDoorLayout:
        return self.manifest.layout(scenario)

    def room(self, layout: KeyDoorLayout) -> KeyDoorLayout:
        """The layout without its agent start: its world models are the room's."""
        return layout.room

    def layout_of(self, room: KeyDoorLayout) -> KeyDoorLayout:
        return room

    def start_state(self, layout: KeyDoorLayout) -> State:
        return layout.start_states()[0]

    def split(self, seed: int) -> tuple[list[KeyDoorLayout], list[KeyDoorLayout]]:
        """A seeded random split of the env's rooms into training and held-out ones; scenario
        rooms are always trained on (their learned world models come from that experience)."""
        env = self.manifest.env
        forced = {room.layout_id: room for room in
                  (self.room(self.scenario_layout(s)) for s in self.manifest.scenarios)}
        others = [l for l in all_layouts(env.size, env.n_keys) if l.layout_id not in forced]
        order = np.random.default_rng(seed).permutation(len(others))
        n_held = max(1, round(env.holdout_fraction * len(others)))
        held_ids = {others[i].layout_id for i in order[:n_held]}
        held_out = [l for l in others if l.layout_id in held_ids]
        train = [l for l in others if l.layout_id not in held_ids] + list(forced.values())
        if not held_out or not train:
            raise ManifestError(f"env: a {env.size}x{env.size} room with {env.n_keys} key(s) "
                                f"has {len(others)} layouts besides the scenarios'; at least 2 "
                                "are needed to train on some and hold one out")
        return train, held_out

    def read_layout(self, data: dict[str, Any]) -> KeyDoorLayout:
        return KeyDoorLayout.from_dict(data)

    # -- the env ------------------------------------------------------------------------------

    def make_env(self, layouts: Sequence[KeyDoorLayout]) -> KeyDoorEnv:
        """The env of the manifest, drawing one of ``layouts`` at each reset."""
        env = self.manifest.env
        return KeyDoorEnv(size=env.size, layouts=list(layouts), observation=env.observation,
                          max_steps=env.max_steps)

    def make_rollouts(self, layouts: Sequence[KeyDoorLayout], n: int):
        """``n`` episodes side by side, stepped as arrays (evaluation, Monte Carlo)."""
        from xar_pipeline.envs.keydoor_batch import KeyDoorBatch  # SB3 and torch: a run only

        return KeyDoorBatch(list(layouts), n, self.manifest.env.observation,
                            self.manifest.env.max_steps)

    def make_vec_env(self, layouts: Sequence[KeyDoorLayout], n_envs: int):
        """PPO's training env: ``n_envs`` copies stepped as arrays, recording experience."""
        from xar_pipeline.envs.keydoor_vec import KeyDoorVecEnv

        return KeyDoorVecEnv(list(layouts), n_envs, self.manifest.env.observation,
                             self.manifest.env.max_steps)

    def spaces(self):
        return self.manifest.spaces()

    def curriculum(self) -> list:
        return []  # the 7 x 7 room trains as it is

    # -- dynamics -----------------------------------------------------------------------------

    def dynamics(self, room: KeyDoorLayout) -> KeyDoorDynamics:
        return KeyDoorDynamics(room)

    def ideal_world_model(self, room: KeyDoorLayout) -> WorldModel:
        return enumerate_world_model(KeyDoorDynamics(room), state_label=state_label)

    def state_label(self, room: KeyDoorLayout) -> Callable[[State], str]:
        return state_label

    # -- view and reward ----------------------------------------------------------------------

    @functools.cache
    def view(self, room: KeyDoorLayout) -> SubjectiveView:
        """How ``room``'s states look to the agent: MiniGrid's egocentric 7 x 7 image, one
        SHAP feature a cell (the paper's), or, for the 9 symbolic numbers, where each object
        lies relative to the agent."""
        if self.manifest.env.observation == "egocentric":
            return EgocentricView(egocentric_images(room))
        return KeyDoorView(room)

    def rewards(self, room: KeyDoorLayout) -> RewardModel:
        """The key/door reward on world-model edges: 1 - 0.9 t / max_steps at the goal."""
        horizon = self.make_env([room]).max_steps
        return RewardModel(edge_reward=lambda data: float(data["terminated"]),
                           time_weight=lambda t: goal_reward(t, horizon), horizon=horizon)

    # -- the user's map -----------------------------------------------------------------------

    def parse_query(self, text: str, room: KeyDoorLayout):
        return parse_query(text, room)

    def user_maps(self, scenario, room: KeyDoorLayout, learned: WorldModel, seed: int
                  ) -> KeyDoorUserMaps:
        family = scenario.user_model.family if scenario.user_model is not None else "key"
        return KeyDoorUserMaps(CandidateMaps(room, learned, family, self.manifest.user_model,
                                             seed), self)

    def true_map(self, scenario) -> KeyDoorLayout:
        true = scenario.user_model.true_layout
        return KeyDoorLayout(self.manifest.env.size, true.keys, true.door)

    def read_map(self, data: dict[str, Any] | None) -> KeyDoorLayout | None:
        return None if data is None else KeyDoorLayout.from_dict(data)

    # -- panels and words ---------------------------------------------------------------------

    def map_id(self, user_map: KeyDoorLayout) -> str:
        return user_map.layout_id

    def map_room(self, layout: KeyDoorLayout, user_map: KeyDoorLayout | None) -> KeyDoorLayout:
        """The layout as ``user_map`` has it (its keys and door), the agent where it starts."""
        if user_map is None:
            return layout
        return KeyDoorLayout(user_map.size, user_map.keys, user_map.door, layout.agent)

    def render_room(self, layout: KeyDoorLayout, path: Path, user_map: KeyDoorLayout | None = None,
                    coordinates: bool = False) -> Path:
        return render_room(self.map_room(layout, user_map), path, coordinates=coordinates)

    def panel_grid(self, room: KeyDoorLayout, state: State, shown: set[tuple[str, str]]):
        return keydoor_grid(room, state, shown)

    def scene_phrase(self, scene, room: KeyDoorLayout, locations, take: str = "get") -> str:
        return scene_phrase(scene, room, locations, take)

    def action_words(self, room: KeyDoorLayout, state: State, action: str) -> str:
        return action_words(room, state, action)

    def futile(self, room: KeyDoorLayout, state: State, action: str) -> str | None:
        """Why ``action`` would change nothing in ``state`` (None if it would)."""
        ahead = cell_at(room, state, *ahead_of(state)).replace("_", " ")
        holding = bool(state[3])
        if action == "forward" and ahead in ("wall", "door", "key"):
            return f"the {ahead} ahead is in the way"
        if action == "pickup" and (holding or ahead != "key"):
            return "I already hold a key" if holding else "there is no key ahead"
        if action == "open":
            if ahead == "open door":
                return "the door ahead is already open"
            if ahead != "door":
                return "there is no door ahead"
            if not holding:
                return "I have no key"
        return None

    def state_words(self, room: KeyDoorLayout, state: State) -> str:
        x, y, d, key, door = state
        return self.form_words(room, x, y, DIRECTION_NAMES[d], bool(key), bool(door))

    def form_words(self, room: KeyDoorLayout, x: int, y: int, direction: str, holding: bool,
                   door_open: bool) -> str:
        """The ask page's controls in the query grammar's words."""
        extras = [part for part, on in (("with the key", holding), ("door open", door_open))
                  if on]
        return f"at ({x},{y}) facing {direction}" + (" " + ", ".join(extras) if extras else "")

    def page_room(self, layout: KeyDoorLayout) -> dict[str, Any]:
        """The room as the ask page draws it: each cell's kind at the layout's start."""
        room, start = layout.room, layout.start_states()[0]
        cells = [[cell_at(room, start, x, y).replace("empty", "floor") for x in range(room.size)]
                 for y in range(room.size)]
        return {"size": room.size, "width": room.size, "height": room.size, "cells": cells,
                "start": list(start[:3]), "holding": "holding the key", "door": "door open"}

    # -- the simulated observers --------------------------------------------------------------

    def observer_scenario(self, scenario, learned: WorldModel):
        room = self.room(scenario.layout)
        return study_scenario(scenario, ModelView.seen(learned, self.view(room)),
                              view_of=self.view)

    def question_maps(self, scenario, n_maps: int = 4) -> list[KeyDoorLayout]:
        user = scenario.user_model
        return candidate_rooms(scenario.layout, user.family, [user.true, user.estimate.room],
                               n_maps)


class KeyDoorUserMaps:
    """The candidate rooms of one scenario's family, embedded once."""

    def __init__(self, maps: CandidateMaps, world: KeyDoorWorld):
        self._maps, self._world = maps, world
        self.family = maps.family
        self.candidates = tuple(c.room for c in maps.candidates)

    def estimate(self, queries) -> UserModelEstimate:
        return self._maps.estimate(queries)

    def view(self, index: int) -> ModelView:
        room = self.candidates[index]
        return ModelView.seen(enumerate_world_model(KeyDoorDynamics(room)), self._world.view(room))

    def moved(self, index: int) -> None:
        return None  # the present stage finds the differences from the maps' realizations
