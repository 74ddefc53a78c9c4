# MiniGrid's own DoorKey-8x8, unmodified: PPO on the agent's egocentric 7 x 7 view (MiniGrid's
# ImgObsWrapper). Trained straight on this env with the DoorKey-6x6 settings, PPO did not
# succeed once in 600,000 steps; it learns DoorKey-5x5 first (the same view and actions, a
# room small enough that random steps find the goal), and then this room. It trains on env
# seeds 0..199, which make 143 of DoorKey-8x8's grids, so that about half of the held-out seeds
# make a room it was never in (results.json: policy.new_layouts.new_grids).
name: minigrid-doorkey-8x8
seed: 0
env:
  id: minigrid
  name: MiniGrid-DoorKey-8x8-v0
  curriculum: [MiniGrid-DoorKey-5x5-v0]
  train_seeds: 200
  held_out_seeds: 400       # 200 check training's stop, 200 evaluate it
training:
  total_timesteps: 1000000
  stop_at_success: 0.98
  n_envs: 16
  n_steps: 128
  batch_size: 256
  n_epochs: 4
  learning_rate: 0.001
  ent_coef: 0.01
  stop_greedy_at: 0.90      # the README's figures were measured with it
scenarios:
  - id: seed-0              # the key at B; the user believes it lies at A
    env_seed: 0
    locations: {A: [2, 2], B: [4, 5]}
    user_model:
      true_room: {object: yellow_key, cell: [2, 2]}
      queries: ["why not pickup at (2,3) facing north?"]
  - id: seed-1
    env_seed: 1
