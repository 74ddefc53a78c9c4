"""Any registered MiniGrid env as a :class:`~xar_pipeline.world.World`, seen through the
agent's egocentric 7 x 7 view (MiniGrid's ``ImgObsWrapper``).

A layout is MiniGrid's own seeded generation, with the agent's pose if the scenario gives one
(:class:`~xar_pipeline.envs.minigrid_world.MiniGridLayout`); its room is that layout restored
and stepped through MiniGrid's own ``step`` (:class:`~xar_pipeline.envs.minigrid_world.
MiniGridDynamics`). The pose is part of a room here: the states reachable from it, and so
the world models, depend on where the agent starts. The user's candidate maps are the rooms
with one object elsewhere (:mod:`xar_pipeline.user_model.minigrid`).
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Any, Callable, Sequence

from minigrid.core.constants import IDX_TO_COLOR, IDX_TO_OBJECT, STATE_TO_IDX
from PIL import Image

from xar_pipeline._files import write_atomic
from xar_pipeline.envs.grid import DIRECTION_NAMES, goal_reward
from xar_pipeline.envs.minigrid_world import (
    MiniGridDynamics,
    MiniGridLayout,
    MiniGridTask,
    restore,
    tracked_objects,
)
from xar_pipeline.errors import ManifestError, QueryError
from xar_pipeline.importance import RewardModel
from xar_pipeline.present import ModelView
from xar_pipeline.present.panels import minigrid_grid
from xar_pipeline.present.verbal import object_action_words, object_phrase, thing_ahead
from xar_pipeline.studies.minigrid.manifest import MiniGridManifest
from xar_pipeline.studies.minigrid.observers import (
    map_dynamics,
    map_id,
    question_rooms,
    study_scenario,
)
from xar_pipeline.types import State, WorldModel
from xar_pipeline.user_model.minigrid import (
    MiniGridCandidateMaps,
    MovedObject,
    RoomAsIs,
    named_goals,
    parse_minigrid_query,
)
from xar_pipeline.views.egocentric import EgocentricView, dynamics_view
from xar_pipeline.world_model import enumerate_world_model

#: the user model's one family here (the key/door room's are user_model/candidates.py's)
FAMILY = "one_object_elsewhere"


class MiniGridWorld:
    """A MiniGrid env under one manifest (its name and keyword arguments)."""

    study = "minigrid"

    def __init__(self, manifest: MiniGridManifest):
        self.manifest = manifest

    @functools.cached_property
    def action_names(self) -> tuple[str, ...]:
        env = self.make_env([])
        try:
            return tuple(env.action_names)
        finally:
            env.close()

    # -- rooms --------------------------------------------------------------------------------

    def scenario_layout(self, scenario) -> MiniGridLayout:
        return self.manifest.layout(scenario)

    @functools.cache
    def room(self, layout: MiniGridLayout) -> MiniGridDynamics:
        """The layout as MiniGrid's dynamics: its env, restored and stepped (one a layout:
        importance and present see the same states, their images cached)."""
        return MiniGridDynamics(self.manifest.env.name, layout.env_seed, agent=layout.agent,
                                **self.manifest.env.kwargs)

    def layout_of(self, room: MiniGridDynamics) -> MiniGridLayout:
        return room.layout

    def start_state(self, layout: MiniGridLayout) -> State:
        return self.room(layout).start_states()[0]

    def split(self, seed: int) -> tuple[list[MiniGridLayout], list[MiniGridLayout]]:
        """Env seeds 0 .. train_seeds - 1 and the scenarios' layouts (always trained on: their
        learned world models come from that experience) against the held-out seeds after
        them, less any a scenario trains on. ``seed`` is not needed: MiniGrid's seeds are."""
        env, scenarios = self.manifest.env, self.manifest.scenarios
        train = [MiniGridLayout(s) for s in range(env.train_seeds)]
        train += [self.scenario_layout(s) for s in scenarios
                  if s.agent is not None or s.env_seed >= env.train_seeds]
        first, scenario_seeds = env.train_seeds, {s.env_seed for s in scenarios}
        held_out = [MiniGridLayout(s) for s in range(first, first + env.held_out_seeds)
                    if s not in scenario_seeds]
        return train, held_out

    def read_layout(self, data: dict[str, Any]) -> MiniGridLayout:
        agent = data.get("agent")
        return MiniGridLayout(data["env_seed"], tuple(agent) if agent else None)

    # -- the env ------------------------------------------------------------------------------

    def make_env(self, layouts: Sequence[MiniGridLayout]) -> MiniGridTask:
        """The env of the manifest, drawing one of ``layouts`` at each reset."""
        return MiniGridTask(self.manifest.env.name, list(layouts), self.manifest.env.kwargs)

    def make_rollouts(self, layouts: Sequence[MiniGridLayout], n: int):
        """``n`` episodes of the env side by side (evaluation, Monte Carlo)."""
        from xar_pipeline.agents.evaluate import EnvRollouts

        return EnvRollouts([self.make_env(layouts) for _ in range(n)])

    def make_vec_env(self, layouts: Sequence[MiniGridLayout], n_envs: int):
        """PPO's training env: ``n_envs`` copies in one process, recording experience."""
        from xar_pipeline.agents.ppo import RecordedVecEnv  # SB3 and torch: a run only

        return RecordedVecEnv(lambda: self.make_env(layouts), n_envs)

    def spaces(self):
        return self.manifest.spaces()

    def curriculum(self) -> list[tuple[str, MiniGridWorld]]:
        """The manifest's ``env.curriculum``: each env as it is registered (its own kwargs),
        its seeds 0 .. train_seeds - 1 trained on, no scenario."""
        env = self.manifest.env
        return [(name, MiniGridWorld(dataclasses.replace(
                    self.manifest, env=dataclasses.replace(env, name=name, kwargs={},
                                                           curriculum=()), scenarios=())))
                for name in env.curriculum]

    # -- dynamics -----------------------------------------------------------------------------

    def dynamics(self, room: MiniGridDynamics) -> MiniGridDynamics:
        return room

    def ideal_world_model(self, room: MiniGridDynamics) -> WorldModel:
        """Breadth-first search through MiniGrid's ``step``, up to ``world_model.max_states``."""
        limit = self.manifest.world_model.max_states
        try:
            return enumerate_world_model(room, max_states=limit, state_label=room.state_label)
        except ValueError:
            raise ManifestError(f"world_model.max_states: more than {limit:,} states are "
                                f"reachable in {room.name} with env seed {room.seed}; raise "
                                "it (a search takes about 1 s per 10,000 states) or use a "
                                "smaller env") from None

    def state_label(self, room: MiniGridDynamics) -> Callable[[State], str]:
        return room.state_label

    # -- view and reward ----------------------------------------------------------------------

    @functools.cache
    def view(self, room: MiniGridDynamics) -> EgocentricView:
        """The room as the policy sees it: MiniGrid's own 7 x 7 image of each state."""
        return dynamics_view(room)

    def rewards(self, room: MiniGridDynamics) -> RewardModel:
        horizon = room.env.unwrapped.max_steps
        return RewardModel(edge_reward=lambda data: float(data["reward"] > 0),
                           time_weight=lambda t: goal_reward(t, horizon), horizon=horizon)

    # -- the user's map -----------------------------------------------------------------------

    def parse_query(self, text: str, room: MiniGridDynamics):
        return parse_minigrid_query(text, room)

    def user_maps(self, scenario, room: MiniGridDynamics, learned: WorldModel, seed: int
                  ) -> MiniGridUserMaps:
        env = self.manifest.env
        return MiniGridUserMaps(MiniGridCandidateMaps(room, env.name, env.kwargs,
                                                      self.manifest.user_model, seed, learned),
                                room)

    def true_map(self, scenario) -> MovedObject:
        true = scenario.user_model.true_room
        return MovedObject(true.object, true.cell)

    def read_map(self, data: dict[str, Any] | None) -> MovedObject | RoomAsIs | None:
        if data is None:
            return None
        return RoomAsIs() if data.get("name") is None else MovedObject.from_dict(data)

    # -- panels and words ---------------------------------------------------------------------

    def map_id(self, user_map: MovedObject | RoomAsIs) -> str:
        return map_id(user_map)

    def map_room(self, layout: MiniGridLayout, user_map) -> MiniGridDynamics:
        """The layout's room as ``user_map`` has it: its object elsewhere, the agent where it
        starts."""
        return map_dynamics(self, self.room(layout), user_map)

    def render_room(self, layout: MiniGridLayout, path: Path, user_map=None,
                    coordinates: bool = False) -> Path:
        """A PNG of the layout's first state from MiniGrid's own renderer (as ``user_map``
        has it: its object elsewhere). ``coordinates`` is not drawn: MiniGrid's frames have
        no margin for them."""
        room = self.map_room(layout, user_map)
        restore(room.env, room.start_states()[0])
        frame = Image.fromarray(room.env.unwrapped.get_frame(highlight=False))
        return write_atomic(path, lambda tmp: frame.save(tmp, format="PNG"))

    def panel_grid(self, room: MiniGridDynamics, state: State, shown: set[tuple[str, str]]):
        return minigrid_grid(room, state, shown)

    def scene_phrase(self, scene, room: MiniGridDynamics, locations, take: str = "get") -> str:
        return object_phrase(scene, room, locations, take)

    def action_words(self, room: MiniGridDynamics, state: State, action: str) -> str:
        return object_action_words(room, state, action)

    def futile(self, room: MiniGridDynamics, state: State, action: str) -> str | None:
        """Why ``action`` would change nothing in ``state`` (None if it would)."""
        index = room.action_names.index(action)
        if any(next_state != state for next_state, *_ in room.outcomes(state, index)):
            return None
        thing = thing_ahead(room, state)
        return f"it would change nothing with the {thing} ahead" if thing != "floor" else \
            "it would change nothing there"

    def state_words(self, room: MiniGridDynamics, state: State) -> str:
        """"at (x,y) facing east carrying the yellow key, with the yellow door open"."""
        x, y, d, carried_type, carried_colour = state[:5]
        parts = [f"at ({x},{y}) facing {DIRECTION_NAMES[d]}"]
        if carried_type:
            parts.append(f" carrying the {IDX_TO_COLOR[carried_colour]} "
                         f"{IDX_TO_OBJECT[carried_type]}")
        doors = [o for o in tracked_objects(room.env) if o.type == "door"]
        for i, door in enumerate(doors):
            if state[5 + i] == STATE_TO_IDX["open"]:
                parts.append(f", with the {door.color} door open")
        return "".join(parts)

    def form_words(self, room: MiniGridDynamics, x: int, y: int, direction: str,
                   holding: bool, door_open: bool) -> str:
        """The ask page's controls in the query grammar's words: holding the room's first
        key (or other object to carry), its first door open."""
        objects = tracked_objects(room.env)
        words = f"at ({x},{y}) facing {direction}"
        if holding:
            carried = [o for o in objects if o.type != "door" and o.container is None]
            if not carried:
                raise QueryError("holding: this room has nothing to carry; leave it off")
            words += f" carrying the {carried[0].color} {carried[0].type}"
        if door_open:
            doors = [o for o in objects if o.type == "door"]
            if not doors:
                raise QueryError("door_open: this room has no door; leave it off")
            words += f", with the {doors[0].color} door open"
        return words

    def page_room(self, layout: MiniGridLayout) -> dict[str, Any]:
        """The room as the ask page draws it: each cell's kind (and colour) at the start."""
        room = self.room(layout)
        start = room.start_states()[0]
        restore(room.env, start)
        grid = room.env.unwrapped.grid
        cells = [[_kind(grid.get(x, y)) for x in range(grid.width)] for y in range(grid.height)]
        objects = tracked_objects(room.env)
        carried = [o for o in objects if o.type != "door" and o.container is None]
        doors = [o for o in objects if o.type == "door"]
        return {"size": max(grid.width, grid.height), "width": grid.width,
                "height": grid.height, "cells": cells, "start": list(start[:3]),
                "holding": f"carrying the {carried[0].color} {carried[0].type}" if carried
                else None, "door": f"the {doors[0].color} door open" if doors else None}

    # -- the simulated observers --------------------------------------------------------------

    def observer_scenario(self, scenario, learned: WorldModel):
        room = self.room(scenario.layout)
        return study_scenario(scenario, self, room, ModelView.seen(learned, self.view(room)))

    def question_maps(self, scenario, n_maps: int = 4) -> list:
        user = scenario.user_model
        return question_rooms(self, self.room(scenario.layout),
                              [user.true, user.estimate.room], n_maps)



