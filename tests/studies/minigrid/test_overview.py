"""What a MiniGrid run says of its policy: the curriculum it learned in, and its success on
held-out seeds whose layout, and whose grid, no training seed makes (issue 28)."""

from xar_pipeline.studies.minigrid.run import new_layouts_summary, overview


def record(rate: float, greedy: float, n: int) -> dict:
    return {"success_rate": rate, "greedy": {"success_rate": greedy}, "mean_return": 0.9,
            "n_episodes": 300, "n_layouts": n}


def test_the_overview_names_the_curriculum_and_the_rooms_never_seen():
    policy = {**record(1.0, 0.95, 200), "timesteps": 163_840, "train_seeds": 200,
              "curriculum": [{"env": "MiniGrid-DoorKey-5x5-v0", "timesteps": 40_960,
                              "passed": True}],
              "new_layouts": {**record(1.0, 0.94, 196), "new_grids": record(0.99, 0.92, 90)}}
    text = " ".join(overview("MiniGrid-DoorKey-8x8-v0", policy))
    assert ("trained here for 163,840 steps on 200 env seeds, first in a curriculum of "
            "MiniGrid-DoorKey-5x5-v0 until 40,960 steps") in text
    assert ("On the 90 whose grid no training seed generates, rooms the agent was never in "
            "(300 episodes): success 99.0% sampling its actions, 92.0% greedy") in text
    assert new_layouts_summary(policy["new_layouts"]) == (
        "on the 196 of them whose layout was never trained on: 100.0%, greedy 94.0%",
        "on the 90 whose grid was never trained on: 99.0%, greedy 92.0%")


def test_without_a_new_grid_it_says_so():
    new = {**record(1.0, 1.0, 53), "new_grids": {"n_layouts": 0}}
    assert new_layouts_summary(new)[1] == "on the 0 whose grid was never trained on: none"
    policy = {**record(1.0, 1.0, 200), "timesteps": 9, "train_seeds": 1000, "new_layouts": new}
    assert "Every one of them has a grid some training seed generates" in " ".join(
        overview("MiniGrid-DoorKey-6x6-v0", policy))
