"""Sampling: the one joint-box rule, the one scrambled Sobol wrapper and the named seeds.

Modules: :mod:`.box` (:func:`joint_box`, :class:`JointBox`: bounded and periodic joints,
wrap), :mod:`.seeds` (:func:`stream`: ``numpy.random.SeedSequence`` streams from a fixed
table of names), :mod:`.sobol` (``sobol.sobol``, :func:`iter_sobol`, map chunks) and
:mod:`.points` (configurations in a box: starts, chunks, pilots). numpy only: the Sobol
points are scipy's sequence computed without scipy (:mod:`.sobol_engine`); scipy is
imported by :func:`.sobol._sampler` alone, above 1,111 dimensions.
"""

from fault_tolerance.sampling.box import JointBox, joint_box, revolute_box
from fault_tolerance.sampling.points import (
    CHUNK_SIZE,
    box_points,
    chunk_configurations,
    chunk_count,
    iter_start_points,
    pilot_points,
    start_points,
)
from fault_tolerance.sampling.seeds import STREAMS, generator, stream
from fault_tolerance.sampling.sobol import iter_sobol, unit_chunk

__all__ = [
    "CHUNK_SIZE", "STREAMS", "JointBox", "box_points", "chunk_configurations", "chunk_count",
    "generator", "iter_sobol", "iter_start_points", "joint_box", "pilot_points",
    "revolute_box", "start_points", "stream", "unit_chunk",
]
