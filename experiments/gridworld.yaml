# Cruz et al.'s grid world (seed 000): the probability of success of every state-action pair,
# memory-, learning- and introspection-based, side by side on one SARSA agent, in the
# deterministic and the stochastic world; the talk's heatmaps and its why / why-not answers.
name: cruz-gridworld
seed: 0
env:
  id: gridworld
  width: 4              # the talk's 3 x 4 world: 4 columns, 3 rows
  height: 3
  start: [0, 0]         # the talk's state 0
  goal: [3, 2]
  aversive: [[3, 1]]
  off_grid: fail        # leaving the grid fails (the talk's P_s = 0 for up and left at state 0)
  slip: 0.2             # the stochastic task: 10% each to the two sides
  max_steps: 100
  rewards: {goal: 1.0, fail: -1.0, step: -0.01}
tasks: [deterministic, stochastic]
agent:
  algorithm: sarsa
  alpha: 0.1
  gamma: 0.9
  temperature: 0.2      # every pair tried often enough to estimate (at 0.1 some only a few times)
  episodes: 2000
  eval_episodes: 500
success:
  introspection_normalization: min_max
explain:
  - state: [0, 0]       # "why down (or right) at state 0? why not left?"
    why_not: left
  - state: [2, 1]       # next to the aversive state
