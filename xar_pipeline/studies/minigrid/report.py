"""The sections of ``report.html`` for a MiniGrid run: an overview of the env and the policy,
then each scenario as the key/door study reports it (its room, scenes and six conditions)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from xar_pipeline.present.report import Section, paragraph, table
from xar_pipeline.studies.keydoor.report import scenario_sections
from xar_pipeline.studies.keydoor.results import ScenarioResult


def success_line(what: str, record: Mapping) -> str:
    return (f"{what} ({record['n_episodes']} episodes): success {record['success_rate']:.1%} "
            f"sampling its actions, {record['greedy']['success_rate']:.1%} greedy; mean "
            f"return {record['mean_return']:.3f}.")


def new_layouts_line(new: Mapping | None) -> str:
    """What the policy does on held-out seeds whose layout no training seed generates."""
    if new is None:
        return ("The policy was trained elsewhere: which layouts it saw is not known, so the "
                "held-out seeds are only those xar did not train on.")
    if not new["n_layouts"]:
        return ("Every held-out env seed generates a layout some training seed also generates "
                "(a small env has few layouts).")
    return success_line(f"On the {new['n_layouts']} of them whose layout (grid and start "
                        "pose) no training seed generates", new) + (
        f" {new['new_grids']} of them have a grid no training seed generates; the others "
        "differ from a trained layout only in where the agent starts.")


def minigrid_sections(env_name: str, policy: Mapping, timings: Mapping[str, float],
                      scenarios: Sequence[ScenarioResult], out: Path) -> list[Section]:
    """Overview, then per scenario: the room, the scenes, the six conditions."""
    new = policy["new_layouts"]
    where = ("trained elsewhere, " + policy["source"]["path"] if "source" in policy
             else f"trained here for {policy['timesteps']:,} steps on {policy['train_seeds']:,} "
                  "env seeds")
    blocks = [paragraph(f"{env_name}, seen through the agent's egocentric 7 x 7 view; the "
                        f"policy was {where}."),
              paragraph(success_line(f"On {policy['n_layouts']} held-out env seeds", policy)),
              paragraph(new_layouts_line(new), "note"),
              table(["stage", "seconds"], [(k, float(v)) for k, v in timings.items()], 2),
              paragraph("Panels show the room's walls and lava and, of its objects, only "
                        "those the scene is about; tinted cells are where that change is "
                        "possible in the robot's learned world model.", "note")]
    return [Section("Overview", blocks)] + [section for scenario in scenarios
                                             for section in scenario_sections(scenario, out)]
