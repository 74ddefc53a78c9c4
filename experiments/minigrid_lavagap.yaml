# MiniGrid's own LavaGapS7, unmodified: a column of lava with one gap between the agent and the
# goal; stepping into the lava ends the episode with nothing. PPO on the egocentric 7 x 7 view.
name: minigrid-lavagap
seed: 0
env:
  id: minigrid
  name: MiniGrid-LavaGapS7-v0
  train_seeds: 1000
  held_out_seeds: 200
training:
  total_timesteps: 200000
  stop_at_success: 0.98
  # PPO's settings before the key/door room's defaults changed (issue 16): measured on this
  # env; the new defaults are not yet
  n_envs: 8
  n_steps: 128
  batch_size: 256
  n_epochs: 4
  learning_rate: 0.001
scenarios:
  - id: seed-0              # the gap at (4, 4); the goal at (5, 5)
    env_seed: 0
    locations: {G: [4, 4]}
    user_model:             # the user believes the goal is on this side of the lava
      true_room: {object: goal, cell: [3, 5]}
      queries: ["why not forward at (3,4) facing south?"]
  - id: seed-1
    env_seed: 1
