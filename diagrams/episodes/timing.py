"""The wall-clock parts of one episode, shared by the tasks' episodes and `run_episodes`."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["EpisodeTiming"]


@dataclass
class EpisodeTiming:
    """Wall-clock seconds of the parts of one episode.

    Attributes:
        build: building the diagram (0 when an existing one was reused).
        capture: rendering the camera image at capture time (and the steps up to it).
        perception: the policy's evaluations of its weights (and the look's finder).
        simulation: simulating from the capture to the end.
        rendering: the final colour and label images and the reference render.
        total: all of the above.
        simulated: simulated time (s).
    """

    build: float = 0.0
    capture: float = 0.0
    perception: float = 0.0
    simulation: float = 0.0
    rendering: float = 0.0
    total: float = 0.0
    simulated: float = 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall time, building excluded."""
        wall = self.total - self.build
        return self.simulated / wall if wall > 0 else float("inf")
