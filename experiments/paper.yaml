# The user study of Sakai, Nagai & Abe (2023, §IV-B to §IV-E) as one manifest: six scenarios in
# which the user holds another map of the room than the robot, and the verbal scenario of Fig. 7.
# Even scenarios: the query identifies the user's map. Odd ones: it fits many maps, and the
# estimate fails. Every scenario gets the explanation of each of the six conditions.
name: paper-study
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
  ent_coef: 0.03
  eval_episodes: 300
scenarios:
  # 1-2: the user believes the key lies elsewhere.
  - id: s1-key-moved
    layout: {keys: [[2, 1]], door: [4, 4], agent: [1, 3, 3]}
    user_model:
      family: key
      true_layout: {keys: [[3, 5]], door: [4, 4]}
      # From (1,5) facing south, turning left faces the key at (3,5): the user of this map
      # asks for "left" ("right" would contradict their own map). "left" is optimal
      # there in the agent's room too: it rules maps out but says nothing of their sizes, and
      # six of the fifteen fit both queries, as an odd scenario should.
      queries: ["why not forward at (1,3) facing south?", "why not left at (1,5) facing south?"]
  - id: s2-key-moved
    layout: {keys: [[1, 5]], door: [3, 3], agent: [1, 1, 1]}
    user_model:
      family: key
      true_layout: {keys: [[2, 3]], door: [3, 3]}
      queries: ["why not pickup at (1,3) facing east?"]
  # 3-4: the user believes there is a second key.
  - id: s3-two-keys
    layout: {keys: [[2, 5]], door: [3, 2], agent: [1, 1, 0]}
    user_model:
      family: two_keys
      true_layout: {keys: [[1, 3], [2, 5]], door: [3, 2]}
      queries: ["why not forward at (1,1) facing south?"]
  - id: s4-two-keys
    layout: {keys: [[2, 5]], door: [4, 2], agent: [1, 1, 0]}
    user_model:
      family: two_keys
      true_layout: {keys: [[1, 2], [2, 5]], door: [4, 2]}
      queries: ["why not pickup at (1,1) facing south?"]
  # 5-6: the user believes the door (and its wall) is at another x.
  - id: s5-door-x
    layout: {keys: [[1, 2]], door: [4, 3], agent: [1, 4, 0]}
    user_model:
      family: door_x
      true_layout: {keys: [[1, 2]], door: [2, 3]}
      queries: ["why not right at (1,3) facing north with the key?"]
  - id: s6-door-x
    layout: {keys: [[1, 2]], door: [4, 3], agent: [1, 4, 0]}
    user_model:
      family: door_x
      true_layout: {keys: [[1, 2]], door: [3, 3]}
      queries: ["why not open at (2,3) facing east with the key?"]
  # Fig. 7: no key at location A, near the robot; the robot heads for the key at location B.
  - id: fig7-verbal
    layout: {keys: [[1, 5]], door: [3, 2], agent: [1, 2, 1]}
    locations: {A: [1, 4], B: [1, 5]}
    user_model:
      family: key
      true_layout: {keys: [[1, 4]], door: [3, 2]}
      queries: ["why not pickup at (1,3) facing south?"]
# Simulated observers answer the paper's question 1 (which of four maps is the robot's?) after
# each condition's explanation, beside the paper's human figures (Table 1, Table 4).
evaluation:
  n_observers: 1000
  attention: [1, 3]
  compare_with_paper: true
