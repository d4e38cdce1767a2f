"""Constant sources whose outputs depend on nothing.

Drake's ConstantVectorSource and ConstantValueSource declare their outputs with the default
prerequisites, time among them, so a cache downstream of one is recomputed at every simulation
step: a view-conditioned unveil perception fed by one re-checks its image at each step (610
times an episode, which runs 60 % slower), a grasp perception given its target kind by a
ConstantValueSource re-keys its 640 x 480 image every 10 ms (1.5 s of a 9 s episode). These
outputs have no prerequisites.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["ConstantValue", "ConstantVector"]


class ConstantVector(LeafSystem):
    """Output port ``y``: the value given, a vector, never changing."""

    def __init__(self, value):
        super().__init__()
        v = np.asarray(value, dtype=float).reshape(-1)
        self.DeclareVectorOutputPort(
            "y",
            BasicVector(v.size),
            lambda context, output: output.SetFromVector(v),
            prerequisites_of_calc={self.nothing_ticket()},
        )


class ConstantValue(LeafSystem):
    """Output port ``y``: a copy of the abstract value given (e.g. ``AbstractValue.Make("mug")``),
    never changing."""

    def __init__(self, value: AbstractValue):
        super().__init__()
        model = value.Clone()
        self.DeclareAbstractOutputPort(
            "y",
            model.Clone,
            lambda context, output: output.SetFrom(model),
            prerequisites_of_calc={self.nothing_ticket()},
        )
