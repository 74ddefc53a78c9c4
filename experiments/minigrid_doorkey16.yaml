# MiniGrid's own DoorKey-16x16, unmodified: PPO on the agent's egocentric 7 x 7 view (MiniGrid's
# ImgObsWrapper). It learns DoorKey-5x5 first, then DoorKey-8x8, then this room: the same view
# and actions, in rooms small enough that its sampled steps find the goal. Env seeds 0..999
# make 955 of this env's grids; the held-out seeds almost all make a new one.
#
# A memoryless greedy policy loops in a room this large (the same view, the same action): its
# greedy success stayed near 0.5 while sampling reached 1.00, so training stops on the
# sampling policy alone (stop_greedy_at 0), and the plans explained are mostly sampled ones.
# The room's ideal world model has about 300,000 states (the key can be dropped on any cell;
# env seed 0: 358,404 states, 2.5 million edges, a GraphML file of 580 MB), so this study has
# no user model, whose candidate rooms would each need one. Its importance stage is exact on
# that model, by backward induction over the episode's 2,560 steps: about 2 minutes a scene
# on this 2-core machine, hours for a plan. Train and evaluate it (a few minutes); a full run
# is for a bigger machine.
name: minigrid-doorkey-16x16
seed: 0
env:
  id: minigrid
  name: MiniGrid-DoorKey-16x16-v0
  curriculum: [MiniGrid-DoorKey-5x5-v0, MiniGrid-DoorKey-8x8-v0]
  train_seeds: 1000
  held_out_seeds: 200       # 100 check training's stop, 100 evaluate it
training:
  total_timesteps: 2000000
  stop_at_success: 0.98
  stop_greedy_at: 0.0
  n_envs: 16
  n_steps: 128
  batch_size: 256
  n_epochs: 4
  learning_rate: 0.001
  ent_coef: 0.01
  eval_episodes: 200
world_model:
  max_states: 500000
importance:                 # exact on the ideal world model; its Monte Carlo check, 100
  monte_carlo_rollouts: 0   # rollouts of up to 2,560 steps a scene, would take most of an hour
scenarios:
  - id: seed-0              # the key at (9,10), the door at (12,5)
    env_seed: 0
    locations: {K: [9, 10], D: [12, 5]}
