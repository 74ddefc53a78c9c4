# MiniGrid's own DoorKey, unmodified: PPO on the agent's egocentric 7 x 7 view (MiniGrid's
# ImgObsWrapper), trained on env seeds 0..999; of the 200 seeds after them, half check when
# training stops and half evaluate it.
name: minigrid-doorkey
seed: 0
env:
  id: minigrid
  name: MiniGrid-DoorKey-6x6-v0
  train_seeds: 1000
  held_out_seeds: 200
training:
  total_timesteps: 600000
  stop_at_success: 0.98
  n_envs: 16                # the reward is sparse, and 16 episodes per update found it
                            # early for every fresh training seed tried
  # PPO's settings before the key/door room's defaults changed (issue 16): measured on this
  # env; the new defaults are not yet
  n_steps: 128
  batch_size: 256
  n_epochs: 4
  learning_rate: 0.001
scenarios:
  - id: seed-0              # the key at B; the user believes it lies at A
    env_seed: 0
    locations: {A: [1, 1], B: [2, 3]}
    user_model:
      true_room: {object: yellow_key, cell: [1, 1]}
      queries: ["why not pickup at (1,2) facing north?"]
  - id: seed-1
    env_seed: 1
evaluation:                 # simulated observers of question 1 (which room is the robot's?)
  n_observers: 1000
  attention: [1, 3]
