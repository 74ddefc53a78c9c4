# The pet robot's survival level (Castro-González et al., §IV-A): when to go to the charger.
# xar run experiments/petrobot_survival.yaml --out runs/petrobot_survival
name: aibo-survival
seed: 0
env:
  id: aibo_survival
  play_drain: [0.1, 0.1, 0.8]     # P(a game drops the battery by 0, 1, 2 levels)
  charger_drain: [0.0, 0.5, 0.5]  # P(the walk to the charger drops it by 0, 1, 2 levels)
  play_reward: 100                # just after every game
  max_steps: 1000                 # a robot that charges in time never dies
agent:                            # the paper's parameters
  algorithm: q_learning
  temperature: 200                # Boltzmann selection while learning
  alpha: 0.1
  alpha_schedule: [[1000, 0.01]]  # [from episode, alpha]
  gamma: 0.9
  episodes: 2000
  exploit_temperature: 1.0        # acting on what it learnt: in effect greedy
  eval_episodes: 100
