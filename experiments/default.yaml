# The default experiment: the paper's key/door world (7 x 7, random key and door every episode),
# PPO on the 9-number symbolic observation, and the world models of two rooms.
name: keydoor-default
seed: 0
env:
  id: keydoor
  size: 7
  observation: symbolic
  holdout_fraction: 0.2
training:
  algorithm: ppo
  total_timesteps: 800000
  stop_at_success: 0.98
  net_arch: [128, 128]
  learning_rate: 0.003
  ent_coef: 0.03          # a softer policy finds ways around a blocked concept (see README)
  eval_episodes: 300
world_model:
  min_transitions: 2000
  max_exploration_episodes: 200
scenarios:
  - id: key-left-door-middle
    layout: {keys: [[1, 4]], door: [3, 2], agent: [1, 1, 0]}
    user_model:             # the user believes the door is lower in the wall; the query says so
      family: door
      true_layout: {keys: [[1, 4]], door: [3, 4]}
      queries: ["why not open at (2,4) facing east with the key?"]
  - id: key-top-door-low
    layout: {keys: [[2, 1]], door: [4, 4], agent: [1, 3, 3]}
    user_model:             # the user believes the key is elsewhere; these queries fit many rooms
      family: key
      true_layout: {keys: [[3, 5]], door: [4, 4]}
      queries: ["why not forward at (1,3) facing south?", "why not right at (1,5) facing south?"]
