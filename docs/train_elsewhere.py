"""An agent trained elsewhere: plain stable-baselines3 on xar's key/door env or on any
MiniGrid env, as someone who has never seen xar's training would write it, saved with
``model.save``. A manifest with ``policy: {path: THE.zip, algorithm: ALGO}`` then explains
this agent without training one (README, "Your own agent").

    .venv/bin/python docs/train_elsewhere.py --algorithm ppo --timesteps 300000 \\
        --out runs/elsewhere/ppo.zip
    .venv/bin/python docs/train_elsewhere.py --env MiniGrid-DoorKey-5x5-v0 \\
        --timesteps 150000 --out runs/elsewhere/doorkey.zip

Nothing of xar is used but the env's registration (``import xar_pipeline.envs``); the room is
drawn anew every episode, as ``gymnasium.make`` gives it. A MiniGrid env is seen through
MiniGrid's own ``ImgObsWrapper`` (the egocentric 7 x 7 image), as xar's MiniGrid study sees it.
"""

import argparse
from pathlib import Path

import gymnasium as gym
from minigrid.wrappers import ImgObsWrapper
from stable_baselines3 import A2C, DQN, PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import xar_pipeline.envs  # noqa: F401  (registers xar/KeyDoor-v0 with gymnasium)

ALGORITHMS = {"ppo": PPO, "a2c": A2C, "dqn": DQN}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algorithm", choices=ALGORITHMS, default="ppo")
    parser.add_argument("--env", default="xar/KeyDoor-v0",
                        help="xar/KeyDoor-v0 (with --size, --observation) or a MiniGrid env id")
    parser.add_argument("--size", type=int, default=7)
    parser.add_argument("--observation", choices=("symbolic", "egocentric"), default="symbolic")
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--n-steps", type=int, default=None,
                        help="PPO's and A2C's steps per env and update (SB3's n_steps)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    minigrid = args.env.startswith("MiniGrid-")
    env_kwargs = {} if minigrid else {"size": args.size, "observation": args.observation}
    wrapper = ImgObsWrapper if minigrid else None
    env = make_vec_env(args.env, n_envs=args.n_envs, seed=args.seed, env_kwargs=env_kwargs,
                       wrapper_class=wrapper)
    settings = {} if args.n_steps is None or args.algorithm == "dqn" else {"n_steps": args.n_steps}
    model = ALGORITHMS[args.algorithm]("MlpPolicy", env, seed=args.seed, device="cpu", **settings)
    model.learn(total_timesteps=args.timesteps)
    model.save(args.out)
    test_env = gym.make(args.env, **env_kwargs)
    mean, std = evaluate_policy(model, Monitor(wrapper(test_env) if wrapper else test_env),
                                n_eval_episodes=args.eval_episodes)
    print(f"{args.out}: {args.algorithm.upper()} after {model.num_timesteps} steps, greedy "
          f"mean return {mean:.3f} +- {std:.3f} over {args.eval_episodes} episodes")


if __name__ == "__main__":
    main()
