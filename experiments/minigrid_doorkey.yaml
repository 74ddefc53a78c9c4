# MiniGrid's own DoorKey, unmodified: PPO on the agent's egocentric 7 x 7 view (MiniGrid's
# ImgObsWrapper), trained on env seeds 0..999 and evaluated on 200 seeds after them.
name: minigrid-doorkey
seed: 0
env:
  id: minigrid
  name: MiniGrid-DoorKey-5x5-v0
  train_seeds: 1000
  held_out_seeds: 200
training:
  total_timesteps: 400000
  stop_at_success: 0.98
  n_envs: 16                # twice the default: the reward is sparse, and 16 episodes per update
                            # found it early for 8 of 8 training seeds (200-207), 8 envs for 8 of 9
scenarios:
  - id: seed-0              # the user believes the key lies one cell further north
    env_seed: 0
    locations: {A: [1, 1], B: [1, 2]}
    user_model:
      true_room: {object: yellow_key, cell: [1, 1]}
      queries: ["why not forward at (1,3) facing north?"]
  - id: seed-1
    env_seed: 1