def _kind(obj) -> str:
    """A cell as the ask page names it: floor, wall, lava, goal, or "yellow key"."""
    if obj is None:
        return "floor"
    if obj.type in ("wall", "lava", "goal"):
        return obj.type
    return f"{obj.color} {obj.type}"


class MiniGridUserMaps:
    """The rooms with one object elsewhere of one scenario, built and embedded once."""

    family = FAMILY

    def __init__(self, maps: MiniGridCandidateMaps, room: MiniGridDynamics):
        self._maps, self._room = maps, room
        self.candidates = tuple(c.moved or RoomAsIs() for c in maps.candidates)

    def estimate(self, queries):
        return self._maps.estimate(queries)

    def view(self, index: int) -> ModelView:
        candidate = self._maps.candidates[index]
        return ModelView.seen(candidate.world_model, dynamics_view(candidate.dynamics))

    def moved(self, index: int) -> list[tuple[str, tuple]]:
        return moved_cells(self._room, self._maps.candidates[index].moved)


def moved_cells(room: MiniGridDynamics, moved: MovedObject | None) -> list[tuple[str, tuple]]:
    """Where the user's map and the room differ, ``[believed, actual]``: the moved object's
    kind at the cell the user believes and at the cell it is at; nothing for the room as
    it is."""
    if moved is None:
        return []
    at_reset = {o.name: (o.type, o.cell) for o in tracked_objects(room.env)}
    at_reset |= {name: ("goal", cell) for name, cell in named_goals(room.env.unwrapped.grid)}
    kind, cell = at_reset[moved.name]
    return [(kind, tuple(moved.cell)), (kind, tuple(cell))]


__all__ = ["FAMILY", "MiniGridUserMaps", "MiniGridWorld", "moved_cells"]
