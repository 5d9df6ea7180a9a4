"""A scratch plant context in a cache entry, as Drake's `InverseDynamics` keeps one.

Every context of a diagram gets its own scratch context (allocated with the
cache), so contexts never share plant state; it is refreshed from the state
input only when that changes.
"""

from __future__ import annotations

from pydrake.common.value import Value
from pydrake.systems.framework import CacheEntry, InputPort, LeafSystem, ValueProducer


def declare_plant_context(system: LeafSystem, plant, state: InputPort) -> CacheEntry:
    """Declare on `system` a cache entry holding a context of `plant` set to the plant state
    x = [q; v] of the input port `state`; `entry.Eval(context)` returns that plant context."""
    def calc(context, value) -> None:
        plant.SetPositionsAndVelocities(value.get_mutable_value(), state.Eval(context))

    return system.DeclareCacheEntry(
        "plant_context", ValueProducer(
            allocate=lambda: Value[object](plant.CreateDefaultContext()), calc=calc),
        prerequisites_of_calc={system.input_port_ticket(state.get_index())})
