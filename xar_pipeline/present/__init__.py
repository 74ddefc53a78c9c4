"""Stage 4: explanations a person reads and sees.

:func:`explain_scenario` is the entry: for one scenario's scenes it picks the scenes of each
of the paper's six conditions (:mod:`~xar_pipeline.present.conditions`), says them in words
(:mod:`~xar_pipeline.present.verbal`) and draws them (:mod:`~xar_pipeline.present.panels`).
:mod:`~xar_pipeline.present.report` writes ``report.html``.
"""

from xar_pipeline.present.conditions import CONDITIONS, Choice, ModelView, choose_scenes
from xar_pipeline.present.explain import (
    explain_scenario,
    object_cells,
    object_differences,
    scene_marks,
)

__all__ = ["CONDITIONS", "Choice", "ModelView", "choose_scenes", "explain_scenario",
           "object_cells", "object_differences", "scene_marks"]
