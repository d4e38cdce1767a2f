"""The grasp task's entry in the task registry (`rgb2dmp.diagrams.tasks`): the clutter-table
station, its episodes, demos and annotation, and the episode benchmark's defaults."""

from __future__ import annotations

from rgb2dmp.diagrams.episodes.seeds import GRASP_VALIDATION_SEEDS
from rgb2dmp.diagrams.grasp.annotate import GRASP_ANNOTATION
from rgb2dmp.diagrams.grasp.demos import GraspDemos
from rgb2dmp.diagrams.grasp.layout import GRASP_LAYOUT
from rgb2dmp.diagrams.grasp.task import GraspTask
from rgb2dmp.diagrams.tasks import EpisodeBenchmark, Task

__all__ = ["TASK"]

TASK = Task(
    name="grasp",
    layout=GRASP_LAYOUT,
    episodes=GraspTask(),
    demos=GraspDemos(),
    annotation=GRASP_ANNOTATION,
    benchmark=EpisodeBenchmark(
        policy="demonstrator",
        seeds=range(GRASP_VALIDATION_SEEDS.start, GRASP_VALIDATION_SEEDS.start + 4),
        rtf_goal=1.0,
    ),
)
