"""A manifest small enough to train in a couple of seconds, for tests of the whole run."""

import yaml

TINY = {
    "name": "tiny",
    "seed": 3,
    "env": {"size": 5},
    "training": {"total_timesteps": 2048, "check_every": 1024, "check_episodes": 5,
                 "n_envs": 2, "n_steps": 256, "batch_size": 64, "n_epochs": 4,
                 "learning_rate": 0.001, "eval_episodes": 10},
    "world_model": {"min_transitions": 600, "max_exploration_episodes": 5},
    "importance": {"background": 8, "monte_carlo_rollouts": 10},
    "user_model": {"dimensions": 8, "epochs": 20},
    "evaluation": {"n_observers": 20, "attention": [1]},
    "scenarios": [{"id": "a", "layout": {"keys": [[1, 1]], "door": [2, 2], "agent": [1, 3, 3]},
                   "user_model": {"family": "door", "true_layout": {"keys": [[1, 1]],
                                                                    "door": [2, 1]},
                                  "queries": ["why not right at (1,1) facing north with the key?"]}}],
}


def write_tiny(path, **overrides):
    path.write_text(yaml.safe_dump({**TINY, **overrides}))
    return path
