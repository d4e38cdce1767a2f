"""The unveil task's entry in the task registry (`rgb2dmp.diagrams.tasks`): the vine station,
its episodes, demos and annotation, and the episode benchmark's defaults."""

from __future__ import annotations

from pathlib import Path

from rgb2dmp.diagrams.episodes.seeds import TEST_SEEDS
from rgb2dmp.diagrams.tasks import EpisodeBenchmark, Task
from rgb2dmp.diagrams.unveil.annotate import UNVEIL_ANNOTATION
from rgb2dmp.diagrams.unveil.demos import UnveilDemos
from rgb2dmp.diagrams.unveil.layout import UNVEIL_LAYOUT
from rgb2dmp.diagrams.unveil.task import UnveilTask, load_unveil_policy

__all__ = ["TASK"]

SHIPPED_POLICY = Path(__file__).resolve().parents[2] / "learned/checkpoints/unveil_sim_side_net"
"""The shipped sim Resnet-DMP with its side network (the package's learned/ beside diagrams/)."""

TASK = Task(
    name="unveil",
    layout=UNVEIL_LAYOUT,
    episodes=UnveilTask(),
    demos=UnveilDemos(),
    annotation=UNVEIL_ANNOTATION,
    benchmark=EpisodeBenchmark(
        policy=str(SHIPPED_POLICY),
        seeds=range(TEST_SEEDS.start, TEST_SEEDS.start + 3),
        rtf_goal=2.0,
        load_policy=load_unveil_policy,
    ),
)
