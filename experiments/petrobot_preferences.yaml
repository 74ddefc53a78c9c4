# The pet robot's interaction level (Castro-González et al., §IV-B, §V): what each user likes.
# xar run experiments/petrobot_preferences.yaml --out runs/petrobot_preferences
name: aibo-preferences
seed: 0
env:
  id: aibo_preferences
  session_minutes: 120            # the user's time before walking out tired
  ignored_seconds: 270            # an unliked behaviour: three breaks of asking, then give up
agent:                            # the paper's parameters
  algorithm: q_learning
  alpha: 0.5
  gamma: 0.8
  learning_sessions: 2            # semi-random: every behaviour not running alike
  exploit_temperature: 20         # then one session of softmax at a low temperature
users:                            # simulated users; the favourite sequence loops back to its start
  - name: A
    favourite: [shake, turn, follow]
  - name: B
    favourite: [follow, shake, turn]
  - name: C                       # never likes turning: the sequence is follow <-> shake
    favourite: [follow, shake]
    dislikes: [turn]
    # each user also takes: favourite_probability 0.9, favourite_seconds 240 (mean stroking
    # time of the favourite next behaviour), liked_probability 0.3, liked_seconds 60
