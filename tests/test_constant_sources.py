"""Constant sources: their outputs never invalidate a cache downstream (Drake's own constant
sources' outputs depend on time)."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from rgb2dmp.system.constant_sources import ConstantValue, ConstantVector


class CountingCache(LeafSystem):
    """Input u (abstract or vector); output y evaluates a cache on u and counts its runs."""

    def __init__(self, model):
        super().__init__()
        self.runs = 0
        if isinstance(model, AbstractValue):
            port = self.DeclareAbstractInputPort("u", model)
        else:
            port = self.DeclareVectorInputPort("u", BasicVector(len(model)))
        cache = self.DeclareCacheEntry(
            "copy of u",
            ValueProducer(allocate=lambda: AbstractValue.Make(0), calc=self._Calc),
            prerequisites_of_calc={self.input_port_ticket(port.get_index())},
        )
        self.DeclareAbstractOutputPort(
            "y",
            lambda: AbstractValue.Make(0),
            lambda context, output: output.set_value(cache.Eval(context)),
            prerequisites_of_calc={cache.ticket()},
        )

    def _Calc(self, context, value):
        self.runs += 1
        value.set_value(self.runs)


def _Runs(source, model) -> tuple[int, object]:
    builder = DiagramBuilder()
    builder.AddSystem(source)
    sink = builder.AddSystem(CountingCache(model))
    builder.Connect(source.get_output_port(0), sink.get_input_port(0))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    for t in (0.0, 0.5, 1.0):
        context.SetTime(t)
        sink.get_output_port(0).Eval(sink.GetMyContextFromRoot(context))
    return sink.runs, source.get_output_port(0).Eval(source.GetMyContextFromRoot(context))


@pytest.mark.parametrize(
    "ours, drakes, model",
    [
        (
            ConstantValue(AbstractValue.Make("mug")),
            ConstantValueSource(AbstractValue.Make("mug")),
            AbstractValue.Make(""),
        ),
        (ConstantVector([1.0, 2.0]), ConstantVectorSource([1.0, 2.0]), [0.0, 0.0]),
    ],
)
def test_a_constant_source_keeps_a_downstream_cache_valid_over_time(ours, drakes, model):
    runs, value = _Runs(ours, model)
    assert runs == 1
    if isinstance(model, AbstractValue):
        assert value == "mug"
    else:
        np.testing.assert_allclose(value, [1.0, 2.0])
    assert _Runs(drakes, model)[0] == 3  # Drake's: recomputed at every new time
